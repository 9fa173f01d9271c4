# Table I variant "edge": + Edge Branch only. Layer over a det_*.yaml preset:
#   transgrasp train det --config configs/det_lite.yaml --config configs/det_variant_edge.yaml ...
model:
  attention: {enabled: false}
  edge: {enabled: true}
