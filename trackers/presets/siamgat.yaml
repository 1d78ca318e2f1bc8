# SiamGAT (ohhhyeahhh/SiamGAT; trackers.md §2.10, §3.5). The official test script sets TRACK.LR,
# TRACK.PENALTY_K and TRACK.WINDOW_INFLUENCE from one cfg.HP_SEARCH row per benchmark
# ([lr, penalty_k, window_influence]); the presets below are those rows.
# `track` holds what differs from nighttrack.trackers.siamgat.GATParams' defaults (documented there).
default_variant: googlenet
variants:
  googlenet:
    help: siamgat_googlenet (GoogLeNet googlenet_ou, graph attention, CAR head), search 287, 25x25 map
    model:
      backbone: googlenet_ou
      head: car
    track: {}
    default_preset: uav123
    presets:
      uav123: {lr: 0.24, penalty_k: 0.04, window_influence: 0.04}
      otb100: {lr: 0.28, penalty_k: 0.16, window_influence: 0.4}
      got10k: {lr: 0.7, penalty_k: 0.02, window_influence: 0.35}
      lasot: {lr: 0.35, penalty_k: 0.05, window_influence: 0.18}
      config: {}                   # cfg.TRACK's own values (0.4 / 0.04 / 0.44), which the script overrides
  googlenet-round:
    help: siamgat_googlenet_got10k / _lasot / _trackingnet (backbone googlenet, template box cells rounded)
    model:
      backbone: googlenet
      head: car
    track: {}
    default_preset: got10k
    presets:
      got10k: {lr: 0.7, penalty_k: 0.02, window_influence: 0.35}
      lasot: {lr: 0.35, penalty_k: 0.05, window_influence: 0.18}
      uav123: {lr: 0.24, penalty_k: 0.04, window_influence: 0.04}
      otb100: {lr: 0.28, penalty_k: 0.16, window_influence: 0.4}
  tiny:
    help: ours, for tests and smoke runs, the googlenet network at width 1/8 with 32 channels (same keys)
    model:
      backbone: googlenet_ou
      backbone_kwargs: {width_mult: 0.125, out_channels: 32}
      head: car
      head_channels: 32
    track: {}
    default_preset: uav123
    presets:
      uav123: {lr: 0.24, penalty_k: 0.04, window_influence: 0.04}
