"""Tunes the classical baseline (policy=impedance, lunar_exp/rl/impedance.py) over the
randomized envelope: the PD's own gains, the gains conf/ carries and a Latin hypercube over the
gains' bounds, then Nelder-Mead from the best few, on fixed episodes of the "tune" seed stream
(never the evaluation episodes). The result is the best point whose controller also stands
still alone on 8 deg (STANDING).

Objective (lower is better), over the episodes, with the task's limits:
    mean(peak_lin) / lin_limit + 0.25 mean(peak_ang) / ang_limit + 4 (1 - success rate)
the episode-peak linear acceleration first (the paper's criterion), the angular one as a
tie-breaker, a failed landing worth four limits.

Run: python -m experiments.tune_impedance [--evals 100] [--starts 32] [--episodes 32] [--out PATH]
Writes experiments/results/impedance_tuning.json (with its provenance, lunar_exp.results); the
gains go into conf/controller/impedance.yaml
(tests/test_impedance.py checks that the two agree).
"""
from __future__ import annotations

import argparse
import json
import time

import numpy as np
from experiments.common import (RESULTS, latin_hypercube, nelder_mead, tune_episodes,
                                write_json_result)

from lunar_exp.analysis.stance import standing
from lunar_exp.config import compose
from lunar_exp.envs.factory import scenario_randomization
from lunar_exp.evaluate import policy_config
from lunar_exp.rl.impedance import ImpedancePolicy
from lunar_exp.task.control import GAINS

BOUNDS = {                                  # gain: (low, high)
    "stiffness_scale": (0.5, 3.0),
    "damping_scale": (0.2, 3.0),
    "extension": (-0.10, 0.10),
    "retraction": (0.0, 0.9),
    "retraction_start": (0.5, 0.8),
    "attitude_gain": (-1.0, 6.0),
    "attitude_rate_gain": (-0.3, 0.6),
}
assert tuple(BOUNDS) == GAINS
# The tuned controller must also stand: alone on 8 deg (the envelope's steepest slope, no
# rocks), the base moves less than 5 mm over the last 4 s of the episode and turns slower than
# 5 mm/s after 6 s (analysis.stance.standing).
STANDING = ["randomization=none", "env.slope=8"]
STAND_MOTION_MM, STAND_SPEED_MM_S = 5.0, 5.0


def gains_of(u: np.ndarray) -> dict:
    u = np.clip(u, 0.0, 1.0)
    return {k: round(lo + x * (hi - lo), 4) for x, (k, (lo, hi)) in zip(u, BOUNDS.items())}


def score(episodes: list[dict], cfg) -> dict:
    lim = cfg.task.limits
    lin = np.array([e["peak_lin_acc"] for e in episodes])
    ang = np.array([e["peak_ang_acc"] for e in episodes])
    success = float(np.mean([e["success"] for e in episodes]))
    objective = lin.mean() / lim.lin_acc.limit + 0.25 * ang.mean() / lim.ang_acc.limit \
        + 4.0 * (1.0 - success)
    return {"objective": float(objective), "success": success,
            "median_peak_lin": float(np.median(lin)), "median_peak_ang": float(np.median(ang))}


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--evals", type=int, default=100, help="evaluations in all")
    p.add_argument("--starts", type=int, default=32, help="Latin-hypercube points")
    p.add_argument("--refine", type=int, default=2, help="best points refined by Nelder-Mead")
    p.add_argument("--episodes", type=int, default=32, help="envelope episodes per evaluation")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(RESULTS / "impedance_tuning.json"))
    args = p.parse_args(argv)
    cfg = policy_config(compose(["policy=impedance", "scenario=random"], config_name="evaluate"))
    rand = scenario_randomization(cfg)
    policy = ImpedancePolicy(cfg, cfg.controller)
    history, t0 = [], time.time()

    def evaluate(gains: dict) -> dict:
        policy.set_gains(gains)
        return score(tune_episodes(cfg, policy, args.episodes, args.seed, rand), cfg)

    def objective(u: np.ndarray) -> float:
        gains = gains_of(u)
        s = evaluate(gains)
        # outside the bounds: the clipped point's score plus a quadratic wall
        s["objective"] += 10.0 * float(np.sum(np.clip(u - 1, 0, None) ** 2 + np.clip(-u, 0, None) ** 2))
        history.append({"gains": gains, **s})
        if len(history) % 10 == 0:
            best = min(h["objective"] for h in history)
            print(f"eval {len(history)}: {s['objective']:.4f} best {best:.4f} "
                  f"({time.time() - t0:.0f} s)", flush=True)
        return s["objective"]

    # The PD's own gains (zero residual: the nominal posture) is a start, and the reference.
    identity = np.array([(v - lo) / (hi - lo) for v, (lo, hi) in zip(
        (1.0, 1.0, 0.0, 0.0, 0.6, 0.0, 0.0), BOUNDS.values())])
    nominal = evaluate(gains_of(identity))
    # So is the tuning conf/ carries: a retune after a model change never ends worse than it.
    carried = np.array([(cfg.controller[k] - lo) / (hi - lo) for k, (lo, hi) in BOUNDS.items()])
    points = [identity, carried,
              *latin_hypercube(args.starts, len(BOUNDS), np.random.default_rng(args.seed))]
    ranked = sorted(((objective(u), i, u) for i, u in enumerate(points)), key=lambda t: t[:2])
    per_start = max(1, (args.evals - len(history)) // max(1, args.refine))
    for _, _, u in ranked[:args.refine]:
        nelder_mead(objective, u, per_start)
    # The best point that also stands: the controller alone (zero residual) on the envelope's
    # steepest slope comes to rest and stays (STANDING), which the objective cannot see (the
    # search's episodes end at success).
    checked = []
    for h in sorted(history, key=lambda h: h["objective"]):
        st = standing(compose(STANDING + [f"controller.{k}={v}" for k, v in h["gains"].items()]))
        checked.append({"objective": round(h["objective"], 4), **st})
        if st["motion_mm"] < STAND_MOTION_MM and st["speed_mm_s"] < STAND_SPEED_MM_S:
            best = h
            break
    else:
        raise SystemExit("tune_impedance: no evaluated gains stand still on "
                         f"{' '.join(STANDING)}; widen the search")
    result = {
        "question": "The classical baseline's gains, tuned over the randomized envelope",
        "objective": "mean(peak_lin)/lin_limit + 0.25 mean(peak_ang)/ang_limit + 4 (1 - success)",
        "episodes": {"scenario": "random", "count": args.episodes, "seed": args.seed,
                     "purpose": "tune"},
        "budget": {"evaluations": len(history), "starts": args.starts, "refined": args.refine,
                   "wall_s": round(time.time() - t0, 1)},
        "bounds": BOUNDS, "nominal": nominal, "best": best,
        "standing": {"config": STANDING, "motion_mm_below": STAND_MOTION_MM,
                     "speed_mm_s_below": STAND_SPEED_MM_S, "checked_best_first": checked},
        "history": [{"objective": round(h["objective"], 4), **h["gains"]} for h in history],
    }
    write_json_result(args.out, result, config=cfg)
    print(json.dumps({"nominal": nominal, "best": best}, indent=2))


if __name__ == "__main__":
    main()
