"""Reproduces the reward ablation: the paper's reward against variants without its parts, over
seeds, as one Hydra multirun (joblib launcher: parallel local jobs; the same sweep runs on a
Slurm cluster with hydra/launcher=lunar_slurm), then the local report.

Run: python experiments/reward_ablation.py [--variants paper,no_peak,no_barrier] [--seeds 0,1]
     [--frames 200000] [--launcher joblib]
Writes experiments/results/ablation/report.md and learning_curves.png.
"""
from __future__ import annotations

import argparse
import subprocess
import sys

from common import RESULTS, ROOT

from lunar_exp.report import main as report


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--variants", default="paper,no_peak,no_barrier")
    p.add_argument("--seeds", default="0,1")
    p.add_argument("--frames", type=int, default=200_000)
    p.add_argument("--launcher", default="joblib")
    p.add_argument("--sweep-dir", default=str(ROOT / "multirun" / "reward_ablation"))
    p.add_argument("extra", nargs="*", help="more overrides, e.g. +experiment=tc3")
    args = p.parse_args()
    cmd = [sys.executable, "-m", "lunar_exp.train", "-m", f"reward={args.variants}",
           f"seed={args.seeds}", f"algo.total_frames={args.frames}", "eval.every=10",
           "checkpoint.every=0", "threads=1", f"hydra/launcher={args.launcher}",
           f"hydra.sweep.dir={args.sweep_dir}", *args.extra]
    if args.launcher == "joblib":
        cmd.append("hydra.launcher.n_jobs=2")
    subprocess.run(cmd, check=True, cwd=ROOT)
    report([args.sweep_dir, "--out", str(RESULTS / "ablation"),
            "--title", f"Reward ablation ({args.variants}; seeds {args.seeds}; {args.frames} frames)"])


if __name__ == "__main__":
    main()
