# Limits, terminations, success and phase rules (the paper's limit and success tables).
limits:
  lin_acc: {limit: 2.0, abort: 10.2}      # m/s^2, body linear acceleration without gravity
  ang_acc: {limit: 12.0, abort: 30.0}     # rad/s^2
  tilt_deg: 20.0                          # body z vs support direction: beyond it -> termination
# The linear acceleration the limits, peaks and rewards read (docs/formulation.md "Peaks"):
# braking: deceleration along the support direction + tangential part once touched (free fall
# reads 0); kinematic: |a| of the body (free fall reads g: every landing's peak >= 1.62).
impact_measure: braking
# Over what the step peaks are taken: substep (every 2 ms physics step) | control_step (the
# mean acceleration of each 20 ms control step). docs/studies/peak_sources.md.
impact_window: substep
success:                                  # stability window (success table)
  roll_pitch_deg: 2.0
  normal_velocity: 0.04                   # m/s
  tangential_velocity: 0.05               # m/s
  angular_velocity: 0.125                 # rad/s
  min_clearance: 0.15                     # m
  contact_ratio: 0.75                     # >= 3 of 4 feet
  window: 0.9                             # s, held continuously
  terminate: false                        # true: a successful landing ends the episode. false
                                          # (ours, by evidence: docs/formulation.md "Formulation
                                          # by evidence"): the bonus is paid once, the episode
                                          # runs on, so finishing sooner pays nothing
buffering:                                # buffering sufficiency (docs/formulation.md)
  stroke_fraction: 0.5                    # of the stroke needed to stop v_td at the lin_acc limit
  min_stroke: 0.01                        # m, floor for very slow touchdowns
phases:
  rest_velocity: 0.0                      # m/s: dissipation ends when v_n first rises above this
observation:
  frame: terrain                          # terrain (support-direction frame) | world
  contact_force_threshold: 1.0            # N, a foot is in contact above this normal force
  extra: []                               # ours, after the paper's terms: [accelerometer] adds
                                          # the body IMU's mean reading over the last control
                                          # step (docs/formulation.md "Observations")
action:                                   # policy output a in [-1, 1]^12 (paper section 5.1)
  residual: true                          # target = nominal + scale * a; false: a spans the range
  base: impedance                         # impedance (ours, by evidence: docs/formulation.md
                                          # "Residual base"): a added to the classical
                                          # controller's action (conf/controller); nominal: a
                                          # about the nominal posture (the paper's residual)
  scale_deg: 25.0                         # residual authority per joint
  space: joints                           # joints: a is the 12 joint residuals or targets (the
                                          # paper's); gains (ours, needs base=impedance): a
                                          # modulates the base controller's per-leg stiffness,
                                          # damping and leg extension every control step
                                          # (docs/formulation.md "Variable impedance")
  gains:                                  # space=gains: what a = +-1 per leg spans
    stiffness_factor: 2.0                 # rho x f^a: 1/2 to 2 x the controller's stiffness
    damping_factor: 2.0                   # eta x f^a
    extension_range: 0.06                 # m, e + r a (the leg-length schedules' range,
                                          # studies/oracle.py)
