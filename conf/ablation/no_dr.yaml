# @package _global_
# Ablation arm: trained without domain randomization (conf/variant/no_dr.yaml); scored on the
# same test episodes as every arm.
defaults:
  - override /variant: no_dr
study:
  name: ablation
  arm: no_dr
