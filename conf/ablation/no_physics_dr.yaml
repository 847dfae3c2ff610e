# @package _global_
# Ablation arm: trained with the landing randomized but the physics the identification leaves
# unpinned fixed at its identified values (conf/variant/no_physics_dr.yaml): what drawing them
# buys on test episodes that draw them.
defaults:
  - override /variant: no_physics_dr
study:
  name: ablation
  arm: no_physics_dr
