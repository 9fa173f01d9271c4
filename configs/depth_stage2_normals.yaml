# Stage 2 of the shipped depth recipe: layer over a depth preset and start from its stage-1 weights.
# Stage 1 (L1 + light normal term) gets depth right on average but leaves the glass nearly flat (normal error worse
# than the classical fill); stage 2 weights the normal term on the glass and trains the MGR term on the error's
# gradient so curvature is kept, not smoothed away.
#   transgrasp train depth --config configs/depth_lite.yaml --config configs/depth_stage2_normals.yaml \
#       --init runs/depth_lite --data DIR --out runs/depth_lite_s2
loss:
  normal_weight: 0.5
  normal_object_weight: 8.0
  mgr_weight: 10.0
  mgr_on: error
train:
  max_steps: 300
  checkpoint_every_steps: 50
  optim:
    name: adamw
    lr: 0.0005
    weight_decay: 0.0001
  schedule:
    name: cosine
    warmup_steps: 20
