# CGDenoiser network configurations (architecture only). Keys are the fields of
# nighttrack.denoisers.config.CGDConfig; unknown keys are an error.
official:
  # The released network: CGD(dim=16, kernel_size=3, kernel_num=20), 222 state_dict keys, 8,902,594 params.
  dim: 16
  kernel_size: 3
  kernel_num: 20
  ce_blocks: [2, 4]
  decoder_blocks: [4, 2]
  num_heads: 4
  ffn_expansion_factor: 2.66
  resolution: official   # the network was trained on 256x256 patches: resize crops to 256
small:
  # Our CPU configuration: a quarter of the width, one transformer block per stage, a narrower
  # posterior estimator (training only). Runs at half the crop's size and adds its doubled correction
  # (resolution half: about 4x cheaper than native; its bundled weights are trained on halved pairs).
  dim: 4
  kernel_size: 3
  kernel_num: 20
  ce_blocks: [1, 1]
  decoder_blocks: [1, 1]
  num_heads: 2
  ffn_expansion_factor: 2.66
  pe_widths: [16, 16, 16, 32]
  pe_kernelize_width: 16
  pe_kernel_input: 64
  resolution: half
tiny:
  # For tests only: the smallest network with every module present.
  dim: 4
  kernel_size: 3
  kernel_num: 20
  ce_blocks: [1, 1]
  decoder_blocks: [1, 1]
  num_heads: 1
  ffn_expansion_factor: 1.0
  pe_widths: [4, 4, 4, 4]
  pe_kernelize_width: 4
  pe_kernel_input: 64
  resolution: native
