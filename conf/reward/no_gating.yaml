# Ablation: stabilization terms charged before touchdown too (no contact gate, paper 4.4).
defaults:
  - paper
  - _self_
terms:
  normal_velocity:     {params: {gated: false}}
  tangential_velocity: {params: {gated: false}}
  attitude:            {params: {gated: false}}
  angular_velocity:    {params: {gated: false}}
