# SiamBAN configurations (hqucv/siamban experiments/<config>/config.yaml; trackers.md §2.10, §3.4).
# `model` is the architecture; `track` the test-time hyperparameters where they differ from the
# defaults of nighttrack.trackers.siamban.BANParams (siamban/core/config.py's, each documented there);
# `presets` named overrides of `track` per benchmark ({} = the configuration's own values).
default_variant: r50
variants:
  r50:
    help: siamban_r50_l234 (ResNet-50 atrous, neck, weighted 3-level BAN head), search 255, 25x25 map
    model:
      backbone: resnet50
      backbone_kwargs: {used_layers: [2, 3, 4]}
      neck_in: [512, 1024, 2048]
      neck_out: [256, 256, 256]
      head: multiban
      weighted: true
    track:                          # siamban_r50_l234/config.yaml (its VOT2018 values)
      penalty_k: 0.08513642556896711
      window_influence: 0.4632532824922313
      lr: 0.44418184746462425
    # What a SiamBAN user runs on UAV data: the shipped siamban_r50_l234 config (no UAV123 values
    # exist, hqucv/siamban#59); SNOT's experiments/SiamBAN and the CGDenoiser pipeline use it unchanged.
    default_preset: vot2018
    presets:
      vot2018: {}
      snot: {}                      # SNOT experiments/SiamBAN/config.yaml = siamban_r50_l234
      cgdenoiser: {}                # CGDenoiser siamban_pipeline.py with that config
      vot2019: {penalty_k: 0.0012159181005195463, window_influence: 0.334450048565355, lr: 0.46386814967815493}
      otb100: {penalty_k: 0.020530504470126613, window_influence: 0.3850733326567302, lr: 0.4730770315643308}
      search287: {instance_size: 287}   # 29x29 map, the CGDenoiser paper's stated search size
