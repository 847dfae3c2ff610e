# Paper 8.3, hardware test condition 3: 250 kg, 0.8 m/s vertical + 0.2 m/s horizontal, 8 deg,
# no protrusions.
name: tc3
description: "250 kg, 0.8 m/s vertical + 0.2 m/s horizontal, 8 deg slope, no protrusions"
randomization:
  total_mass:          {distribution: fixed, value: 250.0}
  vertical_velocity:   {distribution: fixed, value: 0.8}
  horizontal_velocity: {distribution: fixed, value: 0.2}
  slope:               {distribution: fixed, value: 8.0}
  protrusion_count:    {distribution: fixed, value: 0}
