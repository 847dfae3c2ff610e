"""Throughput of the layouts, measured in one run on this machine.

  floor      mujoco.rollout of N copies, 10 substeps per control step, PD inside MuJoCo, no
             task logic, no Python per env (1 and 2 threads): the physics floor
  naive      TorchRL Collector over one composer env, the paper's [512, 512] actor in the loop
  batched    TorchRL Collector over the batched env (N = 16 and 64), same actor
  ppo        end-to-end PPO with the paper's settings (16 envs, 2048 frames, 5 epochs), and
             two variants: 2 torch threads while collecting, 64 envs
  rss        peak resident memory of a process stepping the batched env with N = 16 and 256

Prints a table, then one JSON object as the last line; --out writes that JSON to a file.
Usage: python benchmarks/throughput.py [--quick] [--out benchmarks/results/throughput.json]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import mujoco
import mujoco.rollout
import numpy as np
import torch

from lunar_exp.config import compose


def floor_fps(cfg, n_envs: int, nthread: int, steps: int) -> float:
    from lunar_exp.envs.batched import BatchedLandingEnv

    env = BatchedLandingEnv(cfg, n_envs, seed=0, nthread=nthread)
    env.reset()
    models, datas = env.models, [mujoco.MjData(env.models[0]) for _ in range(nthread)]
    state = env.state.copy()
    ctrl = np.repeat(env.ctrl, env.substeps, axis=1)
    out_s = np.zeros((n_envs, env.substeps, env.nstate))
    out_d = np.zeros((n_envs, env.substeps, models[0].nsensordata))
    with mujoco.rollout.Rollout(nthread=nthread) as r:
        r.rollout(models, datas, state, ctrl, nstep=env.substeps, state=out_s, sensordata=out_d)
        t = time.perf_counter()
        for _ in range(steps):
            r.rollout(models, datas, state, ctrl, nstep=env.substeps, skip_checks=True,
                      state=out_s, sensordata=out_d)
            state = out_s[:, -1].copy()
        dt = time.perf_counter() - t
    env.close()
    return n_envs * steps / dt


def collector_fps(cfg, env, frames: int, fpb: int) -> float:
    from torchrl.collectors import Collector

    from lunar_exp.rl.models import build_actor_critic, obs_size

    actor, _, _ = build_actor_critic(cfg.algo, obs_size())
    col = Collector(env, actor, frames_per_batch=fpb, total_frames=frames + fpb)
    it = iter(col)
    next(it)                                   # warm-up batch
    t = time.perf_counter()
    n = 0
    for batch in it:
        n += batch.numel()
    dt = time.perf_counter() - t
    col.shutdown()
    return n / dt


def ppo_fps(cfg, iterations: int, *overrides) -> float:
    from lunar_exp.rl.logger import RunLogger
    from lunar_exp.rl.ppo import train

    fpb = cfg.algo.frames_per_batch
    c = compose(["wandb.mode=disabled", "eval.every=0", "checkpoint.every=0",
                 f"algo.total_frames={fpb * iterations}", "eval.episodes=2", *overrides])
    with tempfile.TemporaryDirectory() as d:
        log = RunLogger(c, d)
        summary = train(c, d, log, progress=False)
        log.close()
    return summary["fps_total"]


def rss_child(n: int) -> float:
    code = ("import resource, torch; from lunar_exp.config import compose;"
            "from lunar_exp.envs.batched import BatchedLandingEnv;"
            f"e = BatchedLandingEnv(compose([]), {n}, seed=0); td = e.reset();"
            "[e.step(td.set('action', torch.zeros(" + str(n) + ", 12))) for _ in range(50)];"
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--quick", action="store_true", help="short measurements (a smoke check)")
    p.add_argument("--out")
    args = p.parse_args()
    q = args.quick
    torch.set_num_threads(2)
    cfg = compose([])
    from lunar_exp.envs.batched import BatchedLandingEnv
    from lunar_exp.envs.torchrl_env import ComposerLandingEnv

    res = {}
    res["floor_fps_1thread"] = floor_fps(cfg, 64, 1, 20 if q else 150)
    res["floor_fps"] = floor_fps(cfg, 64, 2, 20 if q else 150)
    res["naive_fps"] = collector_fps(cfg, ComposerLandingEnv(cfg, seed=0), 400 if q else 4000, 200)
    res["batched_fps_16"] = collector_fps(cfg, BatchedLandingEnv(cfg, 16, seed=0, nthread=2),
                                          2048 if q else 20480, 2048)
    res["batched_fps_64"] = collector_fps(cfg, BatchedLandingEnv(cfg, 64, seed=0, nthread=2),
                                          4096 if q else 40960, 4096)
    res["batched_fps"] = max(res["batched_fps_16"], res["batched_fps_64"])
    res["ppo_fps"] = ppo_fps(cfg, 2 if q else 12)
    res["ppo_fps_collect_threads_2"] = ppo_fps(cfg, 2 if q else 12, "algo.collect_threads=2")
    res["ppo_fps_64_envs"] = ppo_fps(cfg, 2 if q else 12, "algo.num_envs=64")
    res["rss_mib_16"] = rss_child(16)
    res["rss_mib_256"] = rss_child(256)
    res["batched_over_floor"] = res["batched_fps"] / res["floor_fps"]
    res["batched_over_naive"] = res["batched_fps"] / res["naive_fps"]
    res["machine"] = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    rows = [("physics floor, rollout N=64, 1 thread", "floor_fps_1thread"),
            ("physics floor, rollout N=64, 2 threads", "floor_fps"),
            ("Collector over one composer env (naive)", "naive_fps"),
            ("Collector over batched env, N=16", "batched_fps_16"),
            ("Collector over batched env, N=64", "batched_fps_64"),
            ("PPO end to end, paper settings (16 envs)", "ppo_fps"),
            ("  same, 2 torch threads while collecting", "ppo_fps_collect_threads_2"),
            ("  same, 64 envs (not the paper's 16)", "ppo_fps_64_envs")]
    print(f"{'layout':48s} {'frames/s':>10s}")
    for label, key in rows:
        print(f"{label:48s} {res[key]:10.0f}")
    print(f"peak RSS: N=16 {res['rss_mib_16']:.0f} MiB, N=256 {res['rss_mib_256']:.0f} MiB")
    print(f"batched / floor = {res['batched_over_floor']:.2f}   batched / naive = "
          f"{res['batched_over_naive']:.1f}")
    line = json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in res.items()})
    if args.out:
        with open(args.out, "w") as f:
            f.write(line + "\n")
    print(line)


if __name__ == "__main__":
    main()
