# @package _global_
# The ablation study's reference arm: the default run, unchanged (python -m experiments.ablation;
# docs/ablation.md). Every other arm of conf/ablation/ is this run minus what it names.
study:
  name: ablation
  arm: full
