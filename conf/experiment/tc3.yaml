# @package _global_
# Train and evaluate on the paper's test condition 3 (conf/scenario/tc3.yaml); soil, inertia,
# CoM, touchdown gap and attitude jitter stay randomized as in conf/randomization.
defaults:
  - override /scenario: tc3
train_on_scenario: true
