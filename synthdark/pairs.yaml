# SynthDark training pairs: sampling ranges per mode (read by nighttrack.synthdark.pairs).
sidd:
  # Normally exposed phone-like shots: light 1, analogue gain (ISO / base ISO) log-uniform in this range.
  gain_range: [1.0, 16.0]
  jpeg_quality: 0
enhanced:
  # Dark shots (fraction of daylight, log-uniform), then brightened by a known operation so that the
  # clean night crop's mean reaches target_mean (a fraction of white), the same operation on both.
  light_range: [0.01, 0.25]
  target_mean_range: [0.35, 0.55]
  # gain: linear gain; gamma: power curve x ** (1 / g); le-curve: Zero-DCE style x + a x (1 - x), 8 times.
  curves: [gain, gamma, le-curve]
  le_iterations: 8
  jpeg_quality: 0
scene:
  # The search region around the target of rendered SynthDark night scenes (lamps, camera pipeline,
  # storage JPEG) and the same crop without sensor noise. Sequence k of the pairs' seed gives
  # crops_per_sequence consecutive pairs at random frames.
  preset: mini
  frames: 60
  crops_per_sequence: 8
  context: 0.5          # pysot's context amount
  search_ratio: 2.008   # 255 / 127: the search region's side over the template context's
  scale_range: [0.5, 1.3]
  shift: 0.15
  jpeg_quality: 75
