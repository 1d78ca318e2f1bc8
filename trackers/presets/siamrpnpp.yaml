# SiamRPN++ configurations (pysot experiments/<config>/config.yaml; trackers.md §2.4-2.6, §3.2, §3.4).
# `model` is the architecture; `track` the test-time hyperparameters where they differ from the
# defaults of nighttrack.trackers.presets.RPNParams (pysot's config.py defaults, each documented there);
# `presets` named overrides of `track` per paper or benchmark ({} = the configuration's own values).
default_variant: alex-narrow
variants:
  alex:
    help: siamrpn_alex_dwxcorr (AlexNet legacy, one DepthwiseRPN), search 287, 21x21 map (SCT, SNOT)
    model: {backbone: alexnetlegacy, backbone_kwargs: {width_mult: 1.0}, head: rpn, anchor_num: 5}
    track:
      instance_size: 287
      base_size: 0
      penalty_k: 0.16
      window_influence: 0.40
      lr: 0.30
    default_preset: pysot
    presets:
      pysot: {}
      sct: {}                      # SCT plugs into siamrpn_alex_dwxcorr unchanged
      snot: {}                     # SNOT experiments/SiamRPN++_alex
      search255: {instance_size: 255}
  mobilev2:
    help: siamrpn_mobilev2_l234_dwxcorr (MobileNetV2 x1.4, 3-level RPN, mean fusion), search 255 (CGDenoiser)
    model:
      backbone: mobilenetv2
      backbone_kwargs: {width_mult: 1.4, used_layers: [3, 5, 7]}
      neck_in: [44, 134, 448]
      neck_out: [256, 256, 256]
      head: multirpn
      weighted: false
    track:
      window_influence: 0.4
      lr: 0.5
    default_preset: pysot
    presets:
      pysot: {}
      cgdenoiser: {}               # CGDenoiser ships this config unchanged (checkpoint/SiamRPN++_mobilev2)
      snot: {}
      search287: {instance_size: 287}   # the CGDenoiser paper's stated search size
  r50:
    help: siamrpn_r50_l234_dwxcorr (ResNet-50 atrous, 3-level weighted RPN), search 255
    model:
      backbone: resnet50
      backbone_kwargs: {used_layers: [2, 3, 4]}
      neck_in: [512, 1024, 2048]
      neck_out: [256, 256, 256]
      head: multirpn
      weighted: true
    track:
      penalty_k: 0.05
      window_influence: 0.42
      lr: 0.38
    default_preset: pysot
    presets:
      pysot: {}
      train8gpu: {penalty_k: 0.04, window_influence: 0.44, lr: 0.33}
      otb: {penalty_k: 0.24, window_influence: 0.5, lr: 0.25}
  alex-narrow:
    help: our CPU-trainable AlexNet at width 0.25 (same layers and key names, fewer channels), search 287
    model: {backbone: alexnetlegacy, backbone_kwargs: {width_mult: 0.25}, head: rpn, anchor_num: 5, head_channels: 64}
    track:
      instance_size: 287
      base_size: 0
      penalty_k: 0.16
      window_influence: 0.40
      lr: 0.30
    default_preset: pysot
    presets:
      pysot: {}
      search255: {instance_size: 255}
