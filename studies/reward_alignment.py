"""Does a reward formulation rank the softer landing higher? (docs/formulation.md
"Peak-led scaling"). PPO maximizes the return; if a policy that lands harder scores a higher
return, training will make landings harder whatever else is right. This scores fixed policies,
no training, on the same envelope episodes (seed stream "tune", never the evaluation's) under
each reward variant, and reports each one's mean return beside the median episode-peak linear
acceleration, with the rank correlation between the two (-1: the return orders the policies
exactly by softness).

Policies: the nominal posture, the tuned impedance controller, the same without touchdown
velocity matching (retraction 0: stiffer at touchdown) and with half its stiffness, and
optionally learned checkpoints (--checkpoint NAME=PATH, each on the base it was trained on).

Run: python -m studies.reward_alignment [--episodes 32] [--checkpoint shipped=policies/x.pt]
       [--variant NAME ...] [--policy NAME ...] [--out DIR]
(a relative checkpoint path is read from the repository root)
Writes studies/results/reward_alignment.{json,md} (with their provenance).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from experiments.common import ROOT, policy_episodes, policy_overrides, write_result
from lunar_exp.config import compose
from studies.common import add_output_options

FLAT_CAP = [f"reward.terms.{b}.params.{p}" for b in ("lin_acc_barrier", "ang_acc_barrier")
            for p in ("cap=0.99", "beyond_cap=flat")]
VARIANTS = {   # name -> reward overrides (each names its reward: the default is now peak_led)
    "paper (before)": ["reward=paper"],
    "span limit": ["reward=paper", "reward.terms.lin_acc_barrier.params.span=limit",
                   "reward.terms.ang_acc_barrier.params.span=limit"],
    "floor 0.05 + torque fraction": ["reward=paper", "reward.terms.height_barrier.params.floor=0.05",
                                     "reward.terms.torque_effort.params.scale="
                                     "${robot.pd.torque_limit}"],
    "peak_led, flat cap (first version)": ["reward=peak_led", *FLAT_CAP],
    "peak_led": ["reward=peak_led"],
}
POLICIES = {   # name -> overrides selecting it
    "nominal": ["policy=nominal"],
    "impedance": ["policy=impedance"],
    "impedance, no retraction": ["policy=impedance", "controller.retraction=0.0"],
}
HALF = "impedance, half stiffness"     # the controller's stiffness halved (set from conf)


def score(overrides: list[str], episodes: int, seed: int) -> dict:
    eps = policy_episodes(["scenario=random", *overrides], episodes, seed)
    return {"return": float(np.mean([e["return"] for e in eps])),
            "median_peak_lin": float(np.median([e["peak_lin_acc"] for e in eps])),
            "success": float(np.mean([e["success"] for e in eps]))}


def spearman(x, y) -> float:
    rx, ry = np.argsort(np.argsort(x)), np.argsort(np.argsort(y))
    return float(np.corrcoef(rx, ry)[0, 1])


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--episodes", type=int, default=32)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--checkpoint", action="append", default=[], metavar="NAME=PATH",
                   help="a learned policy (run on the base it was trained on)")
    p.add_argument("--variant", action="append", choices=list(VARIANTS),
                   help="a reward variant to score (repeatable; default: all)")
    p.add_argument("--policy", action="append", choices=[*POLICIES, HALF],
                   help="a fixed policy to score (repeatable; default: all)")
    add_output_options(p)
    args = p.parse_args(argv)
    variants = {v: VARIANTS[v] for v in (args.variant or VARIANTS)}
    policies = dict(POLICIES)
    stiffness = compose([], config_name="evaluate").controller.stiffness_scale
    policies[HALF] = ["policy=impedance", f"controller.stiffness_scale={stiffness / 2}"]
    if args.policy:
        policies = {k: v for k, v in policies.items() if k in args.policy}
    for spec in args.checkpoint:
        name, _, path = spec.partition("=")
        path = str(ROOT / path) if not Path(path).is_absolute() else path   # from any cwd
        policies[name] = policy_overrides(path)
    table = {v: {name: score([*pol, *rew], args.episodes, args.seed)
                 for name, pol in policies.items()} for v, rew in variants.items()}
    for v, rows in table.items():
        rows_ = list(rows.values())
        table[v] = {"policies": rows, "rank_correlation": spearman(
            [r["return"] for r in rows_], [r["median_peak_lin"] for r in rows_])}
        print(v, json.dumps(table[v]), flush=True)
    out = {"episodes": args.episodes, "seed": args.seed, "stream": "tune",
           "variants": variants, "policies": policies, "table": table}
    names = list(policies)
    lines = ["# Reward alignment: mean return (median episode-peak lin, m/s^2)", "",
             f"`python -m studies.reward_alignment`: {args.episodes} envelope episodes of the "
             f"tune stream (seed {args.seed}), the same for every cell.", "",
             "| reward | " + " | ".join(names) + " | rank corr. (return, peak) |",
             "|---|" + "---|" * (len(names) + 1)]
    for v, t in table.items():
        cells = [f"{t['policies'][n]['return']:.0f} ({t['policies'][n]['median_peak_lin']:.2f})"
                 for n in names]
        lines.append(f"| {v} | " + " | ".join(cells) + f" | {t['rank_correlation']:+.2f} |")
    write_result("reward_alignment", out, lines, out=args.out)


if __name__ == "__main__":
    main()
