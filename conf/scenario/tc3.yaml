# Paper 8.3, hardware test condition 3: 250 kg, 0.8 m/s vertical + 0.2 m/s horizontal, 8 deg,
# no protrusions.
defaults:                      # absolute: the paper's envelope, whatever the training
  - /randomization/paper@envelope   # randomization is; `randomization` entries replace its
  - _self_                          # entries whole (lunar_exp.envs.factory.scenario_randomization)
name: tc3
description: "250 kg, 0.8 m/s vertical + 0.2 m/s horizontal, 8 deg slope, no protrusions"
randomization:
  total_mass:          {distribution: fixed, value: 250.0}
  vertical_velocity:   {distribution: fixed, value: 0.8}
  horizontal_velocity: {distribution: fixed, value: 0.2}
  slope:               {distribution: fixed, value: 8.0}
  protrusion_count:    {distribution: fixed, value: 0}
