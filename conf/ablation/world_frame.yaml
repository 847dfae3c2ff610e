# @package _global_
# Ablation arm: world-frame observations instead of the terrain-aware ones (the policy's view
# only; conf/variant/world_frame.yaml).
defaults:
  - override /variant: world_frame
study:
  name: ablation
  arm: world_frame
