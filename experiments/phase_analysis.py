"""Reproduces the phase-structured analysis (paper 3.1, 7.4): each landing split into contact
preparation, energy dissipation (buffering) and stabilization, with per-phase duration, energy
dissipated, peak accelerations, compression and touchdowns, and time plots with the phases
shaded (clearance, v_n, linear and angular acceleration, contacts, joint torques).

Run: python -m experiments.phase_analysis [--checkpoint PATH] [--scenarios tc1,tc3] [--out DIR]
Writes experiments/results/phase_analysis.{json,md} (with their provenance) and
phases_<policy>_<scenario>.png.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from experiments.common import RESULTS, policies, write_result

from lunar_exp.analysis.phases import phase_stats, plot, stats_markdown
from lunar_exp.analysis.record import record_episode
from lunar_exp.config import compose
from lunar_exp.envs.factory import flown_randomization
from lunar_exp.evaluate import policy_config


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--checkpoint")
    p.add_argument("--scenarios", default="tc1,tc3")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-steps", type=int, help="record at most N control steps (default: all)")
    p.add_argument("--out", type=Path, default=RESULTS)
    args = p.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    md, data = ["# Phase analysis\n"], {}
    for name, policy in policies(args.checkpoint).items():
        for sc in args.scenarios.split(","):
            cfg = policy_config(compose([f"scenario={sc}"]), name)
            rec = record_episode(cfg, policy, flown_randomization(cfg), seed=args.seed,
                                 max_steps=args.max_steps)
            stats = phase_stats(rec)
            png = f"phases_{name}_{sc}.png"
            plot(rec, out / png, f"{sc} ({cfg.scenario.description}), {name}")
            data[f"{name}/{sc}"] = stats
            md += [f"## {sc}, {name}\n", stats_markdown(stats), f"![phases]({png})\n"]
    write_result("phase_analysis", data, "\n".join(md), out=out)


if __name__ == "__main__":
    main()
