# @package _global_
# Ablation: the default reward, trained without domain randomization.
defaults:
  - /reward/peak_led@reward      # the default reward
  - override /randomization: none
  - _self_
