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
  # The rig's mass distribution: every condition's per-leg peak FZ is higher on the rear and
  # the right legs (TC1 52.4 % / 52.4 %, TC2 51.7 % / 52.3 %, TC3 51.3 % / 51.8 %); a static
  # split over feet ~1.3 m from the centre puts the CoM 0.05 m rear and right
  # (docs/formulation.md, "The test conditions as flown").
  com_offset:          {distribution: fixed, value: -0.05}
  # Across the slope: the hardware's roll changes by 7.05 deg (9.27 -> 2.22) and its pitch by
  # 0.56, so the 8 deg fall line runs along the body's y axis; the horizontal velocity downhill
  # with it (docs/formulation.md, "The test conditions as flown").
  slope_azimuth:       {distribution: fixed, value: 90.0}
  horizontal_direction: {distribution: fixed, value: 90.0}
