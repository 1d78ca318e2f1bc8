# SiamMask (pysot experiments/siammask_r50_l3/config.yaml; trackers.md §2.7, §3.4).
# `track` holds what differs from nighttrack.trackers.siammask.MaskParams' defaults (pysot's config.py
# defaults, documented there); `presets` are named overrides of `track` ({} = the configuration's own).
default_variant: r50-l3
variants:
  r50-l3:
    help: siammask_r50_l3 (ResNet-50 atrous to layer3, one-level neck, DepthwiseRPN, MaskCorr + Refine), search 255, 25x25 map
    model:
      backbone: resnet50
      backbone_kwargs: {used_layers: [0, 1, 2, 3]}
      neck_in: [1024]
      neck_out: [256]
      head: rpn
      anchor_num: 5
    track: {penalty_k: 0.10, window_influence: 0.41, lr: 0.32, mask_threshold: 0.15}
    default_preset: pysot
    presets:
      pysot: {}                       # the RPN box: what pysot tools/test.py reports on OPE benchmarks
      ope: {}                         # the same: the official OPE protocol
      snot: {}                        # SNOT tools/test_siammask.py reports the RPN box too
      cgdenoiser: {}                  # CGDenoiser's SiamMask pipeline computes no mask at all
      rotated: {box_mode: rotated}    # the box of the mask's rotated rectangle (the polygon pysot reports on VOT)
  r50-l3-narrow:
    help: the same layers and key names at width 1/8 (a cheap network for tests and CPU experiments), search 255
    model:
      backbone: resnet50
      backbone_kwargs: {used_layers: [0, 1, 2, 3], width_mult: 0.125}
      neck_in: [128]
      neck_out: [32]
      head: rpn
      anchor_num: 5
      head_channels: 32
    track: {penalty_k: 0.10, window_influence: 0.41, lr: 0.32, mask_threshold: 0.15}
    default_preset: pysot
    presets:
      pysot: {}
      ope: {}
      rotated: {box_mode: rotated}
