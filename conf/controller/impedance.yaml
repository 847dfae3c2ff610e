# The classical baseline (policy=impedance; lunar_exp/rl/impedance.py, docs/formulation.md
# "Classical baseline"): joint impedance about a shortened or lengthened posture, touchdown
# velocity matching and attitude leveling, through the same residual PD targets as the
# learned policy. Not in the paper: tuned over the randomized envelope by
# experiments/tune_impedance.py (experiments/results/impedance_tuning.json: 100 evaluations of
# 32 episodes; tests/test_impedance.py checks these values against it). The PD's own gains
# (1, 1, 0, 0, -, 0, 0) are the nominal posture.
name: impedance
stiffness_scale: 0.9056       # rho: the spring, x the PD's Kp
damping_scale: 0.9244         # eta: the damper, x the PD's Kd
extension: -0.0806            # m: every leg lengthened (< 0: shortened) along the body's vertical
retraction: 0.3532            # beta: share of the body's descent below retraction_start by which
retraction_start: 0.5741      # m of clearance: every leg's target shortens (velocity matching)
attitude_gain: 4.6401         # m of leg extension per m of corner height error
attitude_rate_gain: -0.029    # s: the same per m/s of corner height rate
