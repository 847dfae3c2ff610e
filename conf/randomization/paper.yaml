# Domain randomization (paper section 6.3) as data: target -> {distribution, range | value}.
# distribution: uniform (range [low, high]), integer (range, inclusive), fixed (value).
# Each episode draws every target once, in lunar_exp/sim/episode.py's order.
total_mass:           {distribution: uniform, range: [200.0, 360.0]}   # kg (Table 1)
inertia_scale:        {distribution: uniform, range: [0.85, 1.15]}     # x box inertia of the body
com_offset:           {distribution: uniform, range: [-0.03, 0.03]}    # m, body CoM shift in x and y
vertical_velocity:    {distribution: uniform, range: [0.3, 0.8]}       # m/s downward (world)
horizontal_velocity:  {distribution: uniform, range: [0.0, 0.2]}       # m/s (world)
horizontal_direction: {distribution: uniform, range: [-180.0, 180.0]}  # deg, relative to heading
slope:                {distribution: uniform, range: [0.0, "${env.slope}"]}  # deg
slope_azimuth:        {distribution: uniform, range: [-180.0, 180.0]}  # deg
protrusion_count:     {distribution: integer, range: [0, "${env.protrusions.max_count}"]}
friction_angle:       {distribution: uniform, range: [30.0, 45.0]}     # deg (lunar regolith)
stiffness_modulus:    {distribution: uniform, range: [840.0, 2800.0]}  # kPa/m (soil table)
initial_gap:          {distribution: uniform, range: [0.02, 0.06]}     # m, lowest foot above terrain
attitude_jitter:      {distribution: uniform, range: [0.0, 2.0]}       # deg of tilt off the slope
jitter_axis:          {distribution: uniform, range: [-180.0, 180.0]}  # deg, direction of its tilt axis (0: about x)
# The physics the hardware's tables do not pin (docs/formulation.md, "Physics the tables do
# not pin"): drawn after the rocks. Those the identification's profile leaves flat over its
# whole search bound (experiments/results/identification_tc1_tc2_profile.json) are drawn over
# that bound (experiments/identify.py gives each bound's reason); the pinned ones are fixed at
# the identified values.
soil_damping_ratio:   {distribution: fixed, value: "${env.soil.damping_ratio}"}
yield_pressure:       {distribution: uniform, range: [0.3, 20.0]}      # kPa
soil_viscosity:       {distribution: uniform, range: [0.0, 40.0]}      # kPa s/m
soil_hardening:       {distribution: uniform, range: [20.0, 2800.0]}   # kPa/m
motor_damping:        {distribution: uniform, range: [0.0, 5.0]}       # N m s/rad
motor_armature:       {distribution: fixed, value: "${robot.motor_armature}"}                 # kg m^2
ankle_stiffness:      {distribution: uniform, range: [5.0, 500.0]}     # N m/rad
interface_friction:   {distribution: fixed, value: "${env.soil.interface_friction}"}          # delta / phi
