# Paper 8.2, hardware test condition 2: 250 kg, 0.3 m/s vertical, 0 deg, no protrusions.
name: tc2
description: "250 kg, 0.3 m/s vertical, 0 deg slope, no protrusions"
randomization:
  total_mass:          {distribution: fixed, value: 250.0}
  vertical_velocity:   {distribution: fixed, value: 0.3}
  horizontal_velocity: {distribution: fixed, value: 0.0}
  slope:               {distribution: fixed, value: 0.0}
  protrusion_count:    {distribution: fixed, value: 0}
