# @package _global_
# Ablation arm: without the episode-peak growth terms (paper 5.2.2; conf/reward/no_peak_growth.yaml).
defaults:
  - override /reward: no_peak_growth
study:
  name: ablation
  arm: no_peak_growth
