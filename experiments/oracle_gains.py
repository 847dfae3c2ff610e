"""How low the controller's peak goes when its gains are chosen for each episode alone.

The tuned controller (conf/controller) has one set of gains for the whole envelope. Here, for
each of the first --episodes episodes of the envelope (evaluation stream, seed 0: the
headline's episodes), a cross-entropy search picks the seven gains for that episode only,
scoring --population candidates at once on it (every env of a batch draws the same episode:
BatchedLandingEnv.share_stream). The result is an oracle of the controller's family, which
knows the episode (mass, touchdown velocity, slope, rocks) before it starts: not a bound on
every policy, but the least peak this law reaches per episode, against which the single
tuned law and the learned residual can be read.

Objective per candidate (lower is better), with the task's limits:
    peak_lin + 10 (1 - success) + max(0, peak_ang - ang_limit)
(m/s^2; a failed landing worth 10, angular peaks above the limit counted 1:1). Search: unit
cube over tune_impedance's BOUNDS with stiffness widened to [0.5, 4] and extension to
[-0.10, 0.10] (the tuned values sit at or near those bounds); generation 0's first candidate
is the tuned gains and every generation keeps the best so far, so the oracle is never worse
than the tuned law.

The control: as many candidates within 0.01 (unit cube) of the tuned gains, on the first
--control-episodes episodes: the part of the oracle's gain that tiny changes buy (the peak's
sensitivity to contact switching), not better gains.

Usage: python experiments/oracle_gains.py [--episodes 32] [--population 32]
       [--generations 8] [--workers 2] [--control-episodes 16] [--control-sigma 0.01]
       [--checkpoint policies/residual_impedance.pt]
Writes experiments/results/oracle_gains.{json,md}; finished episodes are cached in
runs/oracle_gains/episodes.json, so a stopped study resumes.
"""
from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context

import numpy as np
from common import RESULTS, ROOT, policy_episodes
from tune_impedance import BOUNDS

from lunar_exp import jsonio
from lunar_exp.config import compose
from lunar_exp.evaluate import policy_config
from lunar_exp.rl.impedance import GAINS

CONTROLLER = ["policy=impedance", "scenario=random", "threads=1"]   # the tuned law's config
SEARCH = {**BOUNDS, "stiffness_scale": (0.5, 4.0), "extension": (-0.10, 0.10)}
CACHE = ROOT / "runs" / "oracle_gains" / "episodes.json"


def controller_cfg():
    return policy_config(compose(CONTROLLER, config_name="evaluate"))


def to_gains(u: np.ndarray) -> dict:
    """(P, 7) points of the unit cube -> gain name -> (P,) values."""
    u = np.clip(u, 0.0, 1.0)
    return {k: lo + u[:, i] * (hi - lo) for i, (k, (lo, hi)) in enumerate(SEARCH.items())}


def objective(episodes: list[dict], ang_limit: float) -> np.ndarray:
    lin = np.array([e["peak_lin_acc"] for e in episodes])
    ang = np.array([e["peak_ang_acc"] for e in episodes])
    ok = np.array([e["success"] for e in episodes], float)
    return lin + 10.0 * (1.0 - ok) + np.clip(ang - ang_limit, 0.0, None)


class EpisodeScorer:
    """Candidate gains (P, 7 in the unit cube) -> their episodes on one evaluation episode."""

    def __init__(self, population: int):
        import torch

        from lunar_exp.envs.factory import make_env, scenario_randomization
        from lunar_exp.rl.impedance import ImpedancePolicy

        torch.set_num_threads(1)
        self.cfg = cfg = controller_cfg()
        self.ang_limit = float(cfg.task.limits.ang_acc.limit)
        self.population = population
        self.env = make_env(cfg, population, seed=0, randomization=scenario_randomization(cfg),
                            purpose="eval")
        self.policy = ImpedancePolicy(cfg, cfg.controller)
        self.tuned = np.array([(float(cfg.controller[k]) - lo) / (hi - lo)
                               for k, (lo, hi) in SEARCH.items()])

    def __call__(self, index: int, u: np.ndarray) -> list[dict]:
        from lunar_exp.rl.policies import evaluate_policy

        self.policy.set_gains(to_gains(u))
        self.env.share_stream(0, index)
        return evaluate_policy(self.env, self.policy, self.population,
                               int(self.cfg.env.episode_steps))


def _peaks(e: dict) -> dict:
    return {k: float(e[k]) for k in ("peak_lin_acc", "peak_ang_acc", "success")}


