# Table I variant "full": full TransGraspNet-Det (E-CBAM + Edge Branch). Layer over a det_*.yaml preset:
#   transgrasp train det --config configs/det_lite.yaml --config configs/det_variant_full.yaml ...
model:
  attention: {enabled: true}
  edge: {enabled: true}
