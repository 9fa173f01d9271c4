# Paper stage 1: pre-train on a Trans10K-format set for 20 epochs at lr 0.002 (SGD).
#   transgrasp train det --config configs/det_r101.yaml --config configs/train_det_pretrain.yaml \
#       --data TRANS10K_ROOT --out runs/det_pre
data:
  kind: trans10k
  label_mode: transparent
train:
  epochs: 20
  optim: {name: sgd, lr: 0.002, momentum: 0.9, weight_decay: 0.0001}
  schedule: {name: step, warmup_steps: 500, milestones: [0.67, 0.89], gamma: 0.1}
