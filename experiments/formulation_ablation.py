"""The formulation ablation of issue 14 (docs/formulation.md, "Formulation decided by
evidence"): which of our choices decide between a soft landing and a fast one. Two axes, full
factorial, over seeds, as one Hydra multirun (joblib: two local jobs at a time; the same sweep
runs on Slurm with hydra/launcher=lunar_slurm), then the local report:

  task.success.terminate                      true (a success ends the episode) | false
  reward.terms.torque_effort.params.scale     1 (torques in N m) | the torque limit (fraction)

Run: python experiments/formulation_ablation.py [--seeds 0,1] [--frames 200000]
Writes experiments/results/formulation_ablation/report.md and learning_curves.png.
"""
from __future__ import annotations

import argparse

from common import RESULTS, ROOT, sweep

from lunar_exp.report import main as report

AXES = ("task.success.terminate=true,false",
        "+reward.terms.torque_effort.params.scale=1.0,${robot.pd.torque_limit}")


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--seeds", default="0,1")
    p.add_argument("--frames", type=int, default=200_000)
    p.add_argument("--launcher", default="joblib")
    p.add_argument("--sweep-dir", default=str(ROOT / "multirun" / "formulation_ablation"))
    p.add_argument("extra", nargs="*", help="more overrides")
    args = p.parse_args()
    sweep(list(AXES), args.seeds, args.frames, args.launcher, args.sweep_dir,
          ["eval.every=50", "eval.episodes=32", "eval.video_every=0", *args.extra])
    report([args.sweep_dir, "--out", str(RESULTS / "formulation_ablation"),
            "--baselines", "nominal,impedance",
            "--title", f"Formulation ablation (seeds {args.seeds}; {args.frames} frames)"])


if __name__ == "__main__":
    main()
