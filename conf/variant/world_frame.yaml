# @package _global_
# Ablation: world-frame observations instead of terrain-aware ones (the policy's view only:
# the classical controller under the residual still reads the terrain frame, task/control.py).
task:
  observation:
    frame: world
