# Training configurations (pysot experiments/*/config.yaml TRAIN / DATASET / ANCHOR; trackers.md §6).
# `from_scratch` variants train every layer from epoch 0 (no ImageNet backbone exists offline, §6.4).
configs:
  siamrpnpp:
    epochs: 50
    batch_size: 128
  siamrpnpp-cpu:             # what a 2-core CPU can train in well under an hour (docs/trackers.md)
    end_lr: 0.001
    warmup_epochs: 2
    warmup_start_lr: 0.002
    neg: 0.1
    frame_range: 30
    pairs_per_epoch: 3200
  siamrpnpp-task:            # the frozen tracker's loss as a stage's objective (trackers/task.py): siamrpnpp-cpu's
    end_lr: 0.001            # pairs with the colour and blur augmentations off, so that the stage sees the
    warmup_epochs: 2         # camera's crops as the chain hands them over
    warmup_start_lr: 0.002
    neg: 0.1
    frame_range: 30
    pairs_per_epoch: 3200
    template_color: 0.0
    search_color: 0.0
    search_blur: 0.0
  siamcar:                   # SiamCAR's config.yaml (TRAIN / DATASET), search 255, 25 x 25 map
    output_size: 25
    batch_size: 80
    base_lr: 0.005
    warmup_start_lr: 0.001
    loc_weight: 3.0
    neg: 0.0
    search_blur: 0.0
  siamban:                   # siamban_r50_l234's config.yaml (TRAIN / DATASET), search 255, 25 x 25 map
    output_size: 25
    batch_size: 28
    base_lr: 0.005
    end_lr: 0.00005
    warmup_start_lr: 0.001
    loc_weight: 1.0
    neg: 0.2
    pairs_per_epoch: 1000000
  siamgat:                   # SiamGAT's siamgat_googlenet config.yaml (TRAIN / DATASET), search 287, 25 x 25
    search_size: 287
    output_size: 25
    batch_size: 76
    loc_weight: 3.0
    neg: 0.2
    pairs_per_epoch: 800000
# pysot's colour augmentation "variance" matrix (RGB rows; applied reversed, i.e. in BGR order).
color_pca: [[-0.55919361, 0.98062831, -0.41940627], [1.72091413, 0.19879334, -1.82968581],
            [4.64467907, 4.73710203, 4.88324118]]
