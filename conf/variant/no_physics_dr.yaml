# @package _global_
# Ablation: the landing still randomized, the physics the hardware's tables do not pin
# (conf/randomization/paper.yaml's drawn physics targets) fixed at the identified values, as in
# every model before they were drawn. Each entry keeps its range, unused by a fixed draw.
randomization:
  yield_pressure: {distribution: fixed, value: "${env.soil.compaction.yield_pressure}"}
  soil_viscosity: {distribution: fixed, value: "${env.soil.compaction.viscosity}"}
  soil_hardening: {distribution: fixed, value: "${env.soil.compaction.hardening}"}
  motor_damping: {distribution: fixed, value: "${robot.motor_damping}"}
  ankle_stiffness: {distribution: fixed, value: "${robot.leg.ankle.stiffness}"}
