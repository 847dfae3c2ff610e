"""Throughput of the layouts, measured in one run on this machine.

  floor       mujoco.rollout of N=64 copies over whole episodes (400 control steps from the
              episode start, the posture held), 10 substeps per control step, PD inside
              MuJoCo, no task logic, no Python per env (1 and 2 threads; and N=16, the
              training's, also replaying the untrained policy's targets, exploration noise
              included): the physics floor; and that of the model identified on TC1 alone
              (PREVIOUS_MODEL), in the same rounds
  naive       torchrl Collector over one composer env, the paper's [512, 512] actor in the loop
  collector   torchrl Collector over the batched env (N = 16 and 64), the same actor as one
              module (sampling_policy), 1 torch thread while collecting (algo.collect_threads)
  batched     BatchedCollector over the batched env (N = 16 and 64): the training default,
              same batches as the Collector (tests/test_collect.py)
  ppo         end-to-end PPO with the paper's settings (16 envs x 2048 steps = 32,768 frames per
              update, minibatch 2048, 5 epochs, [512, 512]) and the default evaluation cadence
              (conf/config.yaml eval), 4 updates; variants without evaluation: torchrl's
              Collector, 64 envs (--quick: 128 steps per env, no evaluation); and the
              physics inside its iterations (the training env's mujoco.rollout, timed by the
              env: the actions PPO takes), which bounds PPO / floor
  rss         peak resident memory of a process collecting with N = 16 and 256 envs, and the
              same minus a process that imported the same modules (what the envs add)

Each collection rate is the median of --repeats rounds, each round measuring every layout once
back to back; each ratio is the median of its per-round ratios (this VM's speed drifts by 20-40 %
over minutes, so ratios across rounds would mix its phases). Each PPO round is paired with a
floor measurement taken just before it (`ppo_rounds`, `ppo_over_floor`).
Prints a table, then one JSON object as the last line; --out writes that JSON to a file.
Usage: python benchmarks/throughput.py [--quick] [--out benchmarks/results/throughput.json]
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import mujoco
import mujoco.rollout
import numpy as np
import torch

from lunar_exp.config import compose
from lunar_exp.rl.algorithms import frames_per_batch

# The model identified on TC1 alone (a cylinder pad on a soft ankle, an elastic soil: conf/ at
# revision 36b36b4), as overrides: its physics floor is measured in the same rounds, so a later
# model's cost reads against it (`floor_fps_previous_model`, `floor_over_previous_model`).
PREVIOUS_MODEL = [
    "robot.leg.foot_shape=cylinder", "robot.leg.foot_radius=0.1986", "robot.leg.ankle.stiffness=20.0",
    "robot.leg.ankle.damping=2.0", "robot.leg.hip_pitch_offset=0.0", "robot.motor_damping=3.5988",
    "robot.motor_armature=4.9071", "robot.spring.thigh_anchor=0.1698",
    "robot.spring.shank_anchor=0.1552", "robot.gear_ratio=172.2",
    "robot.nominal_posture_deg.hip_pitch=-20.3867", "robot.nominal_posture_deg.knee_pitch=-11.6031",
    "env.soil.stiffness_modulus=2767.1979", "env.soil.damping_ratio=0.601",
    "env.soil.impedance=0.95", "env.soil.interface_friction=1.0",
    "env.soil.compaction.enabled=false", "env.solver.impratio=1.0"]


def floor_fps(cfg, n_envs: int, nthread: int, steps: int | None = None,
              targets: list | None = None) -> float:
    """Frames/s of mujoco.rollout alone over `steps` control steps from the episode start
    (None: whole episodes, env.episode_steps: the mix of flight, impact and standing training
    sees), the solver started cold every control step as the batched env does. The targets
    are held at the episode's first (the nominal posture), or `targets` (one (N, 1, nu) array
    per control step, `policy_targets`) are replayed."""
    from lunar_exp.envs.batched import BatchedLandingEnv

    steps = int(cfg.env.episode_steps) if steps is None else steps
    env = BatchedLandingEnv(cfg, n_envs, seed=0, nthread=nthread)
    env.reset()
    models, datas = env.models, [mujoco.MjData(env.models[0]) for _ in range(nthread)]
    state = env.state.copy()
    held = np.repeat(env.ctrl, env.substeps, axis=1)
    ctrls = [np.repeat(c, env.substeps, axis=1) for c in targets[:steps]] if targets else None
    cold = np.zeros((n_envs, models[0].nv))
    out_s = np.zeros((n_envs, env.substeps, env.nstate))
    out_d = np.zeros((n_envs, env.substeps, models[0].nsensordata))
    with mujoco.rollout.Rollout(nthread=nthread) as r:
        r.rollout(models, datas, state.copy(), held, nstep=env.substeps, state=out_s,
                  sensordata=out_d)
        t = time.perf_counter()
        for i in range(steps):
            r.rollout(models, datas, state, ctrls[i] if ctrls else held, nstep=env.substeps,
                      initial_warmstart=cold, skip_checks=True, state=out_s, sensordata=out_d)
            state = out_s[:, -1].copy()
        dt = time.perf_counter() - t
    env.close()
    return n_envs * steps / dt


def policy_targets(cfg, n_envs: int, steps: int | None = None) -> list:
    """The joint targets (one (N, 1, nu) array per control step) of the untrained policy,
    exploration noise included, over the first `steps` control steps of the envs' first
    episodes (None: whole episodes): what PPO's first collections ask of the physics."""
    from lunar_exp.envs.batched import BatchedLandingEnv
    from lunar_exp.rl.collect import BatchedCollector

    steps = int(cfg.env.episode_steps) if steps is None else steps
    env = BatchedLandingEnv(cfg, n_envs, seed=0, nthread=2)
    out, advance = [], env.advance

    def recorded(action):
        result = advance(action)
        out.append(env.ctrl.copy())
        return result
    env.advance = recorded
    torch.manual_seed(0)
    for _ in BatchedCollector(env, actor(cfg, True), n_envs * steps, n_envs * steps):
        pass
    env.close()
    return out


