# Paper 8.1, hardware test condition 1: 200 kg, 0.3 m/s vertical, 0 deg, no protrusions.
defaults:                      # absolute: the paper's envelope, whatever the training
  - /randomization/paper@envelope   # randomization is; `randomization` entries replace its
  - _self_                          # entries whole (lunar_exp.envs.factory.scenario_randomization)
name: tc1
description: "200 kg, 0.3 m/s vertical, 0 deg slope, no protrusions"
randomization:
  total_mass:          {distribution: fixed, value: 200.0}
  vertical_velocity:   {distribution: fixed, value: 0.3}
  horizontal_velocity: {distribution: fixed, value: 0.0}
  slope:               {distribution: fixed, value: 0.0}
  protrusion_count:    {distribution: fixed, value: 0}
  # The rig's mass distribution: every condition's per-leg peak FZ is higher on the rear and
  # the right legs (TC1 52.4 % / 52.4 %, TC2 51.7 % / 52.3 %, TC3 51.3 % / 51.8 %); a static
  # split over feet ~1.3 m from the centre puts the CoM 0.05 m rear and right
  # (docs/formulation.md, "The test conditions as flown").
  com_offset:          {distribution: fixed, value: -0.05}
  # An uneven touchdown: the hardware's roll changes by 0.58 deg (8.70 -> 8.12) and its pitch by
  # a tenth of that, so the body meets the ground rolled by 0.58 deg about its x axis.
  attitude_jitter:     {distribution: fixed, value: 0.58}
  jitter_axis:         {distribution: fixed, value: 0.0}
