# SynthDark camera model: the constants and the sampling ranges of the sensor parameters.
# Every number here is data read by nighttrack.synthdark.noise_params; sources in docs/synthdark.md.

# Linear sRGB (D65) -> CIE XYZ, the standard sRGB primaries matrix.
rgb2xyz:
  - [0.4124564, 0.3575761, 0.1804375]
  - [0.2126729, 0.7151522, 0.0721750]
  - [0.0193339, 0.1191920, 0.9503041]

# XYZ -> camera matrices of four cameras (the set Brooks et al. 2019 sample from); a random convex
# combination of them, row-normalised, is one sampled camera's colour correction.
xyz2cam:
  - [[1.0234, -0.2969, -0.2266], [-0.5625, 1.6328, -0.0469], [-0.0703, 0.2188, 0.6406]]
  - [[0.4913, -0.0541, -0.0202], [-0.6130, 1.3513, 0.2906], [-0.1564, 0.2151, 0.7183]]
  - [[0.8380, -0.2630, -0.0639], [-0.2887, 1.0725, 0.2496], [-0.0627, 0.1427, 0.5438]]
  - [[0.6596, -0.2079, -0.0562], [-0.4782, 1.3016, 0.1933], [-0.0970, 0.1581, 0.5181]]

# White balance and digital gain (Brooks et al.): rgb_gain = 1 / N(mean, std); red and blue gains uniform.
rgb_gain_inverse_mean: 0.8
rgb_gain_inverse_std: 0.1
red_gain_range: [1.9, 2.4]
blue_gain_range: [1.5, 1.9]
# Highlight-preserving inverse gains: above this grey level the inverse gain fades to 1 (Brooks et al.).
highlight_inflection: 0.9
gamma: 2.2

# Shot noise: variance = shot * signal in raw units (white level 1). Brooks et al. sample
# log(shot) uniformly in [log 1e-4, log 1.2e-2] over all ISO settings; here the shot parameter is
# shot_base * gain, with shot_base (base ISO) log-uniform in shot_base_range and the analogue gain
# set by the exposure (see exposure_target, gain_max), then clipped to shot_range.
shot_range: [1.0e-4, 1.2e-2]
shot_base_range: [1.5e-4, 4.0e-4]
# Read noise variance from the log-linear relation Brooks et al. fit to real sensors:
# log(read) = slope * log(shot) + intercept + N(0, std).
read_log_slope: 2.18
read_log_intercept: 1.20
read_log_std: 0.26
# Row (banding) noise of Wei et al. 2020: one zero-mean Gaussian offset per sensor row, its sigma a
# fraction of the read-noise sigma (log-linear in the system gain, as Wei et al. model it).
row_ratio_range: [0.05, 0.25]
# Read-noise shape: Wei et al. fit a Tukey-lambda distribution to the read noise of some sensors. null
# keeps the Gaussian; [lo, hi] draws the shape lambda uniformly per camera (e.g. [-0.1, 0.1]), scaled
# to the same variance.
read_tukey_lambda_range: null
# Sensor ADC bit depth (quantisation noise of Wei et al.), one drawn per camera.
bit_depths: [10, 12, 14]

# Exposure: a scene at `light` times daylight is amplified by gain = clip(exposure_target / light, 1,
# gain_max) (the camera's auto exposure at high ISO). Below exposure_target / gain_max the frame darkens.
exposure_target: 0.1
gain_max: 24.0

# The camera's processing after the sensor (camera.camera_pipeline), one setting drawn per camera:
# luma noise reduction (bilateral range sigma / measured noise sigma), chroma noise reduction (Gaussian
# sigma in pixels of the 4:2:0 chroma grid), unsharp-mask amount, and the JPEG quality of the video-like
# 4:2:0 block coding that night footage carries (the frames on disk are then JPEG again, presets.yaml).
nr_luma_range: [1.4, 2.4]
nr_chroma_range: [1.5, 2.5]
sharpen_range: [0.3, 0.7]
video_quality_range: [55, 80]
