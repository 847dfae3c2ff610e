"""How the result reads under the other impact window (docs/formulation.md "Where
the peaks come from"). The nominal posture, the classical controller and learned checkpoints
on the headline's fixed episodes (evaluation stream seed 0), their episode peaks taken over
every 2 ms physics substep (`task.impact_window=substep`, the default) and over each 20 ms
control step's mean acceleration (`control_step`: what an IMU read at the control rate would
show). The limits, aborts and the policy's own `peak_acc` observation read the same window,
so a policy trained on substep peaks sees slightly other inputs under `control_step`.

Run: python -m studies.impact_window [--checkpoints policies/residual_rollout32k.pt,...]
       [--scenarios random,tc1,tc2,tc3] [--parallel 2] [--episodes N] [--out DIR]
Writes studies/results/impact_window.{json,md} (with their provenance); --episodes N scores N
episodes of every scenario instead of the headline's counts.
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from experiments.common import executor, policy_overrides, write_result
from lunar_exp.config import compose
from studies.common import add_output_options

WINDOWS = ("substep", "control_step")
EPISODES = {"random": 256, "tc1": 64, "tc2": 64, "tc3": 64}     # the headline's


def score(which: str, scenario: str, window: str, threads: int, episodes: int) -> dict:
    from lunar_exp.evaluate import evaluate
    from lunar_exp.task.metrics import peak_summary

    cfg = compose([*policy_overrides(which), f"scenario={scenario}",
                   f"episodes={episodes}", "seed=0", f"task.impact_window={window}",
                   f"threads={threads}", "media=false"], config_name="evaluate")
    with tempfile.TemporaryDirectory() as d:
        result = evaluate(cfg, Path(d))
    return peak_summary(result["episodes"], cfg.task.limits)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoints", default="policies/residual_rollout32k.pt",
                   help="learned policies, comma-separated ('': the baselines only)")
    p.add_argument("--scenarios", default="random,tc1,tc2,tc3")
    p.add_argument("--parallel", type=int, default=2)
    p.add_argument("--episodes", type=int, help="per scenario (default: the headline's)")
    add_output_options(p)
    args = p.parse_args(argv)
    episodes = {sc: args.episodes or n for sc, n in EPISODES.items()}
    names = ["nominal", "impedance", *filter(None, args.checkpoints.split(","))]
    scenarios = args.scenarios.split(",")
    for sc in scenarios:
        if sc not in EPISODES:
            raise SystemExit(f"--scenarios: {sc!r}: allowed {list(EPISODES)}")
    jobs = [(n, sc, w) for sc in scenarios for n in names for w in WINDOWS]
    threads = 1 if args.parallel > 1 else 2
    with executor(args.parallel) as pool:
        futures = {job: pool.submit(score, *job, threads, episodes[job[1]]) for job in jobs}
        rows = {job: f.result() for job, f in futures.items()}
    result = {"episodes": {sc: episodes[sc] for sc in scenarios}, "seed": 0,
              "results": [{"policy": n, "scenario": sc, "window": w, **rows[(n, sc, w)]}
                          for n, sc, w in jobs]}
    md = ["# The result under either impact window", "",
          f"`python -m studies.impact_window --checkpoints {args.checkpoints} --scenarios "
          f"{args.scenarios}`: the headline's fixed episodes (evaluation seed 0). Medians of "
          "the episode peaks; in brackets the share within the limits (2.0 m/s^2, 12 rad/s^2).",
          "", "| scenario | policy | success (substep / control step) | peak lin, substep | "
          "peak lin, control step | peak ang, substep | peak ang, control step |",
          "|---|---|---|---|---|---|---|"]
    for sc in scenarios:
        for n in names:
            s, c = rows[(n, sc, "substep")], rows[(n, sc, "control_step")]
            md.append(f"| {sc} ({episodes[sc]}) | {n} | {s['success']:.2f} / {c['success']:.2f} | "
                      f"{s['median_peak_lin']:.2f} ({s['lin_within']:.2f}) | "
                      f"{c['median_peak_lin']:.2f} ({c['lin_within']:.2f}) | "
                      f"{s['median_peak_ang']:.1f} ({s['ang_within']:.2f}) | "
                      f"{c['median_peak_ang']:.1f} ({c['ang_within']:.2f}) |")
    write_result("impact_window", result, md, out=args.out)


if __name__ == "__main__":
    main()
