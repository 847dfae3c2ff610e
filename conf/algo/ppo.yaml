# The paper's PPO table. Learning rate and total steps are not given there: our choices,
# with reasons, are in docs/formulation.md ("Training choices").
name: ppo
hidden: [512, 512]          # actor and critic MLP layers
activation: elu
num_envs: 16                # parallel envs
rollout_length: 2048        # the table's rollout length: steps per env per update (SB3's n_steps,
                            # whose PPO arguments the table lists): 2048 x 16 envs = 32,768 frames
                            # per update (docs/formulation.md "Rollout length")
minibatch_size: 2048        # batch size (16 minibatches per epoch)
epochs: 5                   # epochs per update
gamma: 0.99
gae_lambda: 0.95
clip_epsilon: 0.2
target_kl: 0.12
kl_stop: epoch              # where target_kl ends an update: epoch (ours, by evidence): after an
                            # epoch whose mean KL estimate (k1) exceeds it | minibatch (SB3's, whose
                            # arguments the table lists; lands harder): before any minibatch step
                            # whose KL estimate (k3) exceeds 1.5 x target_kl (docs/formulation.md
                            # "KL stop")
entropy_coef: 0.0
value_coef: 0.5
max_grad_norm: 0.5
lr: 3.0e-4                  # not in the paper: SB3's default, whose other defaults the table keeps;
                            # measured against 1e-4 and 1e-3 (docs/studies/rollout_length.md)
lr_schedule: constant       # constant | linear: lr x (1 - frames / total_frames), to 0 at the end
total_frames: 600_000       # not in the paper: ~1,500 episodes of 400 steps (19 updates), ~15 min
                            # alone on 2 CPU cores, 22-28 two at a time (the budget: a seed in
                            # <= 30 min, evaluations included)
critic_inputs: privileged   # privileged (ours, by evidence: docs/formulation.md "Critic inputs"):
                            # the critic also reads the task's state and the episode's parameters
                            # (task/landing CRITIC_STATE; asymmetric actor-critic); the actor never
                            # does | observation: the critic sees what the actor sees
init_std: 0.1               # initial action std: small, so exploring stays near the nominal landing
reward_scale: 0.01          # PPO learns from reward x this (returns of order 1); logs are unscaled
normalize_advantage: true
collect_threads: 1          # torch threads while collecting (the update uses the top-level threads)
collector: auto             # auto: the fast BatchedCollector on env.backend=batched, torchrl's
                            # Collector otherwise | batched | torchrl (same batches, slower)
matmul_dtype: auto          # the hidden layers' matmuls, forward and backward (mixed precision;
                            # outputs, losses, ratios and Adam float32): auto (bfloat16 on a CPU
                            # with native bf16, else float32, e.g. CUDA) | bfloat16 | float32
recompute_advantage: false  # false: GAE once per batch (as SB3, CleanRL); true: before every
                            # epoch with the critic of that epoch (torchrl's PPO examples)