def collect_fps(make_collector, env, policy, frames: int, fpb: int) -> float:
    col = make_collector(env, policy, fpb, frames + fpb)
    it = iter(col)
    next(it)                                   # warm-up batch
    t = time.perf_counter()
    n = sum(batch.numel() for batch in it)
    dt = time.perf_counter() - t
    col.shutdown()
    return n / dt


def torchrl_collector(env, policy, fpb, total):
    from torchrl.collectors import Collector
    return Collector(env, policy, frames_per_batch=fpb, total_frames=total,
                     auto_register_policy_transforms=False)


def batched_collector(env, policy, fpb, total):
    from lunar_exp.rl.collect import BatchedCollector
    return BatchedCollector(env, policy, fpb, total)


def actor(cfg, fast: bool):
    from lunar_exp.rl.models import build_actor_critic, obs_size, sampling_policy

    a, _, _ = build_actor_critic(cfg.algo, obs_size())
    return sampling_policy(a) if fast else a


def ppo_fps(iterations: int, *overrides) -> dict:
    """-> {"fps": frames/s over the whole run, "no_eval": frames/s of the iterations alone
    (no evaluation), "physics": training frames per second inside the training env's
    mujoco.rollout (the actions PPO takes, not the floor's held posture), "physics_share":
    the iterations' time in it}."""
    from lunar_exp.rl.logger import RunLogger
    from lunar_exp.rl.runner import train

    c = compose(["wandb.mode=disabled", "checkpoint.every=0", *overrides])
    fpb = frames_per_batch(c.algo)
    c.algo.total_frames = fpb * iterations
    with tempfile.TemporaryDirectory() as d:
        log = RunLogger(c, d)
        summary = train(c, d, log, progress=False)
        log.close()
        with open(os.path.join(d, "metrics.jsonl")) as f:
            rows = [json.loads(line) for line in f]
    kept = rows[1:]                                            # row 0: warm-up
    loop = sum(r["time/collect_s"] + r["time/update_s"] for r in kept)
    physics = sum(r["time/physics_s"] for r in kept)
    return {"fps": summary["fps_total"], "no_eval": len(kept) * fpb / loop,
            "physics": len(kept) * fpb / physics, "physics_share": physics / loop}


