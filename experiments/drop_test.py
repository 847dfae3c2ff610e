"""Drop test of the zero-residual nominal posture: 0.3 and 0.8 m/s onto 0 and 8 deg slopes.

These are the baseline numbers a learned policy must beat. Writes
experiments/results/drop_test.json and the Markdown table in docs/drop_test.md.
Run: python experiments/drop_test.py [overrides...]
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from lunar_exp.analysis.touchdowns import contact_intervals
from lunar_exp.config import compose
from lunar_exp.envs.composer_env import make_composer_env
from lunar_exp.sim import names as N
from lunar_exp.task.landing import CAUSES

ROOT = Path(__file__).resolve().parent.parent
CASES = [(0.3, 0.0), (0.3, 8.0), (0.8, 0.0), (0.8, 8.0)]


def drop(v: float, slope: float, extra=()) -> dict:
    cfg = compose(["randomization=none", f"randomization.vertical_velocity.value={v}",
                   f"env.slope={slope}", "env.protrusions.count=0", "task.success.terminate=false",
                   *extra])
    env = make_composer_env(cfg, seed=0)
    ts = env.reset()
    layout = env.task.layout
    forces, infos, success_step = [], [], None
    while not ts.last():
        ts = env.step(np.zeros(12))
        r = env.task.result
        infos.append(r.info)
        forces.append(layout.stack(env.task.last_substep_sensors, [N.s_foot_touch(l) for l in N.LEGS]))
        if success_step is None and r.info["success"][0]:
            success_step = len(infos)
    force = np.concatenate(forces)
    thr = cfg.task.observation.contact_force_threshold
    td = contact_intervals(force, thr, cfg.env.physics_timestep)
    last = infos[-1]
    window = cfg.task.success.window
    return {
        "vertical_velocity": v, "slope_deg": slope, "total_mass": cfg.robot.total_mass,
        "peak_lin_acc": float(last["peak_lin_acc"][0]), "peak_ang_acc": float(last["peak_ang_acc"][0]),
        "min_clearance": float(last["min_clearance"][0]), "compression": float(last["compression"][0]),
        "touchdowns_per_foot": {leg: len(t) for leg, t in zip(N.LEGS, td)},
        "first_touchdown_ms": {leg: round(1000 * t[0][1], 1) if t else None for leg, t in zip(N.LEGS, td)},
        "settle_time_s": None if success_step is None else
        round(success_step * cfg.env.control_timestep - window, 2),
        "success": success_step is not None,
        "end": CAUSES[int(last["cause"][0])],
    }


def table(rows) -> str:
    head = ("| v (m/s) | slope | peak lin acc (m/s^2) | peak ang acc (rad/s^2) | min clearance (m) | "
            "compression (m) | touchdowns fl/fr/rl/rr | settle time (s) | success |")
    out = [head, "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        b = "/".join(str(r["touchdowns_per_foot"][leg]) for leg in N.LEGS)
        st = "-" if r["settle_time_s"] is None else f"{r['settle_time_s']:.2f}"
        out.append(f"| {r['vertical_velocity']} | {r['slope_deg']:.0f} deg | {r['peak_lin_acc']:.2f} | "
                   f"{r['peak_ang_acc']:.2f} | {r['min_clearance']:.3f} | {r['compression']:.3f} | "
                   f"{b} | {st} | {'yes' if r['success'] else 'no'} |")
    return "\n".join(out)


def main(extra=()):
    rows = [drop(v, s, extra) for v, s in CASES]
    (ROOT / "experiments" / "results").mkdir(parents=True, exist_ok=True)
    (ROOT / "experiments" / "results" / "drop_test.json").write_text(json.dumps(rows, indent=2))
    md = table(rows)
    print(md)
    return rows, md


if __name__ == "__main__":
    main(sys.argv[1:])
