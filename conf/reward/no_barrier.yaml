# Ablation: no barrier between the acceleration limits and the abort thresholds (paper 5.2.3).
defaults:
  - peak_led                    # the default reward, minus what this variant removes
  - _self_
terms:
  lin_acc_barrier: null
  ang_acc_barrier: null
