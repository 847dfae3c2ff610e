# @package _global_
# Ablation: trained without domain randomization (every training episode the nominal one).
# Evaluation scenarios are absolute (conf/scenario), so it scores the same episodes as any run.
defaults:
  - override /randomization: none
