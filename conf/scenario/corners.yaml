# The hard corner of the randomization envelope (soak test): heaviest robot, fastest landing,
# steepest slope, all protrusions.
defaults:                      # absolute: the paper's envelope, whatever the training
  - /randomization/paper@envelope   # randomization is; `randomization` entries replace its
  - _self_                          # entries whole (lunar_exp.envs.factory.scenario_randomization)
name: corners
description: "360 kg, 0.8 m/s vertical + 0.2 m/s horizontal, steepest slope, all protrusions"
randomization:
  total_mass:          {distribution: fixed, value: 360.0}
  vertical_velocity:   {distribution: fixed, value: 0.8}
  horizontal_velocity: {distribution: fixed, value: 0.2}
  slope:               {distribution: fixed, value: "${env.slope}"}
  protrusion_count:    {distribution: fixed, value: "${env.protrusions.max_count}"}
