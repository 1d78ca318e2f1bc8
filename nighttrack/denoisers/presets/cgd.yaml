# CGDenoiser network configurations (architecture only), each as its overrides of the defaults of
# nighttrack.denoisers.config.CGDConfig (where every field is documented); unknown keys are an error.
official: {}
  # The released network: the CGDConfig defaults, CGD(dim=16, kernel_size=3, kernel_num=20), 222
  # state_dict keys, 8,902,594 params; resolution official (trained on 256x256 patches: crops resized).
small:
  # Our CPU configuration: a quarter of the width, one transformer block per stage, a narrower
  # posterior estimator (training only). Runs at half the crop's size and adds its doubled correction
  # (resolution half: about 4x cheaper than native; its bundled weights are trained on halved pairs).
  dim: 4
  ce_blocks: [1, 1]
  decoder_blocks: [1, 1]
  num_heads: 2
  pe_widths: [16, 16, 16, 32]
  pe_kernelize_width: 16
  pe_kernel_input: 64
  resolution: half
tiny:
  # For tests only: the smallest network with every module present.
  dim: 4
  ce_blocks: [1, 1]
  decoder_blocks: [1, 1]
  num_heads: 1
  ffn_expansion_factor: 1.0
  pe_widths: [4, 4, 4, 4]
  pe_kernelize_width: 4
  pe_kernel_input: 64
  resolution: native
