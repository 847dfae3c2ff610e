# No randomization: every episode is the nominal one of conf/env and conf/robot.
total_mass:           {distribution: fixed, value: "${robot.total_mass}"}
inertia_scale:        {distribution: fixed, value: 1.0}
com_offset:           {distribution: fixed, value: 0.0}
vertical_velocity:    {distribution: fixed, value: 0.5}    # m/s, middle of the paper's 0.3-0.8
horizontal_velocity:  {distribution: fixed, value: 0.0}
horizontal_direction: {distribution: fixed, value: 0.0}
slope:                {distribution: fixed, value: "${env.slope}"}
slope_azimuth:        {distribution: fixed, value: "${env.slope_azimuth}"}
protrusion_count:     {distribution: fixed, value: "${env.protrusions.count}"}
friction_angle:       {distribution: fixed, value: "${env.soil.internal_friction_angle}"}
stiffness_modulus:    {distribution: fixed, value: "${env.soil.stiffness_modulus}"}
initial_gap:          {distribution: fixed, value: 0.03}
attitude_jitter:      {distribution: fixed, value: 0.0}
jitter_axis:          {distribution: uniform, range: [-180.0, 180.0]}  # no effect at zero jitter; drawn, so the stream is the same
# The physics the hardware's tables do not pin (docs/formulation.md, "Physics the tables do
# not pin"): drawn after the rocks; fixed at the model's nominal values unless said.
soil_damping_ratio:   {distribution: fixed, value: "${env.soil.damping_ratio}"}
yield_pressure:       {distribution: fixed, value: "${env.soil.compaction.yield_pressure}"}    # kPa
soil_viscosity:       {distribution: fixed, value: "${env.soil.compaction.viscosity}"}        # kPa s/m
soil_hardening:       {distribution: fixed, value: "${env.soil.compaction.hardening}"}        # kPa/m
motor_damping:        {distribution: fixed, value: "${robot.motor_damping}"}                  # N m s/rad
motor_armature:       {distribution: fixed, value: "${robot.motor_armature}"}                 # kg m^2
ankle_stiffness:      {distribution: fixed, value: "${robot.leg.ankle.stiffness}"}            # N m/rad
interface_friction:   {distribution: fixed, value: "${env.soil.interface_friction}"}          # delta / phi
