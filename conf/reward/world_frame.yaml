# @package _global_
# Ablation: the default reward with world-frame observations instead of terrain-aware ones.
defaults:
  - /reward/peak_led@reward      # the default reward
  - _self_
task:
  observation:
    frame: world
