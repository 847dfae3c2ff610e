"""Reproduces the reward ablation: the paper's reward against variants without its parts, over
seeds, as one Hydra multirun (joblib launcher: parallel local jobs; the same sweep runs on a
Slurm cluster with hydra/launcher=lunar_slurm), then the local report.

Run: python -m experiments.reward_ablation [--variants paper,no_peak,no_barrier] [--seeds 0,1]
     [--frames 200000] [--launcher joblib] [--out DIR]
Writes experiments/results/ablation/report.{json,md} (with their provenance) and
learning_curves.png.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from experiments.common import RESULTS, ROOT, add_provenance, sweep

from lunar_exp.report import main as report


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--variants", default="paper,no_peak,no_barrier")
    p.add_argument("--seeds", default="0,1")
    p.add_argument("--frames", type=int, default=200_000)
    p.add_argument("--launcher", default="joblib")
    p.add_argument("--sweep-dir", default=str(ROOT / "multirun" / "reward_ablation"))
    p.add_argument("--out", type=Path, default=RESULTS / "ablation", help="the report's folder")
    p.add_argument("extra", nargs="*", help="more overrides, e.g. +experiment=tc3")
    args = p.parse_args(argv)
    sweep([f"reward={args.variants}"], args.seeds, args.frames, args.launcher, args.sweep_dir,
          ["eval.every=10", *args.extra])
    report([args.sweep_dir, "--out", str(args.out),
            "--title", f"Reward ablation ({args.variants}; seeds {args.seeds}; {args.frames} frames)"])
    add_provenance([args.out / "report.json", args.out / "report.md"])


if __name__ == "__main__":
    main()
