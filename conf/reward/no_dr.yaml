# @package _global_
# Ablation: the paper's reward, trained without domain randomization.
defaults:
  - /reward/paper@reward
  - override /randomization: none
  - _self_
