"""Soak: many episodes at the corner of the randomization envelope (scenario=corners) with
uniformly random actions, the most violent inputs the policy can give. Counts episodes,
termination causes and crashes (any exception out of the env), and reports resident memory at
start and end. Writes benchmarks/results/soak.json.
Usage: python benchmarks/soak.py [--episodes 10000] [--envs 64]
"""
from __future__ import annotations

import argparse
import json
import resource
import time
import traceback
from collections import Counter
from pathlib import Path

import torch
from torchrl.envs.utils import step_mdp

from lunar_exp.config import compose
from lunar_exp.envs.factory import make_env, scenario_randomization
from lunar_exp.task.terminations import CAUSES

OUT = Path(__file__).resolve().parent / "results"


def rss_mib() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--episodes", type=int, default=10_000)
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    torch.manual_seed(args.seed)
    cfg = compose(["scenario=corners"])
    rand = scenario_randomization(cfg)
    env = make_env(cfg, args.envs, seed=args.seed, randomization=rand)
    rss_start = rss_mib()
    causes, crashes, episodes, steps = Counter(), [], 0, 0
    t0 = time.time()
    td = env.reset()
    while episodes < args.episodes:
        try:
            td = env.step(td.set("action", torch.rand(args.envs, 12) * 2 - 1))
            done = td["next", "done"].reshape(-1)
            for c in env.diagnostic(td["next", "diagnostics"], "cause")[done].tolist():
                causes[CAUSES[int(c)]] += 1
            episodes += int(done.sum())
            steps += args.envs
            td = step_mdp(td)
            if done.any():
                td = env.reset(td.set("_reset", done[:, None]))
        except Exception:  # noqa: BLE001 - a crash is what we count
            crashes.append(traceback.format_exc(limit=3))
            env = make_env(cfg, args.envs, seed=args.seed + len(crashes), randomization=rand)
            td = env.reset()
    wall = time.time() - t0
    res = {"scenario": "corners", "episodes": episodes, "env_steps": steps, "crashes": len(crashes),
           "crash_traces": crashes[:5], "causes": dict(causes), "wall_s": round(wall, 1),
           "steps_per_s": round(steps / wall), "rss_mib_start": round(rss_start, 1),
           "rss_mib_end": round(rss_mib(), 1),
           "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1)}
    from lunar_exp.results import provenance, write_json
    write_json(OUT / "soak.json", res, provenance(), indent=2)
    print(json.dumps(res))


if __name__ == "__main__":
    main()
