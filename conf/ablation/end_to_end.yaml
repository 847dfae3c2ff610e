# @package _global_
# Ablation arm: no residual structure, end-to-end joint targets over the whole joint range
# (paper 5.1; conf/variant/end_to_end.yaml).
defaults:
  - override /variant: end_to_end
study:
  name: ablation
  arm: end_to_end
