# @package _global_
# Ablation arm: the stabilization terms charged before touchdown too, no contact gating
# (paper 4.4; conf/reward/no_gating.yaml).
defaults:
  - override /reward: no_gating
study:
  name: ablation
  arm: no_gating
