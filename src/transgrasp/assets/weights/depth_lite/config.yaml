model:
  fusion: egag
  input_width: 320
  input_height: 240
  channels:
  - 24
  - 48
  - 96
  - 192
  depth_blocks:
  - 1
  - 1
  - 1
  - 1
  rgb_blocks:
  - 2
  - 2
  - 2
  - 1
  rgb_heads:
  - 1
  - 2
  - 4
  - 8
  window_size: 5
  mlp_ratio: 2.0
  decoder_channels:
  - 64
  - 32
  - 24
  decoder_convs: 1
  head_channels: 16
  gate_kernel: 1
  phi_kernel: 1
  depth_norm_m: 1.0
loss:
  l1_weight: 1.0
  l1_object_weight: 20.0
  normal_weight: 0.5
  normal_object_weight: 8.0
  mgr_weight: 10.0
  mgr_alpha_high: 1.0
  mgr_alpha_decay: 0.1
  mgr_on: error
freeze_stages: 0
completer:
  keep_valid_outside_masks: true
  mask_dilate_px: 3
  device: cpu
  num_threads: 0
data:
  val_fraction: 0.2
  split_seed: 0
  hflip: true
  color_jitter: 0.2
  edge_dilate_px: 1
  edge_dropout: 0.1
train:
  epochs: 40
  max_steps: 300
  batch_size: 8
  num_workers: 0
  grad_clip_norm: 10.0
  amp: true
  seed: 0
  device: auto
  eval_every_steps: 0
  checkpoint_every_steps: 50
  keep_checkpoints: 3
  log_every_steps: 10
  max_minutes: 0.0
  optim:
    name: adamw
    lr: 0.0003
    momentum: 0.9
    betas:
    - 0.9
    - 0.999
    weight_decay: 0.0001
  schedule:
    name: cosine
    warmup_steps: 10
    warmup_factor: 0.001
    milestones:
    - 0.67
    - 0.89
    gamma: 0.1
    min_lr_factor: 0.0
