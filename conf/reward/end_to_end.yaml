# @package _global_
# Ablation: end-to-end joint targets over the whole joint range, no nominal posture (paper 5.1).
defaults:
  - /reward/peak_led@reward       # the default reward, as the residual policy's
  - _self_
task:
  action:
    residual: false
    base: nominal                 # targets over the whole range: no controller underneath
