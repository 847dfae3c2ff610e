# A2C (synchronous advantage actor-critic; lunar_exp/rl/algorithms/a2c.py): not the paper's
# algorithm. The registry's second entry, with the same networks, collection and budget as
# conf/algo/ppo.yaml; its own keys only. `python -m lunar_exp.train algo=a2c`.
name: a2c
hidden: [512, 512]
activation: elu
num_envs: 16
rollout_length: 64          # A2C's short rollouts: 64 x 16 envs = 1,024 frames per update
total_frames: 600_000
collect_threads: 1
collector: auto
critic_inputs: privileged
init_std: 0.1
matmul_dtype: auto
lr: 7.0e-4                  # SB3's A2C default
gamma: 0.99
gae_lambda: 0.95
entropy_coef: 0.0
value_coef: 0.5
max_grad_norm: 0.5
reward_scale: 0.01
