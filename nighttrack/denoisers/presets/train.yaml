# Training presets (nighttrack.denoisers.train.TrainPreset). `stages` is the progressive schedule:
# [fraction of the run, patch size, batch size] per stage, fractions summing to 1.
official:
  # The paper: 600k iterations; AdamW 3e-4 (0.9, 0.999), wd 1e-4; clip 0.01; flat then cosine to 1e-6
  # with the official config's flat share (92k of 300k) scaled to the run; 256 patches; the batch
  # schedule [8,5,4,2,1,1] over the official iteration shares (the official code runs batch 1 throughout).
  steps: 600000
  lr: 3.0e-4
  min_lr: 1.0e-6
  betas: [0.9, 0.999]
  weight_decay: 1.0e-4
  grad_clip: 0.01
  flat_fraction: 0.3067
  kl_weight: 100.0
  loss: cgd
  stages: [[0.3067, 256, 8], [0.2133, 256, 5], [0.16, 256, 4], [0.12, 256, 2], [0.12, 256, 1], [0.08, 256, 1]]
  val_every: 5000
  checkpoint_every: 5000
  log_every: 100
  precision: auto
  seed: 100
  init: default
cpu-small:
  # What this 2-core CPU allows for the small configuration: a short run, growing patches
  # (the network is size-agnostic), batches shrinking as patches grow.
  steps: 800
  lr: 1.0e-3
  min_lr: 1.0e-6
  betas: [0.9, 0.999]
  weight_decay: 1.0e-4
  grad_clip: 0.01
  flat_fraction: 0.3
  kl_weight: 100.0
  loss: cgd
  stages: [[0.5, 64, 4], [0.3, 96, 3], [0.2, 128, 2]]
  val_every: 200
  checkpoint_every: 20
  log_every: 10
  precision: auto
  seed: 100
  init: identity
cpu-chain:
  # The chain's small CGD: enhanced SynthDark scene pairs halved for resolution=half
  # (nighttrack data chain-pairs cgd-pairs --half, 128 x 128), more iterations and larger batches than
  # cpu-small; precision auto (bf16 only where the CPU has native bf16).
  steps: 1500
  lr: 1.0e-3
  min_lr: 1.0e-6
  betas: [0.9, 0.999]
  weight_decay: 1.0e-4
  grad_clip: 0.01
  flat_fraction: 0.3
  kl_weight: 100.0
  loss: cgd
  stages: [[0.4, 64, 8], [0.6, 96, 4]]
  val_every: 250
  checkpoint_every: 25
  log_every: 10
  precision: auto
  seed: 100
  init: identity
cpu-chain-task:
  # cpu-chain trained for the tracker (cgd/small*): full-size enhanced scene pairs
  # (nighttrack data chain-pairs cgd-pairs without --half), the network run at a quarter of the size through
  # the stage's quarter resolution, and a feature term on the daylight tracker's backbone maps
  # (--feature-tracker siamrpnpp), weighted so that at the start it is about as large as the summed
  # squared error. Chosen on tuning splits (weights/README.md).
  steps: 1500
  lr: 1.0e-3
  min_lr: 1.0e-6
  betas: [0.9, 0.999]
  weight_decay: 1.0e-4
  grad_clip: 0.01
  flat_fraction: 0.3
  kl_weight: 100.0
  loss: cgd
  stages: [[0.4, 128, 8], [0.6, 192, 4]]
  val_every: 250
  checkpoint_every: 25
  log_every: 10
  precision: auto
  seed: 100
  init: identity
  resolution: quarter
  feature_weight: 1.0
cpu-chain-fast:
  # cpu-chain-task with the network at an eighth of the size (resolution eighth, for the chain's
  # CPU time): the same pairs, loss and feature term; larger late patches (256: the network sees 32 x 32,
  # near the 36 x 36 of a 287 search crop at an eighth).
  steps: 1500
  lr: 1.0e-3
  min_lr: 1.0e-6
  betas: [0.9, 0.999]
  weight_decay: 1.0e-4
  grad_clip: 0.01
  flat_fraction: 0.3
  kl_weight: 100.0
  loss: cgd
  stages: [[0.4, 192, 8], [0.6, 256, 4]]
  val_every: 250
  checkpoint_every: 25
  log_every: 10
  precision: auto
  seed: 100
  init: identity
  resolution: eighth
  feature_weight: 1.0
smoke:
  # Tests: a few iterations on tiny patches.
  steps: 4
  lr: 3.0e-4
  min_lr: 1.0e-6
  betas: [0.9, 0.999]
  weight_decay: 1.0e-4
  grad_clip: 0.01
  flat_fraction: 0.5
  kl_weight: 100.0
  loss: cgd
  stages: [[0.5, 32, 2], [0.5, 48, 1]]
  val_every: 2
  checkpoint_every: 1
  log_every: 1
  precision: fp32
  seed: 0
  init: identity
cpu-chain-tracker:
  # A fine-tune of cgd/small for the tracker itself (--init-weights cgd/small): the loss is the
  # frozen daylight tracker's own pysot loss (cls + 1.2 loc) on night template/search pairs that went
  # through dce/night and the network (--task-tracker siamrpnpp --task-data NIGHT_SEQUENCES), plus the
  # mean squared error on the enhanced pairs (weight 100 against the task term: here 1 against 0.01),
  # both through the stage's own prior-mean path. 600 iterations at a low cosine rate from the bundled
  # weights. Measured, not bundled: it shifts colours (PSNR below the noisy input) and tracks no better
  # than cgd/small on the tuning split (weights/README.md).
  steps: 600
  lr: 2.0e-4
  min_lr: 1.0e-6
  betas: [0.9, 0.999]
  weight_decay: 0.0
  grad_clip: 0.1
  flat_fraction: 0.0
  kl_weight: 0.0
  loss: mse
  stages: [[1.0, 128, 4]]
  val_every: 100
  checkpoint_every: 25
  log_every: 10
  precision: auto
  seed: 100
  init: default
  resolution: quarter
  task_weight: 0.01
  latents: mean
