# Slurm cluster via submitit: python -m lunar_exp.train -m ... hydra/launcher=lunar_slurm
# hydra.launcher.partition=NAME. One GPU job per run, as the paper trained on CUDA.
defaults:
  - submitit_slurm
timeout_min: 240
nodes: 1
tasks_per_node: 1
cpus_per_task: 16
gpus_per_node: 1
mem_gb: 32
partition: null
