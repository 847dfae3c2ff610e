# @package _global_
# Ablation: end-to-end joint targets over the whole joint range, no nominal posture and no
# controller underneath (paper 5.1).
task:
  action:
    residual: false
    base: nominal
