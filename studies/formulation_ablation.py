"""The formulation ablations (docs/formulation.md, "Formulation by evidence"):
which of our choices decide between a soft landing and a hard or fast one. Each study is a
full factorial over seeds, one Hydra multirun (joblib: two local jobs at a time; the same sweep
runs on Slurm with hydra/launcher=lunar_slurm), then the local report.

  termination  task.success.terminate                   true (a success ends the episode) | false
               reward.terms.torque_effort.params.scale  1 (torques in N m) | the torque limit
  peaks        reward                                   paper | peak_led (conf/reward/peak_led.yaml)
               task.action.base                         nominal | impedance (a residual about
                                                        the classical controller)
  barrier      reward                                   peak_led, its barrier rising past the cap
               task.action.base                         impedance  (paper's row: the peaks study)
  lr           algo.lr                                  1e-4 | 3e-5 (3e-4: the barrier study), on
                                                        peak_led about the impedance controller
  paper_lr     reward                                   paper at algo.lr 1e-4 about the impedance
                                                        controller (peak_led's row: the lr study)
  batch        algo.rollout_length                      512 x 16 envs = 8192 frames (~20 landings per update, against
                                                        ~5 at 2048 in all; the same 2048
                                                        minibatches, so as many gradient steps
                                                        per frame), defaults otherwise

The studies run before a default changed pin what they ran with ("as it ran"): the paper
reward and algo.lr 3e-4 (the defaults are now peak_led and 1e-4).

Run: python -m studies.formulation_ablation --study peaks [--seeds 0,1] [--frames 300000]
     [--out DIR] [--sweep-dir DIR] [--report-only]
Writes studies/results/<study dir>/report.{json,md} (with their provenance) and
learning_curves.png (--out DIR: DIR/<study dir>/).
"""
from __future__ import annotations

import argparse

from experiments.common import ROOT, add_provenance, sweep
from lunar_exp.report import main as report
from studies.common import add_output_options

AS_RAN = ("algo.lr=3e-4",)     # the learning rate of every study before the "lr" study
# Every study below ran with 2048 frames per update in all (128 steps per env; "batch": 512)
# and a critic that saw the observation, before either default changed.
CRITIC_AS_RAN = "algo.critic_inputs=observation"
ROLLOUT_AS_RAN = "algo.rollout_length=128"
SCORED_AS_RAN = "eval.stream=eval"  # every study below was reported on evaluation episodes,
                                    # before the periodic evaluation moved to validation ones

STUDIES = {   # name -> (axes, results dir, default frames)
    "termination": (("task.success.terminate=true,false",
                     "reward.terms.torque_effort.params.scale=1.0,${robot.pd.torque_limit}",
                     "reward=paper", "task.action.base=nominal", *AS_RAN, SCORED_AS_RAN,
                     ROLLOUT_AS_RAN),
                    "formulation_ablation", 200_000),                    # before the base
    "peaks": (("reward=paper,peak_led", "task.action.base=nominal,impedance",
               *(f"reward.terms.{b}.params.{p}" for b in ("lin_acc_barrier", "ang_acc_barrier")
                 for p in ("cap=0.99", "beyond_cap=flat")), *AS_RAN, SCORED_AS_RAN, ROLLOUT_AS_RAN),
              "peak_ablation", 300_000),                                 # before "barrier"
    "barrier": (("reward=peak_led", "task.action.base=impedance", *AS_RAN, SCORED_AS_RAN,
                 ROLLOUT_AS_RAN),
                "peak_barrier", 300_000),  # peak_led, barrier rising past its cap; paper: "peaks"
    "lr": (("reward=peak_led", "task.action.base=impedance", "algo.lr=1e-4,3e-5", SCORED_AS_RAN,
            ROLLOUT_AS_RAN),
           "peak_lr", 300_000),                                       # 3e-4: the "barrier" study
    "paper_lr": (("reward=paper", "task.action.base=impedance", "algo.lr=1e-4", SCORED_AS_RAN,
                  ROLLOUT_AS_RAN),
                 "paper_lr", 300_000),                       # peak_led at 1e-4: the "lr" study
    "batch": (("reward=peak_led", "task.action.base=impedance", "algo.lr=1e-4",
               "algo.rollout_length=512", SCORED_AS_RAN), "batch", 300_000),  # 128: "lr"
}


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--study", choices=sorted(STUDIES), default="peaks")
    p.add_argument("--seeds", default="0,1")
    p.add_argument("--frames", type=int, help="per run (default: the study's)")
    p.add_argument("--launcher", default="joblib")
    p.add_argument("--sweep-dir", help="default: multirun/<results dir>")
    p.add_argument("--report-only", action="store_true", help="report an existing sweep dir")
    p.add_argument("extra", nargs="*", help="more overrides")
    add_output_options(p)
    args = p.parse_args(argv)
    axes, name, frames = STUDIES[args.study]
    frames = args.frames or frames
    sweep_dir = args.sweep_dir or str(ROOT / "multirun" / name)
    if not args.report_only:
        sweep(list(axes), args.seeds, frames, args.launcher, sweep_dir,
              ["eval.every=50", "eval.episodes=32", "eval.video_every=0", CRITIC_AS_RAN,
               *args.extra])
    out = args.out / name
    report([sweep_dir, "--out", str(out), "--baselines", "nominal,impedance",
            "--title", f"Formulation ablation, {args.study} (seeds {args.seeds}; {frames} frames)"])
    add_provenance([out / "report.json", out / "report.md"])


if __name__ == "__main__":
    main()
