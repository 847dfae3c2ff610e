"""Interleaved A/B of the BatchedCollector between two checkouts of this project.

Prints the BatchedCollector's collection rate (frames/s) of the checkout TREE at N envs,
`rounds` times, as JSON. Run it alternately for two trees (each with PYTHONPATH=TREE and a
Python whose site-packages lack the editable install) to compare code on this drifting VM:
    for i in 1 2 3 4; do for t in /work/before /work/main; do
      PYTHONPATH=$t python benchmarks/ab_collect.py $t 16 2; done; done
"""
import json, sys
tree, n, rounds = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
sys.path.insert(0, tree + "/benchmarks")
import torch
import throughput as T
from lunar_exp.config import compose
from lunar_exp.envs.batched import BatchedLandingEnv
torch.set_num_threads(1)
cfg = compose([])
out = []
for _ in range(rounds):
    env = BatchedLandingEnv(cfg, n, seed=0, nthread=2)
    out.append(T.collect_fps(T.batched_collector, env, T.actor(cfg, True), n * 400, n * 64))
    env.close()
print(json.dumps(out))
