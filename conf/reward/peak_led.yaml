# The paper's table with our three scalings chosen so that the landing's impacts, not the
# standing that follows, decide the return (docs/formulation.md "Peak-led scaling"): the
# acceleration barriers count the excess over the limit in units of the limit (u = 1 at twice
# the limit, not at the abort); the height barrier guards a 5 cm strike margin (the success
# window still needs 0.15 m at rest); torque effort in fractions of the torque limit.
defaults:
  - paper
  - _self_
terms:
  lin_acc_barrier: {params: {span: limit}}
  ang_acc_barrier: {params: {span: limit}}
  height_barrier: {params: {floor: 0.05}}
  torque_effort: {params: {scale: "${robot.pd.torque_limit}"}}
