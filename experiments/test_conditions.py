"""Reproduces the paper's hardware-test tables (section 8.1-8.3) in simulation: per leg the
maximum motor speed and joint torque, the touchdowns of each foot, the peak foot force and
moment, the attitude at touchdown / maximum deflection / completion, and the simulation
against the paper's measurement. One episode per test condition and policy.

Run: python experiments/test_conditions.py [--checkpoint PATH]
Writes experiments/results/test_conditions.md.
"""
from __future__ import annotations

import argparse

from common import RESULTS, policies

from lunar_exp.analysis.record import record_episode
from lunar_exp.analysis.tables import tables_markdown
from lunar_exp.config import compose
from lunar_exp.envs.factory import scenario_randomization

SCENARIOS = ("tc1", "tc2", "tc3")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--checkpoint")
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    parts = ["# Test-condition tables (paper 8.1-8.3), simulated\n",
             "One deterministic episode per condition (seed %d); soil, inertia and touchdown gap "
             "drawn from conf/randomization as in training. Legs 1-4 of the paper are mapped to "
             "fl, fr, rl, rr. Our foot force/moment sensor sits at the foot pad's centre, the "
             "paper's at the leg, so moments are not comparable in size; the paper's attitude "
             "is the rig's absolute orientation, ours is relative to the world.\n" % args.seed]
    for name, policy in policies(args.checkpoint).items():
        for sc in SCENARIOS:
            cfg = compose([f"scenario={sc}"])
            rec = record_episode(cfg, policy, scenario_randomization(cfg), seed=args.seed)
            parts.append(tables_markdown(rec, sc, name))
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "test_conditions.md").write_text("\n".join(parts))
    print("\n".join(parts))


if __name__ == "__main__":
    main()
