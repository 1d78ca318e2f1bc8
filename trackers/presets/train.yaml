# Training configurations (pysot experiments/*/config.yaml TRAIN / DATASET / ANCHOR; trackers.md §6).
# `from_scratch` variants train every layer from epoch 0 (no ImageNet backbone exists offline, §6.4).
configs:
  siamrpnpp:
    exemplar_size: 127
    search_size: 255
    output_size: 17          # (255 - 127) // 8 + 1 + base_size (0 for AlexNet, 8 -> 25 for MobileNetV2/R50)
    epochs: 50
    batch_size: 128
    base_lr: 0.01
    end_lr: 0.0005
    warmup_epochs: 5
    warmup_start_lr: 0.005
    momentum: 0.9
    weight_decay: 0.0001
    grad_clip: 10.0
    cls_weight: 1.0
    loc_weight: 1.2
    thr_high: 0.6
    thr_low: 0.3
    pos_num: 16
    total_num: 64
    neg_num: 16
    neg: 0.05                # probability of a negative pair (AlexNet _16gpu)
    frame_range: 100         # positive pairs: search frame within +-frame_range of the template frame
    template_shift: 4
    template_scale: 0.05
    template_blur: 0.0
    template_color: 1.0
    search_shift: 64
    search_scale: 0.18
    search_blur: 0.2
    search_color: 1.0
    context_amount: 0.5
    pairs_per_epoch: 600000
    loss_skip: 10000.0       # a step with a loss above this (or NaN/Inf) is skipped, as in pysot
  siamrpnpp-cpu:             # what a 2-core CPU can train in well under an hour (docs/trackers.md)
    exemplar_size: 127
    search_size: 255
    output_size: 17
    epochs: 20
    batch_size: 16
    base_lr: 0.01
    end_lr: 0.001
    warmup_epochs: 2
    warmup_start_lr: 0.002
    momentum: 0.9
    weight_decay: 0.0001
    grad_clip: 10.0
    cls_weight: 1.0
    loc_weight: 1.2
    thr_high: 0.6
    thr_low: 0.3
    pos_num: 16
    total_num: 64
    neg_num: 16
    neg: 0.1
    frame_range: 30
    template_shift: 4
    template_scale: 0.05
    template_blur: 0.0
    template_color: 1.0
    search_shift: 64
    search_scale: 0.18
    search_blur: 0.2
    search_color: 1.0
    context_amount: 0.5
    pairs_per_epoch: 3200
    loss_skip: 10000.0
  siamcar:                   # SiamCAR's config.yaml (TRAIN / DATASET), search 255, 25 x 25 map
    exemplar_size: 127
    search_size: 255
    output_size: 25
    epochs: 20
    batch_size: 80
    base_lr: 0.005
    end_lr: 0.0005
    warmup_epochs: 5
    warmup_start_lr: 0.001
    momentum: 0.9
    weight_decay: 0.0001
    grad_clip: 10.0
    cls_weight: 1.0
    loc_weight: 3.0
    cen_weight: 1.0
    neg: 0.0
    frame_range: 100
    template_shift: 4
    template_scale: 0.05
    template_blur: 0.0
    template_color: 1.0
    search_shift: 64
    search_scale: 0.18
    search_blur: 0.0
    search_color: 1.0
    context_amount: 0.5
    pairs_per_epoch: 600000
    loss_skip: 10000.0
# pysot's colour augmentation "variance" matrix (RGB rows; applied reversed, i.e. in BGR order).
color_pca: [[-0.55919361, 0.98062831, -0.41940627], [1.72091413, 0.19879334, -1.82968581],
            [4.64467907, 4.73710203, 4.88324118]]
