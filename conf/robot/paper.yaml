# The lunar quadruped of the paper's Table 1 (dimensions, masses, joint ranges, spring) and its
# PD table (Kp, Kd, torque limit). Everything the MJCF builder needs comes from here.
name: lunar_quadruped
total_mass: 280.0            # kg, compile-time mass (mid-range); randomization resamples 200-360
body:
  size: [1.45, 1.45, 0.4]    # m, length x width x height (Table 1)
leg:
  thigh_length: 0.5          # m (Table 1)
  shank_length: 0.5          # m (Table 1)
  link_radius: 0.03          # m, capsule radius of thigh/shank (not in the paper; visual + inertia)
  joint_mass: 3.0            # kg per actuated joint (Table 1): hip-roll motor on the body,
                             # hip-pitch and knee motors (PFBM drive) on the hip link
  thigh_mass: 2.1            # kg (Table 1)
  shank_mass: 1.2            # kg (Table 1)
  foot_mass: 0.6             # kg (Table 1)
  # Flat circular foot pad on a passive ankle (docs/formulation.md, "Feet"). Not in the paper:
  # the radius sets the area pi r^2 that carries the soil pressure; ankle_height keeps the
  # leg's reach of a 0.1 m sphere foot.
  foot_radius: 0.0985        # m; identified on TC1 and TC2 (experiments/identify.py)
  foot_thickness: 0.03       # m
  foot_shape: ellipsoid      # cylinder (flat sole, up to 4 rim contacts) | ellipsoid (one contact point)
  ankle_height: 0.1          # m, shank tip to sole along the pad's axis
  ankle:                     # passive pitch + roll ankle at the shank tip: the pad conforms to
    stiffness: 294.5726      # the ground, and its moments are these (N m/rad, N m s/rad)
    damping: 20.0            # set, not fitted (docs/studies/compacting_regolith.md)
    range_deg: 30.0          # +- about each axis
  hip_inset: 0.0             # m, hip axes sit at the body's bottom corners
  hip_pitch_offset: 0.0989   # m, the hip-pitch axis outboard of the hip-roll axis and the leg
                             # sensor, along the roll axis (the hip link; not in Table 1)
joint_range_deg:             # Table 1
  hip_roll: [-90.0, 90.0]
  hip_pitch: [-90.0, 30.0]
  knee_pitch: [-180.0, 70.0]
# Drive train, on the three motor coordinates (hip roll, hip pitch, and the knee motor's
# shank-to-hip-link angle): gearbox viscous friction and reflected rotor inertia, both at the
# joint side. Not in the paper: identified on TC1 and TC2 (experiments/identify.py,
# experiments/results/identification_tc1_tc2.json).
motor_damping: 1.4532        # N m s/rad
motor_armature: 1.8918       # kg m^2 (rotor inertia x gear ratio^2)
spring:                      # knee tension spring of the PFBM (Table 1)
  stiffness: 6000.0          # N/m
  free_length: 0.21          # m; tension-only: no force at or below this length
  # The anchors are not in the paper. The thigh's puts the spring at its free length in the
  # nominal posture, as Table 1 gives it no preload (fitted free, it went to the housing and the
  # knee motor held 79 N m in flight: docs/studies/compacting_regolith.md); the shank's is
  # identified on TC1 and TC2 (experiments/identify.py).
  thigh_anchor: taut_at_stance  # m along the thigh from the hip axis, or taut_at_stance
  shank_anchor: 0.1342       # m, lever behind the knee axis on the shank
pd:                          # PD table; applied at the physics rate inside MuJoCo
  kp: 210.0                  # N m/rad
  kd: 21.0                   # N m s/rad
  torque_limit: 140.0        # N m
gear_ratio: 112.9            # motor rpm = gear_ratio x joint rpm (the paper's tables give motor
                             # speed, not the ratio): identified on TC1 and TC2 (experiments/identify.py)
# Nominal landing posture (degrees). At zero the thigh points horizontally outward from the hip
# and the shank continues it. Not in the paper: identified on TC1 and TC2 (experiments/identify.py)
# from its motor speeds and torques, the leg sensor's lever |MY| / FZ (the foot ~0.6 m
# outboard of the mount) and the stance coming to rest: a splayed, nearly straight leg.
nominal_posture_deg:
  hip_roll: 0.0
  hip_pitch: -41.3113
  knee_pitch: -10.9651
