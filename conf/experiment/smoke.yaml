# @package _global_
# The whole pipeline on a tiny budget (well under 2 minutes on 2 cores): try the platform, CI.
algo:
  hidden: [64, 64]
  num_envs: 8
  rollout_length: 64          # x 8 envs: 512 frames per update
  minibatch_size: 256
  epochs: 2
  total_frames: 2048
env:
  episode_steps: 100
task:
  success:
    window: 0.5
eval:
  every: 2
  episodes: 4
  video_every: 0
checkpoint:
  every: 2
