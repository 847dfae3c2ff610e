# @package _global_
# Ablation arm: without the impact-peak terms, barriers, step peaks, peak growth and terminal
# peaks (paper 5.3.3; conf/reward/no_peak.yaml).
defaults:
  - override /reward: no_peak
study:
  name: ablation
  arm: no_peak
