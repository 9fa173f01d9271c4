# Paper stage 2: fine-tune on the lab set (ours: the synthetic scenes) for 10 epochs at lr 0.0002,
# starting from the stage-1 weights:
#   transgrasp train det --config configs/det_r101.yaml --config configs/train_det_finetune.yaml \
#       --init runs/det_pre --data SYNTH_ROOT --out runs/det_ft
data:
  kind: ""
  label_mode: transparent
train:
  epochs: 10
  optim: {name: sgd, lr: 0.0002, momentum: 0.9, weight_decay: 0.0001}
  schedule: {name: cosine, warmup_steps: 100, warmup_factor: 0.01}
