# TransGraspNet-Depth fine-tuning (the paper: freeze the first three encoder stages, train decoder + EGAG, AdamW, batch 8).
# Train: transgrasp train depth --config configs/depth_finetune.yaml --data DIR --init RUN_PRETRAINED --out runs/depth_finetune
model:
  fusion: egag
  input_width: 320
  input_height: 240
  channels: [24, 48, 96, 192]
  depth_blocks: [1, 1, 1, 1]
  rgb_blocks: [2, 2, 2, 1]
  rgb_heads: [1, 2, 4, 8]
  window_size: 5
  mlp_ratio: 2.0
  decoder_channels: [64, 32, 24]
  decoder_convs: 1
  head_channels: 16
  gate_kernel: 1
  phi_kernel: 1
  depth_norm_m: 1.0
loss:
  l1_weight: 1.0
  l1_object_weight: 4.0
  normal_weight: 0.1
  mgr_weight: 0.01
  mgr_alpha_high: 1.0
  mgr_alpha_decay: 0.1
  mgr_on: prediction
freeze_stages: 3
completer:
  keep_valid_outside_masks: true
  mask_dilate_px: 3
data:
  val_fraction: 0.2
  hflip: true
  color_jitter: 0.2
  edge_dilate_px: 1
  edge_dropout: 0.1
train:
  epochs: 10
  batch_size: 8
  grad_clip_norm: 10.0
  checkpoint_every_steps: 100
  log_every_steps: 10
  optim:
    name: adamw
    lr: 0.0002
    weight_decay: 0.0001
  schedule:
    name: cosine
    warmup_steps: 50
