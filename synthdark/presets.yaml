# SynthDark benchmark presets (read by nighttrack.synthdark.presets). `defaults` holds every
# field; each preset overrides a few. Sizes in pixels, "/ h" = fraction of the frame height, speeds per
# frame at 30 fps, [a, b] = a uniform range unless said otherwise, [m, n] of integers inclusive.
defaults:
  sequences: 12
  frames: 150
  frames_range: null            # [min, max]: draw each sequence's length (log-uniform) instead
  frames_log_normal: null       # [mu, sigma] of log(length), clipped to frames_range
  size: [640, 360]              # frame width, height
  light_range: [0.005, 0.1]     # fraction of daylight, log-uniform per sequence (--light fixes it)
  shot_model: poisson           # poisson: exact (slower); gaussian: same variance, one draw
  jpeg_quality: 75              # of the frames on disk (night and day; real night benchmarks: about 75)
  world_scale: 2.5              # background size / frame size
  target_side: [0.09, 0.2]      # longest target side / h (normal)
  target_side_small: [0.03, 0.045]  # ... when low resolution is attempted
  speed: [0.002, 0.008]         # target speed / h, per frame
  fast_speed: [0.035, 0.07]     # peak speed / h of a fast-motion burst (the FM threshold is 0.028 h at 16:9)
  fast_bursts: [1, 3]           # bursts per fast-motion sequence
  burst_frames: 12              # duration of a burst (frames)
  scale_change: 0.25            # log-amplitude of the target's scale curve
  still_aspect_change: 0.05     # log-amplitude of the aspect curve without viewpoint change
  still_rotation_deg: 8         # rotation wobble (std) without viewpoint change
  vc_aspect_change: [0.5, 0.8]  # log-amplitude of the aspect curve when viewpoint change is attempted
  vc_rotation_deg: [60, 150]    # rotation swing when viewpoint change is attempted
  zoom_change: 0.15             # log-amplitude of the camera zoom curve
  camera_follow: 0.15           # camera lag gain (1 = locked on the target)
  camera_follow_fast: 0.05      # ... in fast-motion sequences (the target runs ahead)
  camera_jitter: 0.05           # camera pan wobble / h
  camera_rotation_deg: 4        # camera roll wobble (std)
  distractors: [0, 2]           # similar-looking objects
  occluders: [1, 2]             # when occlusion is attempted
  occlusion_time: [0.25, 0.9]   # when the target reaches an occluder (fraction of the sequence)
  full_occlusion: 0.5           # probability that an occluder is larger than the target
  full_occluder_size: [1.6, 2.6]     # occluder side / target side (full occlusion)
  partial_occluder_size: [0.6, 1.0]  # ... (partial occlusion, placed off the path's centre)
  lamps: [2, 4]                 # street lights along the path when illumination change is attempted
  lamp_sigma: [0.06, 0.14]      # light pool radius (Gaussian sigma) / h
  pool_gain: [2.0, 5.0]         # street-light strength relative to ambient
  ramp: 0.5                     # probability of an exposure ramp (illumination change sequences)
  ramp_dim: [0.25, 0.5]         # ramp end factor when dimming ...
  ramp_bright: [2.0, 3.0]       # ... or brightening (either with probability 1/2)
  flicker: 0.5                  # probability of one flickering lamp
  flicker_period: [6, 20]       # frames
  scenery_lamps: [5, 10]        # street lamps in every sequence (the world is 2.5 x the frame)
  scenery_lamp_gain: [1.2, 3.5] # their strength relative to the level the camera exposes for
  lamp_near_path: 0.7           # probability that a scenery lamp stands near the target's path
  ambient_level: [0.3, 0.6]    # sky glow away from lamps, relative to the exposed level (dark areas)
  ambient_colour: [0.8, 0.9, 1.0]    # its linear RGB colour (bluish moonlight / sky glow)
  # linear RGB of lamp kinds (white balance set for daylight, so the cast stays, as in real footage)
  lamp_colours:
    sodium: [1.0, 0.42, 0.08]   # high-pressure sodium street lights: deep orange
    warm: [1.0, 0.72, 0.42]     # warm-white LED / halogen
    white: [1.0, 1.0, 1.0]
    cool: [0.75, 0.9, 1.2]      # cool-white LED
  lamp_palette: {sodium: 0.4, warm: 0.25, white: 0.2, cool: 0.15}  # probability of each kind
  dominant_lamp: 0.6            # probability that all lamps of a sequence are of one kind
  lamp_heads: 0.6               # probability that a lamp's head is in view (a small saturated spot)
  lamp_head_sigma: 0.006        # its radius (Gaussian sigma) / h
  lamp_head_gain: [15.0, 40.0]  # its strength relative to its pool
  oblique: 0.3                  # probability of an oblique view instead of straight from above
  oblique_squeeze: [0.3, 0.5]   # oblique: how much narrower the near edge is on the ground
  # probability that each challenge is attempted (flags are computed from what was rendered)
  challenges: {VC: 0.4, FM: 0.35, LR: 0.25, OCC: 0.4, IV: 0.5}

mini:                           # the embedded default benchmark: 12 x 150 frames of 640 x 360
  shot_model: gaussian          # the 1-minute budget on 2 cores

full:
  # UAVDark135's scale (shared/specs/sequence_facts.csv): 135 sequences at 1920x1080, lengths from a
  # log-normal fitted to its 135 lengths (log mean 6.62, std 0.65: median ~ 750, range 216..4571),
  # first-frame target sides spanning its 10-90 % quantiles (0.053..0.35 of the frame height).
  sequences: 135
  frames: 929
  frames_range: [216, 4571]
  frames_log_normal: [6.62, 0.65]
  size: [1920, 1080]
  target_side: [0.05, 0.35]
  target_side_small: [0.015, 0.03]
  speed: [0.001, 0.005]
  scale_change: 0.35
  zoom_change: 0.2
  camera_follow: 0.1
  camera_follow_fast: 0.04
  camera_rotation_deg: 5
  distractors: [0, 3]
  challenges: {VC: 0.5, FM: 0.3, LR: 0.3, OCC: 0.4, IV: 0.6}

# How the attribute flags are computed from the rendered statistics. Thresholds in pixels are the
# UAV123 definitions at 1280x720 and scale with the frame (motion with the diagonal, area with the area).
attributes:
  reference_size: [1280, 720]
  fm_pixels: 20                 # FM: centre moves more than this between consecutive frames
  lr_pixels: 400                # LR: a visible box smaller than this area
  vc_aspect_ratio: 2.0          # VC: box aspect ratio changes by this factor against frame 0 ...
  vc_rotation_deg: 45           # ... or the target turns by more than this
  occ_fraction: 0.3             # OCC: at least this fraction of the in-frame target hidden by an occluder
  iv_ratio: 2.0                 # IV: light on the target varies by at least this factor
  # Ground truth: NaN row when fewer than this fraction of the target's projected area is visible.
  nan_visible_fraction: 0.05

# Documented range of a night frame's mean brightness (8-bit, all channels) for a light level L:
# with r = (L * gain(L) / exposure_target) ** (1 / gamma), the mean lies in [low * r, high * r + noise_margin]
# (the spread comes from the scenes; noise clipped at black adds up to noise_margin at the darkest levels).
brightness: {low: 6.0, high: 32.0, noise_margin: 4.0}
