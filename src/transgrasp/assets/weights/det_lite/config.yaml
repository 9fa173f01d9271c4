model:
  num_classes: 2
  min_size: 320
  max_size: 480
  backbone:
    depth: 18
    fpn_channels: 96
    returned_layers:
    - 1
    - 2
    - 3
    trainable_layers: 5
    norm: gn
  attention:
    enabled: true
    reduction: 16
    kernel_size: 7
  edge:
    enabled: true
    channels: 32
    num_convs: 2
    loss_weight: 1.0
    dice_eps: 1.0
  anchor_sizes:
  - 16
  - 40
  - 96
  - 192
  aspect_ratios:
  - 0.5
  - 1.0
  - 2.0
  rpn_pre_nms_top_n_train: 1000
  rpn_pre_nms_top_n_test: 300
  rpn_post_nms_top_n_train: 500
  rpn_post_nms_top_n_test: 100
  rpn_batch_size_per_image: 256
  box_batch_size_per_image: 128
  box_representation_size: 256
  box_detections_per_img: 20
  box_score_thresh: 0.05
  box_nms_thresh: 0.5
  mask_layers:
  - 96
  - 96
  score_threshold: 0.5
  mask_threshold: 0.5
data:
  label_mode: transparent
  kind: ''
  val_fraction: 0.1
  split_seed: 0
  eval_max_images: 50
  augment:
    hflip_prob: 0.5
    scale_range:
    - 0.75
    - 1.25
    brightness: 0.2
    contrast: 0.2
    saturation: 0.2
    min_mask_pixels: 4
train:
  epochs: 30
  max_steps: 250
  batch_size: 4
  num_workers: 0
  grad_clip_norm: 10.0
  amp: true
  seed: 0
  device: auto
  eval_every_steps: 0
  checkpoint_every_steps: 100
  keep_checkpoints: 3
  log_every_steps: 10
  max_minutes: 0.0
  optim:
    name: sgd
    lr: 0.005
    momentum: 0.9
    betas:
    - 0.9
    - 0.999
    weight_decay: 0.0001
  schedule:
    name: cosine
    warmup_steps: 20
    warmup_factor: 0.001
    milestones:
    - 0.67
    - 0.89
    gamma: 0.1
    min_lr_factor: 0.0
