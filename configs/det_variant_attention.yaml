# Table I variant "attention": + E-CBAM only. Layer over a det_*.yaml preset:
#   transgrasp train det --config configs/det_lite.yaml --config configs/det_variant_attention.yaml ...
model:
  attention: {enabled: true}
  edge: {enabled: false}
