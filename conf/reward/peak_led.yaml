# The paper's table with our scalings chosen so that the landing's impacts, not the standing
# that follows, decide the return (docs/formulation.md "Peak-led scaling"): the acceleration
# barriers count the excess over the limit in units of the limit (u = 1 at twice the limit,
# not at the abort) and, past u = 0.5 (1.5 x the limit), rise along their tangent, so every
# larger peak costs more (a cap of 0.99, flat beyond it, would be flat above 1.99 x the limit,
# where the peaks are: docs/studies/formulation_ablation.md); the height barrier guards a 5 cm strike
# margin (the success window still needs 0.15 m at rest); torque effort in fractions of the
# torque limit.
defaults:
  - paper
  - _self_
terms:
  lin_acc_barrier: {params: {span: limit, cap: 0.5, beyond_cap: linear}}
  ang_acc_barrier: {params: {span: limit, cap: 0.5, beyond_cap: linear}}
  height_barrier: {params: {floor: 0.05}}
  torque_effort: {params: {scale: "${robot.pd.torque_limit}"}}
