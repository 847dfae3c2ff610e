# Ablation: stabilization terms charged before touchdown too (no contact gate, paper 4.4).
defaults:
  - peak_led                    # the default reward, minus what this variant removes
  - _self_
terms:
  normal_velocity:     {params: {gated: false}}
  tangential_velocity: {params: {gated: false}}
  attitude:            {params: {gated: false}}
  angular_velocity:    {params: {gated: false}}
