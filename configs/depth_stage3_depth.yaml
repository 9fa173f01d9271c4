# Stage 3 of the shipped depth recipe: after stage 2 (configs/depth_stage2_normals.yaml) the glass has the right
# shape but each vessel sits a few cm off in depth (normals do not see an offset); this stage weights the L1 term on
# the glass x12 at a lower learning rate so the offsets come back while the normal and MGR terms keep the shape.
#   transgrasp train depth --config configs/depth_lite.yaml --config configs/depth_stage2_normals.yaml \
#       --config configs/depth_stage3_depth.yaml --init runs/depth_lite_s2 --data DIR --out runs/depth_lite_s3
loss:
  l1_object_weight: 12.0
train:
  max_steps: 150
  checkpoint_every_steps: 50
  optim:
    lr: 0.0003
  schedule:
    warmup_steps: 10
