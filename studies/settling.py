"""Which parts of the foot-soil model make the feet hop, and which let them settle?

The hardware's feet touch down one to five times in TC1-TC3 (a 3-5 ms first contact, then one
that lasts); the identified model's hop 10-30 times. On TC1 as flown
(envs.factory.flown_randomization), the nominal posture, 4 s: every combination of the contact
impedance (env.soil.impedance), the ankle's stiffness and damping (robot.leg.ankle), the
compacting regolith (env.soil.compaction, at the given yield pressure) and the pad's shape
(robot.leg.foot_shape). Per combination: the touchdowns of each foot (force above the
touchdown threshold, at substep resolution; experiments/test_conditions.py counts the same
way), the peak leg-sensor FZ and the peak linear acceleration of the body.

Run: python -m studies.settling [--yield-pressure 1.0] [--steps 200] [--limit N] [--out DIR]
Writes studies/results/settling.{json,md} (with their provenance).
"""
from __future__ import annotations

import argparse
import itertools

import numpy as np

from experiments.common import write_result
from experiments.test_conditions import RECORD_WHOLE
from lunar_exp.analysis import tables as T
from lunar_exp.analysis.record import record_episode
from lunar_exp.config import compose
from lunar_exp.envs.factory import flown_randomization
from lunar_exp.rl.policies import NominalPolicy
from studies.common import add_output_options

GRID = {"env.soil.impedance": (0.95, 0.6, 0.3),
        "robot.leg.ankle.stiffness": (20.0, 200.0),
        "robot.leg.ankle.damping": (2.0, 20.0),
        "env.soil.compaction.enabled": (False, True),
        "robot.leg.foot_shape": ("cylinder", "ellipsoid")}


def landing(over: list[str], steps: int) -> dict:
    cfg = compose(["scenario=tc1", "randomization=none", *RECORD_WHOLE, "task.action.base=nominal",
                   *over])
    rec = record_episode(cfg, NominalPolicy(), flown_randomization(cfg), seed=0, max_steps=steps)
    touchdowns = T.touchdowns_ms(rec)
    return {"touchdowns": [len(t) for t in touchdowns],
            "settled": all(t[-1] == "rest" for t in touchdowns),
            "fz_peak_n": round(float(np.abs(T.leg_wrench(rec))[..., 2].max()), 1),
            "lin_acc_peak": round(float(rec.lin_acc.max()), 2)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--yield-pressure", type=float, default=1.0, help="kPa, when compacting")
    p.add_argument("--steps", type=int, default=200, help="control steps recorded (200 = 4 s)")
    p.add_argument("--limit", type=int, help="only the first N combinations (a smoke test)")
    add_output_options(p)
    args = p.parse_args(argv)
    rows = []
    for values in list(itertools.product(*GRID.values()))[:args.limit]:
        over = [f"{k}={v}" for k, v in zip(GRID, values)]
        over.append(f"env.soil.compaction.yield_pressure={args.yield_pressure}")
        rows.append({**dict(zip(GRID, values)), **landing(over, args.steps)})
        print(rows[-1], flush=True)
    md = [f"# {__doc__.splitlines()[0]}\n",
          f"TC1 as flown, nominal posture, {args.steps} control steps; compaction at "
          f"{args.yield_pressure} kPa. Touchdowns per foot (the hardware's: 3, 1, 1, 2).\n",
          "| impedance | ankle N m/rad | ankle N m s/rad | compaction | pad | touchdowns | "
          "most | all settled | peak FZ (N) | peak lin acc (m/s^2) |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=lambda r: max(r["touchdowns"])):
        md.append("| " + " | ".join(str(r[k]) for k in GRID) +
                  f" | {r['touchdowns']} | {max(r['touchdowns'])} | {r['settled']} | "
                  f"{r['fz_peak_n']} | {r['lin_acc_peak']} |")
    write_result("settling", {"grid": {k: list(v) for k, v in GRID.items()},
                              "yield_pressure_kpa": args.yield_pressure, "steps": args.steps,
                              "rows": rows}, md, out=args.out)


if __name__ == "__main__":
    main()
