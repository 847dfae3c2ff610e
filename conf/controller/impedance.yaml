# The classical baseline (policy=impedance; lunar_exp/rl/impedance.py, docs/formulation.md
# "Classical baseline"): joint impedance about an extended posture plus attitude leveling,
# expressed through the same residual PD targets as the learned policy. Not in the paper:
# tuned over the randomized envelope by experiments/tune_impedance.py (results:
# experiments/results/impedance_tuning.json, which tests/test_impedance.py checks against).
name: impedance
stiffness_scale: 1.0          # rho: the spring about the extended posture, x the PD's Kp
damping_scale: 1.0            # eta: the damper, x the PD's Kd
extension: 0.0                # m: every leg lengthened along the body's vertical
retraction: 0.0               # beta: share of the body's descent below retraction_start by which
retraction_start: 0.6         # m of clearance: every leg's target shortens (velocity matching)
attitude_gain: 0.0            # m of leg extension per m of corner height error
attitude_rate_gain: 0.0       # s: the same per m/s of corner height rate
