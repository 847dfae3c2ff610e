# Paper 8.2, hardware test condition 2: 250 kg, 0.3 m/s vertical, 0 deg, no protrusions.
defaults:                      # absolute: the paper's envelope, whatever the training
  - /randomization/paper@envelope   # randomization is; `randomization` entries replace its
  - _self_                          # entries whole (lunar_exp.envs.factory.scenario_randomization)
name: tc2
description: "250 kg, 0.3 m/s vertical, 0 deg slope, no protrusions"
randomization:
  total_mass:          {distribution: fixed, value: 250.0}
  vertical_velocity:   {distribution: fixed, value: 0.3}
  horizontal_velocity: {distribution: fixed, value: 0.0}
  slope:               {distribution: fixed, value: 0.0}
  protrusion_count:    {distribution: fixed, value: 0}
