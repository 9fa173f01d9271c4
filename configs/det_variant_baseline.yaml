# Table I variant "baseline": Mask R-CNN baseline (no E-CBAM, no Edge Branch). Layer over a det_*.yaml preset:
#   transgrasp train det --config configs/det_lite.yaml --config configs/det_variant_baseline.yaml ...
model:
  attention: {enabled: false}
  edge: {enabled: false}
