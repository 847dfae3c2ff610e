# Ablation: no episode-peak growth penalty (paper 5.2.2).
defaults:
  - peak_led                    # the default reward, minus what this variant removes
  - _self_
terms:
  peak_growth_lin: null
  peak_growth_ang: null
