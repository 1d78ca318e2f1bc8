# SiamCAR (ohhhyeahhh/SiamCAR; trackers.md §2.8, §3.5). The tracker reads lr / penalty_k / window_lr
# from the per-dataset hp table (cfg.HP_SEARCH), not from TRACK.*; presets below are those rows.
# `track` holds what differs from nighttrack.trackers.presets.CARParams' defaults (documented there).
default_variant: r50
variants:
  r50:
    help: SiamCAR (ResNet-50 atrous, CAR head), search 255, 25x25 map
    model:
      backbone: resnet50
      backbone_kwargs: {used_layers: [2, 3, 4]}
      neck_in: [512, 1024, 2048]
      neck_out: [256, 256, 256]
      head: car
    track: {}                      # the CARParams defaults (score_size 25: official, set by hand)
    default_preset: uav123
    presets:
      uav123: {lr: 0.4, penalty_k: 0.2, window_lr: 0.3}
      snot: {lr: 0.4, penalty_k: 0.2, window_lr: 0.3}       # SNOT / CGDenoiser siamcar_pipeline
      cgdenoiser: {lr: 0.4, penalty_k: 0.2, window_lr: 0.3}
      otb100: {lr: 0.35, penalty_k: 0.2, window_lr: 0.45}
      got10k: {lr: 0.7, penalty_k: 0.06, window_lr: 0.1}
      lasot: {lr: 0.33, penalty_k: 0.04, window_lr: 0.3}
      demo: {lr: 0.3, penalty_k: 0.04, window_lr: 0.4}
      search287: {instance_size: 287, score_size: 29}
