# The classical baseline (policy=impedance; lunar_exp/rl/impedance.py, docs/formulation.md
# "Classical baseline"): joint impedance about a shortened or lengthened posture, touchdown
# velocity matching and attitude leveling, through the same residual PD targets as the
# learned policy. Not in the paper: tuned over the randomized envelope by
# experiments/tune_impedance.py (experiments/results/impedance_tuning.json: 100 evaluations of
# 32 episodes, the best that also stands still on 8 deg; tests/test_impedance.py checks these
# values against it). The PD's own gains (1, 1, 0, 0, -, 0, 0) are the nominal posture.
name: impedance
stiffness_scale: 0.8156       # rho: the spring, x the PD's Kp
damping_scale: 1.0236         # eta: the damper, x the PD's Kd
extension: -0.0735            # m: every leg lengthened (< 0: shortened) along the body's vertical
retraction: 0.3284            # beta: share of the body's descent below retraction_start by which
retraction_start: 0.57        # m of clearance: every leg's target shortens (velocity matching)
attitude_gain: 4.8881         # m of leg extension per m of corner height error
attitude_rate_gain: 0.0029    # s: the same per m/s of corner height rate
