# Default options of each enhancer stage (build_enhancer(name, **options) overrides them).
dce:          # Zero-DCE++ as the CGDenoiser wrapper runs it
  scale_factor: 12
  pad_mode: reflect
  clamp: true
sct:
  official: false
  clamp: true
darklighter:
  clamp: true
gamma:
  mode: adaptive
  gamma: 0.5
  target: 0.45
  min_gamma: 0.2
  max_gamma: 1.0
clahe:
  clip_limit: 2.0
  tiles: 8
