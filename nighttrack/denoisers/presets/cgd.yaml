# CGDenoiser network configurations (architecture only), each as its overrides of the defaults of
# nighttrack.denoisers.config.CGDConfig (where every field is documented); unknown keys are an error.
official: {}
  # The released network: the CGDConfig defaults, CGD(dim=16, kernel_size=3, kernel_num=20), 222
  # state_dict keys, 8,902,594 params; resolution official (trained on 256x256 patches: crops resized).
small:
  # Our CPU configuration: a quarter of the width, one transformer block per stage, a narrower
  # posterior estimator (training only). Runs at a quarter of the crop's size and adds its correction
  # upsampled x4 (resolution quarter: about 16x fewer pixels than native); its bundled weights are
  # trained through that path with a feature term on the daylight tracker (preset cpu-chain-task).
  dim: 4
  ce_blocks: [1, 1]
  decoder_blocks: [1, 1]
  num_heads: 2
  pe_widths: [16, 16, 16, 32]
  pe_kernelize_width: 16
  pe_kernel_input: 64
  resolution: quarter
small-fast:
  # small redesigned for the CPU chain's per-frame budget: NRTC keeps its two transformer
  # blocks, the decoder has none (its two stages are only the pixel-shuffle upsamplers and their
  # shortcuts), and the kernel learner reads the condition map resized to 16 x 16 (two strided convs)
  # instead of 64 x 64; runs at an eighth of the crop (a 287 search crop: a 36 x 36 network input), in
  # NCHW (its small dense convolutions run up to 3x faster in NCHW than channels-last on the CPU).
  dim: 4
  ce_blocks: [1, 1]
  decoder_blocks: [0, 0]
  num_heads: 2
  pe_widths: [16, 16, 16, 32]
  pe_kernelize_width: 16
  pe_kernel_input: 64
  condition_input: 16
  resolution: eighth
  channels_last: false
small-wide:
  # small at twice the width (dim 8): a candidate for more capacity per millisecond;
  # resolution quarter like small (its eighth-resolution weights say so in their registration).
  dim: 8
  ce_blocks: [1, 1]
  decoder_blocks: [1, 1]
  num_heads: 2
  pe_widths: [16, 16, 16, 32]
  pe_kernelize_width: 16
  pe_kernel_input: 64
  resolution: quarter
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
