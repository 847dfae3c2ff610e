"""How much of the oracle is left when it learns the episode only after touchdown.

studies/oracle.py picks, for each of the first 64 envelope evaluation episodes, the point
of a controller family (gains, or leg-length schedules) that lands that episode softest,
knowing the episode from its start. A policy without foresight cannot know the mass, the soil
or the rocks before its feet touch; after touchdown it could, in principle, identify them (the
foot forces against the body's deceleration give the mass within a control step or two). Here
the tuned law lands each episode until `delay` control steps after that env's first foot
contact, and the oracle's point (with its neighbourhood, to average out its own luck, as
oracle.py's neighbourhoods do) takes over from then on:

    a_t = law_tuned(o_t)   while t < t_contact + delay,     a_t = law_oracle(o_t) after

`--delays start` is the oracle itself (its neighbourhood re-drawn: a check against oracle.py's
numbers). Read per episode against the tuned law's neighbourhood median stored by oracle.py:
the median ratio (95 % bootstrap interval), the share of episodes at least 25 % below, and the
share of landings within the 2.0 m/s^2 limit. What is left at delay 0 is what knowing the
episode buys after touchdown only; its fall with the delay is the time an identification may
take. An upper bound for these families on what online identification could buy, not a
policy.

Usage: python -m studies.late_oracle [--family gains|schedule] [--delays start,0,2,5]
       [--neighbours 32] [--workers 2] [--episodes N] [--source PATH] [--out DIR] [--runs DIR]
Reads studies/results/oracle_<family>.json (--source; --episodes N: its first N episodes);
writes OUT/late_oracle_<family>.{json,md} (with their provenance); finished episodes are
cached in RUNS/late_oracle_<family>/episodes.json, so a stopped study resumes.
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch
from tensordict.nn import TensorDictModule

from experiments.common import ROOT, executor, write_result
from lunar_exp import jsonio
from lunar_exp.rl.models import OBS_KEY
from lunar_exp.task import observations as O
from lunar_exp.task.metrics import MARGIN
from studies.common import RESULTS, add_output_options
from studies.oracle import FAMILIES, controller_cfg, median_interval
from studies.schedule import ContactClock


class Switched(TensorDictModule):
    """`before` until `delay` control steps after each env's first foot contact, `after` from
    then on (delay None: `after` throughout). Both are called every step (a schedule's clock
    runs on). One batch of episodes per instance."""

    def __init__(self, before, after, delay: int | None):
        super().__init__(self.act, in_keys=[OBS_KEY], out_keys=["action"])
        self.before, self.after, self.delay = before, after, delay
        self.clock = ContactClock()

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        a0, a1 = self.before(obs), self.after(obs)
        since = self.clock(O.split(obs)["foot_contact"].amax(-1) > 0)     # -1 before contact
        if self.delay is None:
            return a1
        return torch.where((since >= self.delay)[:, None], a1, a0)


def switched_policy(family: str, cfg, points: np.ndarray, delay: int | None) -> Switched:
    """The tuned law, then the family's `points` (P, dim), one per env."""
    from lunar_exp.rl.impedance import ImpedancePolicy

    oracle = FAMILIES[family](cfg)
    oracle.set(points)
    return Switched(ImpedancePolicy(cfg, cfg.controller).act, oracle.policy.act, delay)


