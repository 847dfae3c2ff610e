# The paper's reward table. Each entry: term name (lunar_exp/task/rewards.py registry) ->
# weight and params. Dense terms may be multiplied by the control timestep (weights per
# second) when dt_scaled; terminal terms (terminal_peak_*, failure, success) never. Sign: the
# weight carries the sign of the reward, every term function returns a non-negative raw value.
# The table reads as per-control-step weights (alive -0.01 x 400 steps against a +250 bonus),
# so dense terms are not multiplied by dt; set true to read weights as per-second rates.
dt_scaled: false
terms:
  alive:                {weight: -0.01}
  lin_acc_barrier:      {weight: -50.0, params: {shape: log, cap: 0.99, span: abort}}
  ang_acc_barrier:      {weight: -5.0, params: {shape: log, cap: 0.99, span: abort}}
  step_peak_lin_acc:    {weight: -0.002}
  step_peak_ang_acc:    {weight: -0.001}
  peak_growth_lin:      {weight: -0.05}
  peak_growth_ang:      {weight: -0.02}
  terminal_peak_lin:    {weight: -1.0}
  terminal_peak_ang:    {weight: -0.3}
  normal_velocity:      {weight: -1.2, params: {gated: true}}
  tangential_velocity:  {weight: -2.0, params: {gated: true}}
  attitude:             {weight: -30.0, params: {gated: true}}
  angular_velocity:     {weight: -0.10, params: {gated: true}}
  height_barrier:       {weight: -350.0, params: {floor: 0.15}}
  joint_deviation:      {weight: -0.50}
  joint_velocity:       {weight: -0.03}
  torque_effort:        {weight: -1.0e-4, params: {scale: 1.0}}   # 1: N m
  action_smoothness:    {weight: -1.0e-3}
  contact_ratio:        {weight: 0.15}
  normal_force_variance: {weight: -1.0e-4}
  failure:              {weight: -300.0}
  success:              {weight: 250.0}