# VmHWM, not getrusage: ru_maxrss survives exec and reports the forking parent's peak.
_RSS = """
import sys, torch
from lunar_exp.config import compose
from lunar_exp.envs.batched import BatchedLandingEnv
from lunar_exp.rl.collect import BatchedCollector
from lunar_exp.rl.models import build_actor_critic, obs_size, sampling_policy
n = int(sys.argv[1])
if n:
    torch.set_num_threads(1)
    cfg = compose([])
    actor, _, _ = build_actor_critic(cfg.algo, obs_size())
    env = BatchedLandingEnv(cfg, n, seed=0)
    for _ in BatchedCollector(env, sampling_policy(actor), n * 50, n * 100):
        pass
hwm = [l for l in open("/proc/self/status") if l.startswith("VmHWM:")][0]
print(int(hwm.split()[1]) / 1024)
"""


def rss_child(n: int) -> float:
    """Peak RSS (MiB) of a process collecting 100 steps of n envs; n = 0: imports only."""
    out = subprocess.run([sys.executable, "-c", _RSS, str(n)], capture_output=True, text=True,
                         check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--quick", action="store_true", help="short measurements (a smoke check)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--out")
    args = p.parse_args()
    q, k = args.quick, 1 if args.quick else args.repeats
    torch.set_num_threads(1)                   # = algo.collect_threads, as while training
    cfg, previous = compose([]), compose(PREVIOUS_MODEL)
    from lunar_exp.envs.batched import BatchedLandingEnv
    from lunar_exp.envs.torchrl_env import ComposerLandingEnv

    def batched(n):
        return BatchedLandingEnv(cfg, n, seed=0, nthread=2)

    steps = 20 if q else None                  # control steps per env per floor (None: episodes)
    exploring = policy_targets(cfg, 16, steps)
    # Each repeat measures every collection layout once, back to back, so a ratio is taken
    # within one repeat (the VM drifts over minutes) and the reported value is its median.
    measures = {
        "floor_fps_1thread": lambda: floor_fps(cfg, 64, 1, steps),
        "floor_fps": lambda: floor_fps(cfg, 64, 2, steps),
        "floor_fps_16": lambda: floor_fps(cfg, 16, 2, steps),
        "floor_fps_16_policy": lambda: floor_fps(cfg, 16, 2, steps, exploring),
        "floor_fps_previous_model": lambda: floor_fps(previous, 64, 2, steps),
        "naive_fps": lambda: collect_fps(torchrl_collector, ComposerLandingEnv(cfg, seed=0),
                                         actor(cfg, False), 400 if q else 2000, 200),
    }
    col_steps = 40 if q else 200               # control steps per env per collection measurement
    for n in (16, 64):
        measures[f"collector_fps_{n}"] = lambda n=n: collect_fps(
            torchrl_collector, batched(n), actor(cfg, True), n * col_steps, n * 64)
        measures[f"batched_fps_{n}"] = lambda n=n: collect_fps(
            batched_collector, batched(n), actor(cfg, True), n * col_steps, n * 64)
    runs = [{key: fn() for key, fn in measures.items()} for _ in range(k)]
    res = {key: statistics.median(r[key] for r in runs) for key in measures}
    res["batched_fps"] = res["batched_fps_64"]
    for name, num, den in (("batched_over_floor", "batched_fps_64", "floor_fps"),
                           ("batched_over_naive", "batched_fps_64", "naive_fps"),
                           ("collector_over_floor", "collector_fps_64", "floor_fps"),
                           ("floor_over_previous_model", "floor_fps", "floor_fps_previous_model")):
        res[name] = statistics.median(r[num] / r[den] for r in runs)
    # PPO: the paper's 16 envs with the default evaluation cadence, 4 updates (two evaluations
    # at the default eval.every=2); torch threads as configured; median of the rounds.
    # Each round is preceded by a floor measurement: the pair shows which phase of the VM the
    # round ran in (the PPO rounds take minutes, the collection rounds above seconds).
    iters, short = (3, 3) if q else (4, 3)
    quick = ["algo.rollout_length=128", "eval.every=0"] if q else []
    ppo, floors = [], []
    for _ in range(k):
        floors.append(floor_fps(cfg, 64, 2, steps))
        ppo.append(ppo_fps(iters, *quick))
    res["ppo_fps"] = statistics.median(p["fps"] for p in ppo)
    res["ppo_fps_no_eval"] = statistics.median(p["no_eval"] for p in ppo)
    res["ppo_physics_fps"] = statistics.median(p["physics"] for p in ppo)
    res["ppo_physics_share"] = statistics.median(p["physics_share"] for p in ppo)
    res["ppo_rounds"] = [{"floor_fps": round(f, 1), "ppo_fps": round(p["fps"], 1),
                          "ppo_physics_fps": round(p["physics"], 1)} for f, p in zip(floors, ppo)]
    res["ppo_over_floor"] = statistics.median(p["fps"] / f for f, p in zip(floors, ppo))
    # What PPO could reach with everything but its own physics free (no evaluation, no
    # policy, no task logic, no update): its training env's physics against the floor.
    res["ppo_physics_over_floor"] = statistics.median(p["physics"] / f for f, p in zip(floors, ppo))
    res["ppo_fps_torchrl_collector"] = ppo_fps(short, *quick, "eval.every=0",
                                               "algo.collector=torchrl")["no_eval"]
    res["ppo_fps_64_envs"] = ppo_fps(short, *quick, "eval.every=0", "algo.num_envs=64")["no_eval"]
    base = rss_child(0)
    res["rss_mib_16"], res["rss_mib_256"] = rss_child(16), rss_child(256)
    res["rss_envs_mib_16"] = res["rss_mib_16"] - base
    res["rss_envs_mib_256"] = res["rss_mib_256"] - base
    res["minutes_for_10M_frames"] = 1e7 / res["ppo_fps"] / 60
    res["machine"] = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    res["repeats"] = k
    rows = [("physics floor, rollout N=64, 1 thread", "floor_fps_1thread"),
            ("physics floor, rollout N=64, 2 threads", "floor_fps"),
            ("  same, N=16 (the training's envs)", "floor_fps_16"),
            ("  same, N=16, the untrained policy's targets", "floor_fps_16_policy"),
            ("  same, the model identified on TC1 alone", "floor_fps_previous_model"),
            ("torchrl Collector, one composer env (naive)", "naive_fps"),
            ("torchrl Collector, batched env N=16", "collector_fps_16"),
            ("torchrl Collector, batched env N=64", "collector_fps_64"),
            ("BatchedCollector, batched env N=16", "batched_fps_16"),
            ("BatchedCollector, batched env N=64", "batched_fps_64"),
            ("PPO, paper settings (16 envs), default evaluation", "ppo_fps"),
            ("  same, evaluation time left out", "ppo_fps_no_eval"),
            ("  its training env's physics alone", "ppo_physics_fps"),
            ("  same, torchrl Collector (no eval)", "ppo_fps_torchrl_collector"),
            ("  same, 64 envs, not the paper's 16 (no eval)", "ppo_fps_64_envs")]
    print(f"{'layout':48s} {'frames/s':>10s}")
    for label, key in rows:
        print(f"{label:48s} {res[key]:10.0f}")
    print(f"peak RSS: N=16 {res['rss_mib_16']:.0f} MiB, N=256 {res['rss_mib_256']:.0f} MiB "
          f"({res['rss_envs_mib_16']:.0f} and {res['rss_envs_mib_256']:.0f} MiB above the imports)")
    print(f"floor / the previous model's = {res['floor_over_previous_model']:.2f}")
    print(f"batched / floor = {res['batched_over_floor']:.2f}   batched / naive = "
          f"{res['batched_over_naive']:.1f}   torchrl Collector / floor = "
          f"{res['collector_over_floor']:.2f}   10 M PPO frames: "
          f"{res['minutes_for_10M_frames']:.0f} min")
    print("PPO rounds (frames/s, the floor just before): " + ", ".join(
        f"{r['ppo_fps']:.0f} ({r['floor_fps']:.0f})" for r in res["ppo_rounds"]) +
        f"; PPO / floor = {res['ppo_over_floor']:.2f}; its own physics / floor = "
        f"{res['ppo_physics_over_floor']:.2f} ({100 * res['ppo_physics_share']:.0f} % of its "
        "iterations)")
    line = json.dumps({k: (round(v, 3) if isinstance(v, float) else v) for k, v in res.items()})
    if args.out:
        from lunar_exp.results import provenance, write_json
        write_json(args.out, {"question": "Collection and training throughput of each layout "
                              "against the physics floor", **res}, provenance())
    print(line)


if __name__ == "__main__":
    main()
