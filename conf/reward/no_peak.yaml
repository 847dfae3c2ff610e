# Ablation: no impact-peak penalties at all (paper 5.3.3): barriers, step peaks, peak growth
# and terminal peaks removed (null removes a term).
defaults:
  - peak_led                    # the default reward, minus what this variant removes
  - _self_
terms:
  lin_acc_barrier: null
  ang_acc_barrier: null
  step_peak_lin_acc: null
  step_peak_ang_acc: null
  peak_growth_lin: null
  peak_growth_ang: null
  terminal_peak_lin: null
  terminal_peak_ang: null