def late_episode(family: str, index: int, centre: list, delays: list, population: int,
                 neighbours: int, sigma: float, seed: int) -> dict:
    """Median peaks, per delay, of `neighbours` points within `sigma` of the oracle's point
    on episode `index`; the same points for every delay."""
    from lunar_exp.envs.factory import make_env, scenario_randomization
    from lunar_exp.rl.policies import evaluate_policy

    torch.set_num_threads(1)
    cfg = controller_cfg()
    rng = np.random.default_rng([seed, index, 3])
    c = np.asarray(centre)
    points = np.clip(c + sigma * rng.standard_normal((neighbours, len(c))), 0.0, 1.0)
    env = make_env(cfg, population, seed=0, randomization=scenario_randomization(cfg),
                   purpose="eval")
    out = {"index": index}
    try:
        for d in delays:
            eps = []
            for b in range(0, neighbours, population):
                u = points[b:b + population]
                u = np.concatenate([u, np.repeat(u[-1:], population - len(u), 0)])
                env.share_stream(0, index)
                policy = switched_policy(family, cfg, u, None if d == "start" else int(d))
                eps += evaluate_policy(env, policy, population, int(cfg.env.episode_steps))
            eps = eps[:neighbours]
            out[str(d)] = {k: float(np.median([e[k] for e in eps]))
                           for k in ("peak_lin_acc", "peak_ang_acc")}
            out[str(d)]["success"] = float(np.mean([e["success"] for e in eps]))
    finally:
        env.close()
    return out


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--family", choices=sorted(FAMILIES), default="gains")
    p.add_argument("--delays", default="start,0,2,5",
                   help="control steps after first contact when the oracle takes over "
                        "(start: from the episode's start)")
    p.add_argument("--neighbours", type=int, default=32)
    p.add_argument("--population", type=int, default=32, help="envs per batch")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=int, help="the oracle's first N episodes (default: all)")
    p.add_argument("--source", type=Path,
                   help="the oracle's result (default: studies/results/oracle_<family>.json)")
    add_output_options(p, runs=True)
    args = p.parse_args(argv)
    delays = [d if d == "start" else int(d) for d in args.delays.split(",")]
    source = args.source or RESULTS / f"oracle_{args.family}.json"
    if not source.is_file():
        raise SystemExit(f"{source}: missing; run python -m studies.oracle --family {args.family}")
    oracle = json.loads(source.read_text())
    sigma = float(oracle["neighbourhoods"]["sigma"])
    eps = oracle["episodes"][:args.episodes]
    hoods = oracle["neighbourhood_episodes"][:args.episodes]
    n = len(eps)
    point = FAMILIES[args.family].point
    setup = {"family": args.family, "neighbours": args.neighbours, "sigma": sigma,
             "seed": args.seed, "episodes": n}
    cache_file = args.runs / f"late_oracle_{args.family}" / "episodes.json"
    cache_file.parent.mkdir(parents=True, exist_ok=True)
    cache = (json.loads(cache_file.read_text()) if cache_file.is_file()
             else {"setup": setup, "episodes": {}})
    if cache["setup"] != setup:
        raise SystemExit(f"{cache_file}: made with {cache['setup']}, not {setup}; move it away")
    store = cache["episodes"]
    todo = [k for k in range(n) if any(str(d) not in store.get(str(k), {}) for d in delays)]
    t0 = time.time()
    with executor(args.workers) as pool:
        futs = []
        for k in todo:
            have = store.get(str(k), {})
            missing = [d for d in delays if str(d) not in have]
            futs.append(pool.submit(late_episode, args.family, k, point(eps[k]).tolist(), missing,
                                    args.population, args.neighbours, sigma, args.seed))
        for fut in futs:
            r = fut.result()
            store.setdefault(str(r["index"]), {}).update(r)
            cache_file.write_text(jsonio.dumps(cache, indent=1))
            got = ", ".join(f"{d}: {r[str(d)]['peak_lin_acc']:.2f}" for d in delays if str(d) in r)
            print(f"episode {r['index']}: tuned {hoods[r['index']]['tuned']['median_peak_lin']:.2f}; "
                  f"{got} ({time.time() - t0:.0f} s)", flush=True)

    cfg = controller_cfg()
    lim = cfg.task.limits
    tuned = np.array([h["tuned"]["median_peak_lin"] for h in hoods])
    rows = {"tuned (oracle.py)": {"lin": tuned,
                                  "success": np.array([h["tuned"]["success"] for h in hoods])},
            "oracle from the start (oracle.py)": {
                "lin": np.array([h["oracle"]["median_peak_lin"] for h in hoods]),
                "success": np.array([h["oracle"]["success"] for h in hoods])}}
    for d in delays:
        name = "oracle from the start" if d == "start" else f"oracle from contact + {d} steps"
        rows[name] = {"lin": np.array([store[str(k)][str(d)]["peak_lin_acc"] for k in range(n)]),
                      "success": np.array([store[str(k)][str(d)]["success"] for k in range(n)])}
    summary = {}
    for name, r in rows.items():
        ratio = r["lin"] / tuned
        summary[name] = {"median_peak_lin": float(np.median(r["lin"])),
                         "lin_within": float(np.mean(r["lin"] <= lim.lin_acc.limit)),
                         "success": float(np.mean(r["success"])),
                         "over_tuned": float(np.median(ratio)),
                         "over_tuned_ci95": median_interval(ratio),
                         "share_at_least_25pct_below": float(np.mean(ratio <= 1 - MARGIN))}
    dt_ms = 1e3 * float(cfg.env.control_timestep)
    result = {"setup": {**setup, "delays": delays, "control_step_ms": dt_ms,
                        "source": (str(source.resolve().relative_to(ROOT))
                                   if source.resolve().is_relative_to(ROOT) else str(source))},
              "summary": summary, "episodes": [store[str(k)] for k in range(n)]}
    md = [f"# The {args.family} oracle, learning the episode only after touchdown ({n} envelope "
          f"evaluation episodes, {args.neighbours} neighbours within {sigma} of each point)\n",
          "Per episode against the tuned law's neighbourhood median (oracle.py); a control step "
          f"is {dt_ms:.0f} ms.\n",
          "| law | success | median peak lin (m/s^2) | peak lin <= 2.0 | peak / tuned: median "
          "(95 % interval) | episodes >= 25 % below |",
          "|---|---|---|---|---|---|"]
    for name, s in summary.items():
        lo, hi = s["over_tuned_ci95"]
        md.append(f"| {name} | {s['success']:.2f} | {s['median_peak_lin']:.2f} | "
                  f"{s['lin_within']:.2f} | {s['over_tuned']:.2f} ({lo:.2f}-{hi:.2f}) | "
                  f"{s['share_at_least_25pct_below']:.2f} |")
    write_result(f"late_oracle_{args.family}", result, md, out=args.out, config=cfg)


if __name__ == "__main__":
    main()
