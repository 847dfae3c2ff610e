# @package _global_
# Ablation arm: without the barrier between the acceleration limits and the aborts (paper
# 5.2.3; conf/reward/no_barrier.yaml).
defaults:
  - override /reward: no_barrier
study:
  name: ablation
  arm: no_barrier