def jitter_episode(index: int, population: int, batches: int, sigma: float, seed: int) -> dict:
    """The control: the best of population x batches gains (the search's budget) within
    `sigma` (unit-cube std) of the tuned ones on episode `index`: what a search gains from the
    peak's sensitivity to tiny changes (contact switching) rather than from better gains."""
    score = EpisodeScorer(population)
    rng = np.random.default_rng([seed, index, 1])
    eps = []
    try:
        for _ in range(batches):
            u = np.clip(score.tuned + sigma * rng.standard_normal((population, len(SEARCH))), 0, 1)
            eps += score(index, u)
    finally:
        score.env.close()
    f = objective(eps, score.ang_limit)
    return {"index": index, "best": _peaks(eps[int(np.argmin(f))]),
            "spread_peak_lin": float(np.std([e["peak_lin_acc"] for e in eps]))}


def search_episode(index: int, population: int, generations: int, seed: int) -> dict:
    """The cross-entropy search on evaluation episode `index`."""
    score = EpisodeScorer(population)
    ang_limit, env, tuned = score.ang_limit, score.env, score.tuned[None]
    rng = np.random.default_rng([seed, index])
    mean, sigma = tuned[0].copy(), np.full(len(SEARCH), 0.25)
    best_u, best_f, best_ep, first_ep = tuned[0], np.inf, None, None
    history = []
    elite_n = max(2, population // 4)
    try:
        for g in range(generations):
            u = np.clip(mean + sigma * rng.standard_normal((population, len(SEARCH))), 0.0, 1.0)
            u[0] = best_u                        # generation 0: the tuned gains; then the best
            eps = score(index, u)
            f = objective(eps, ang_limit)
            if g == 0:
                first_ep = eps[0]
            i = int(np.argmin(f))
            if f[i] < best_f:
                best_u, best_f, best_ep = u[i].copy(), float(f[i]), eps[i]
            elite = u[np.argsort(f)[:elite_n]]
            mean = elite.mean(0)
            sigma = np.maximum(0.7 * elite.std(0) + 0.3 * sigma, 0.02)
            history.append(round(best_f, 4))
    finally:
        env.close()
    return {"index": index, "tuned": _peaks(first_ep), "oracle": _peaks(best_ep),
            "objective_by_generation": history,
            "gains": {k: round(float(v[0]), 4) for k, v in to_gains(best_u[None]).items()}}


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--episodes", type=int, default=32)
    p.add_argument("--population", type=int, default=32)
    p.add_argument("--generations", type=int, default=8)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--seed", type=int, default=0, help="the search's own random numbers")
    p.add_argument("--control-sigma", type=float, default=0.01,
                   help="the control's candidates: tuned gains + this std (unit cube)")
    p.add_argument("--control-episodes", type=int, default=16, help="0: no control")
    p.add_argument("--checkpoint", default="policies/residual_impedance.pt",
                   help="a learned policy scored on the same episodes")
    args = p.parse_args()
    assert tuple(SEARCH) == GAINS
    CACHE.parent.mkdir(parents=True, exist_ok=True)
    setup = {k: getattr(args, k) for k in ("population", "generations", "seed")}
    cache = json.loads(CACHE.read_text()) if CACHE.is_file() else {"setup": setup, "episodes": {}}
    if cache["setup"] != setup:
        raise SystemExit(f"{CACHE}: made with {cache['setup']}, not {setup}; move it away")
    t0 = time.time()

    def run(fn, n: int, store: dict, extra: tuple, describe) -> None:
        """fn(k, *extra) for the episodes k < n not in `store`, `workers` at a time, each
        result cached as it comes."""
        todo = [k for k in range(n) if str(k) not in store]
        with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
            for fut in [pool.submit(fn, k, *extra) for k in todo]:
                r = fut.result()
                store[str(r["index"])] = r
                CACHE.write_text(jsonio.dumps(cache, indent=1))
                print(f"{describe(r)} ({time.time() - t0:.0f} s)", flush=True)

    run(search_episode, args.episodes, cache["episodes"],
        (args.population, args.generations, args.seed),
        lambda r: f"episode {r['index']}: tuned {r['tuned']['peak_lin_acc']:.2f} -> oracle "
                  f"{r['oracle']['peak_lin_acc']:.2f}")
    eps = [cache["episodes"][str(k)] for k in range(args.episodes)]
    control = cache.setdefault("control", {"sigma": args.control_sigma, "episodes": {}})
    if control["sigma"] != args.control_sigma:
        raise SystemExit(f"{CACHE}: its control ran at sigma {control['sigma']}; move it away")
    run(jitter_episode, args.control_episodes, control["episodes"],
        (args.population, args.generations, args.control_sigma, args.seed),
        lambda r: f"control episode {r['index']}: best {r['best']['peak_lin_acc']:.2f}")

    # The same episodes, plainly: the tuned law (a check of the shared-stream search), the
    # nominal posture and the learned policy.
    cfg = controller_cfg()
    plain = {"impedance": policy_episodes(CONTROLLER, args.episodes, 0, "eval")}
    plain["nominal"] = policy_episodes(["policy=nominal", "threads=1"], args.episodes, 0, "eval")
    if args.checkpoint:
        plain["learned"] = policy_episodes(["policy=checkpoint", f"checkpoint={args.checkpoint}"],
                                           args.episodes, 0, "eval")
    # the search holds its gains in float32, the plain law in float64: peaks agree to ~1e-4
    mismatch = [e["index"] for e, q in zip(eps, plain["impedance"])
                if abs(e["tuned"]["peak_lin_acc"] - q["peak_lin_acc"]) > 1e-3]
    if mismatch:
        raise SystemExit(f"the search's tuned row differs from the plain evaluation on episodes {mismatch}")

    lim = cfg.task.limits
    sets = {"oracle": [e["oracle"] for e in eps], **plain}      # name -> its 32 episodes
    lin = {n: np.array([e["peak_lin_acc"] for e in v]) for n, v in sets.items()}
    summary = {}
    for n, v in sets.items():
        ang = np.array([e["peak_ang_acc"] for e in v])
        summary[n] = {"success": float(np.mean([e["success"] for e in v])),
                      "median_peak_lin": float(np.median(lin[n])),
                      "lin_within": float(np.mean(lin[n] <= lim.lin_acc.limit)),
                      "median_peak_ang": float(np.median(ang)),
                      "ang_within": float(np.mean(ang <= lim.ang_acc.limit))}
    ratio = lin["oracle"] / lin["impedance"]
    n_c = args.control_episodes
    ctrl = np.array([control["episodes"][str(k)]["best"]["peak_lin_acc"] for k in range(n_c)])
    control_summary = {
        "episodes": n_c, "sigma": args.control_sigma,
        "median_over_tuned": float(np.median(ctrl / lin["impedance"][:n_c])) if n_c else None,
        "oracle_median_over_tuned": float(np.median(ratio[:n_c])) if n_c else None,
        "median_spread_peak_lin": float(np.median([control["episodes"][str(k)]["spread_peak_lin"]
                                                   for k in range(n_c)])) if n_c else None}
    result = {"setup": {**setup, "episodes": args.episodes, "stream": "eval", "eval_seed": 0,
                        "search_bounds": SEARCH, "checkpoint": args.checkpoint},
              "summary": summary,
              "oracle_over_tuned": {"median": float(np.median(ratio)),
                                    "share_at_least_25pct_below": float(np.mean(ratio <= 0.75))},
              "control": control_summary, "episodes": eps,
              "control_episodes": [control["episodes"][str(k)] for k in range(n_c)]}
    md = [f"# Per-episode gains: the controller's oracle ({args.episodes} envelope evaluation "
          f"episodes; {args.population} x {args.generations} candidates each)\n",
          "| policy | success | median peak lin (m/s^2) | peak lin <= 2.0 | median peak ang | peak ang <= 12 |",
          "|---|---|---|---|---|---|"]
    for n, s in summary.items():
        md.append(f"| {n} | {s['success']:.2f} | {s['median_peak_lin']:.2f} | {s['lin_within']:.2f} "
                  f"| {s['median_peak_ang']:.2f} | {s['ang_within']:.2f} |")
    md.append(f"\nOracle / tuned peak per episode: median {np.median(ratio):.2f}; "
              f"{np.mean(ratio <= 0.75):.2f} of episodes at least 25 % below the tuned law.")
    if n_c:
        md.append(f"\nControl (first {n_c} episodes, the same budget of candidates within "
                  f"{args.control_sigma} of the tuned gains in the unit cube): best / tuned median "
                  f"{control_summary['median_over_tuned']:.2f}, against the oracle's "
                  f"{control_summary['oracle_median_over_tuned']:.2f} on those episodes; the "
                  f"peak's spread among the near-identical candidates: median "
                  f"{control_summary['median_spread_peak_lin']:.2f} m/s^2.")
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "oracle_gains.json").write_text(jsonio.dumps(result, indent=1))
    (RESULTS / "oracle_gains.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))


if __name__ == "__main__":
    main()
