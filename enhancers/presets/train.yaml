# Zero-reference training presets (nighttrack train enhancer MODEL --preset NAME).
# Fields: see nighttrack.enhancers.train.TrainConfig; `loss` holds the loss weights of the model.
dce-official:       # the official Zero-DCE++ recipe (specs/enhancers.md §1.3); 25,000 steps = 100 epochs of 2,002 images
  steps: 25100
  image_size: 512
  crop_size: 512
  loss: {tv: 1600.0, spa: 1.0, col: 5.0, exp: 10.0, exposure_level: 0.6, exposure_patch: 16, col_eps: 0.0}
dce-cpu:            # our bundled weights: same losses, optimiser and clip; small crops and a higher lr for a CPU budget
  steps: 1500
  crop_size: 96
  lr: 0.001
  loss: {tv: 1600.0, spa: 1.0, col: 5.0, exp: 10.0, exposure_level: 0.6, exposure_patch: 16, col_eps: 1.0e-12}
dce-night:          # the chain's DCE++: dce-cpu on calibrated SynthDark night frames, a lower
                    # exposure target (0.6 saturates lamp-lit night frames) and a stronger colour term
                    # (sodium casts)
  steps: 1500
  crop_size: 96
  lr: 0.001
  loss: {tv: 1600.0, spa: 1.0, col: 10.0, exp: 10.0, exposure_level: 0.4, exposure_patch: 16, col_eps: 1.0e-12}
darklighter-official:  # the official DarkLighter recipe without the VGG16 perceptual term (no offline VGG weights)
  model: darklighter
  steps: 20000
  batch_size: 32
  crop_size: 256
  loss: {tv: 1600.0, color: 50.0, cen: 10.0, noise: 50.0, perc: 0.0, exposure_level: 0.6, exposure_patch: 16}
tiny:               # for tests and smoke runs
  steps: 4
  batch_size: 2
  image_size: 48
  crop_size: 32
  lr: 0.001
  log_every: 1
  checkpoint_every: 2
  loss: {tv: 1600.0, spa: 1.0, col: 5.0, exp: 10.0, exposure_level: 0.6, exposure_patch: 16, col_eps: 1.0e-12}
tiny-darklighter:   # for tests and smoke runs
  model: darklighter
  steps: 4
  batch_size: 2
  image_size: 48
  crop_size: 32
  lr: 0.001
  log_every: 1
  checkpoint_every: 2
  loss: {tv: 1600.0, color: 50.0, cen: 10.0, noise: 50.0, perc: 0.0, exposure_level: 0.6, exposure_patch: 16}
