"""Reproduces the phase-structured analysis (paper 3.1, 7.4): each landing split into contact
preparation, energy dissipation (buffering) and stabilization, with per-phase duration, energy
dissipated, peak accelerations, compression and touchdowns, and time plots with the phases
shaded (clearance, v_n, linear and angular acceleration, contacts, joint torques).

Run: python experiments/phase_analysis.py [--checkpoint PATH]
Writes experiments/results/phase_analysis.md and phases_<policy>_<scenario>.png.
"""
from __future__ import annotations

import argparse
import json

from common import RESULTS, policies

from lunar_exp.analysis.phases import phase_stats, plot, stats_markdown
from lunar_exp.analysis.record import record_episode
from lunar_exp.config import compose
from lunar_exp.envs.factory import scenario_randomization
from lunar_exp.evaluate import policy_config


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--checkpoint")
    p.add_argument("--scenarios", default="tc1,tc3")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    RESULTS.mkdir(parents=True, exist_ok=True)
    md, data = ["# Phase analysis\n"], {}
    for name, policy in policies(args.checkpoint).items():
        for sc in args.scenarios.split(","):
            cfg = policy_config(compose([f"scenario={sc}"]), name)
            rec = record_episode(cfg, policy, scenario_randomization(cfg), seed=args.seed)
            stats = phase_stats(rec)
            png = f"phases_{name}_{sc}.png"
            plot(rec, RESULTS / png, f"{sc} ({cfg.scenario.description}), {name}")
            data[f"{name}/{sc}"] = stats
            md += [f"## {sc}, {name}\n", stats_markdown(stats), f"![phases]({png})\n"]
    (RESULTS / "phase_analysis.md").write_text("\n".join(md))
    (RESULTS / "phase_analysis.json").write_text(json.dumps(data, indent=2))
    print("\n".join(md))


if __name__ == "__main__":
    main()
