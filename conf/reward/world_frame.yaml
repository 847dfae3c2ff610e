# @package _global_
# Ablation: the paper's reward with world-frame observations instead of terrain-aware ones.
defaults:
  - /reward/paper@reward
  - _self_
task:
  observation:
    frame: world
