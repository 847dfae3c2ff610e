# The paper's hardware measurements (section 8), as data: what the sim tables are compared to.
# Not a config group; read by lunar_exp/analysis/tables.py. Legs 1-4 (M01-1..4) are mapped to
# our legs fl, fr, rl, rr in that order (the paper does not give the layout).
# Rows: [hip_roll, hip_pitch, knee_pitch]; forces: [FX, FY, FZ, MX, MY, MZ] (N, N m);
# touchdowns: durations in ms, "rest" = stays in contact to the end; attitude: [pitch, roll, yaw] deg.
tc1:
  motor_speed_rpm: [[73, 911, 545], [91, 721, 399], [3, 780, 461], [73, 882, 527]]
  joint_torque_nm: [[9.66, 75.69, 31.82], [16.73, 84.51, 31.43], [3.92, 101.5, 30.96], [17.36, 96.05, 35.87]]
  touchdowns_ms: [[5, 667, rest], [rest], [rest], [4, rest]]
  foot_wrench:
    - [36.66, -24.19, 273.20, -8.67, -170.60, -9.07]
    - [-27.38, 16.08, 313.29, 33.13, -180.58, 10.19]
    - [-77.62, 22.62, 312.68, -7.26, -184.85, 10.74]
    - [-56.51, -35.80, 332.34, -11.93, -188.11, -13.75]
  attitude_deg:
    first_touchdown: [22.44, 8.70, 39.02]
    max_deflection: [22.42, 8.12, 39.73]
    completion: [22.37, 8.15, 39.65]
    max_deviation: [0.07, 0.58, 0.71]
  paper_sim_vs_measured:   # the paper's own comparison: [measured, simulated] max values
    hip_pitch: {speed_rpm: [911, 884], torque_nm: [75.69, 81.73]}
    knee_pitch: {speed_rpm: [545, 551], torque_nm: [31.82, 39.21]}
tc2:
  motor_speed_rpm: [[51, 944, 659], [95, 966, 637], [98, 1175, 651], [95, 1153, 684]]
  joint_torque_nm: [[10.91, 84.44, 35.96], [19.35, 96.4, 38.65], [8.91, 114.19, 37.15], [24.02, 106.1, 41.53]]
  touchdowns_ms: [[4, 644, rest], [4, 713, rest], [4, 4, 18, 3, rest], [4, rest]]
  foot_wrench:
    - [40.47, -26.1, 317.7, -9.55, -187.47, -8.02]
    - [35.84, -22.89, 353.34, 25.62, -197.34, -9.99]
    - [-94.09, 33.34, 345.5, 7.98, -200.17, 13.08]
    - [-72.14, -41.04, 372.29, -17.94, -202.79, -15.09]
  attitude_deg:
    first_touchdown: [23.00, 9.13, 30.63]
    max_deflection: [22.96, 8.24, 31.31]
    completion: [22.96, 8.34, 31.31]
    max_deviation: [0.04, 0.89, 0.68]
  paper_sim_vs_measured:
    hip_pitch: {speed_rpm: [944, 1063], torque_nm: [84.44, 72.81]}
    knee_pitch: {speed_rpm: [659, 647], torque_nm: [35.96, 22.26]}
tc3:
  motor_speed_rpm: [[300, 1585, 1124], [355, 1149, 919], [227, 2288, 1146], [318, 2482, 1124]]
  joint_torque_nm: [[62.1, 98.58, 85.56], [95.75, 126.15, 89.69], [30.71, 138.06, 95.65], [63.1, 134.47, 76.31]]
  touchdowns_ms: [[3, 921], [4, 912], [4, 3, 4, 754], [5, rest]]
  foot_wrench:
    - [-315.73, 110.64, 528.84, 82.06, -216.11, 49.02]
    - [-260.42, -208.21, 549.78, 63.32, -227.44, -102.15]
    - [-317.58, 222.36, 539.44, 54.66, -288.84, 75.16]
    - [-227.97, 283.05, 596.76, 83.51, -337.47, -101.14]
  attitude_deg:
    first_touchdown: [21.82, 9.27, -94.98]
    max_deflection: [21.86, 2.22, -92.35]
    completion: [22.38, 3.15, -92.89]
    max_deviation: [0.56, 7.05, 2.63]
