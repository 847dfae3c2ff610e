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
  # The rig's mass distribution: every condition's per-leg peak FZ is higher on the rear and
  # the right legs (TC1 52.4 % / 52.4 %, TC2 51.7 % / 52.3 %, TC3 51.3 % / 51.8 %); a static
  # split over feet ~1.3 m from the centre puts the CoM 0.05 m rear and right
  # (docs/formulation.md, "The test conditions as flown").
  com_offset:          {distribution: fixed, value: -0.05}
  # An uneven touchdown: the hardware's roll changes by 0.89 deg (9.13 -> 8.24) and its pitch by
  # a tenth of that, so the body meets the ground rolled by 0.89 deg about its x axis.
  attitude_jitter:     {distribution: fixed, value: 0.89}
  jitter_axis:         {distribution: fixed, value: 0.0}
