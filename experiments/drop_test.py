"""Drop test of the zero-residual nominal posture: 0.3 and 0.8 m/s onto 0 and 8 deg slopes.

These are the baseline numbers a learned policy must beat. Writes
experiments/results/drop_test.json and drop_test.md, each with its provenance.
Run: python -m experiments.drop_test [--cases 0.3:0,0.3:8,0.8:0,0.8:8] [--out DIR] [overrides...]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from lunar_exp.analysis.touchdowns import contact_intervals
from lunar_exp.config import compose
from lunar_exp.envs.composer_env import make_composer_env
from lunar_exp.sim import names as N
from lunar_exp.task.impact import FREE_FALL_READS
from lunar_exp.task.terminations import CAUSES

ROOT = Path(__file__).resolve().parent.parent
CASES = [(0.3, 0.0), (0.3, 8.0), (0.8, 0.0), (0.8, 8.0)]


def drop(v: float, slope: float, extra=()) -> dict:
    cfg = compose(["randomization=none", "task.action.base=nominal",   # the nominal posture
                   f"randomization.vertical_velocity.value={v}",
                   f"env.slope={slope}", "env.protrusions.count=0", "task.success.terminate=false",
                   *extra])
    env = make_composer_env(cfg, seed=0)
    ts = env.reset()
    layout = env.task.compiled.layout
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
        # attitude against the support plane over the last 2 s (the stability window asks 2 deg)
        "pitch_last_2s_deg": float(np.mean([i["pitch"][0] for i in infos[-100:]])),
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


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", default=",".join(f"{v}:{s:g}" for v, s in CASES),
                   help="touchdown speed (m/s):slope (deg), comma-separated")
    p.add_argument("--out", type=Path, default=ROOT / "experiments" / "results",
                   help="folder of drop_test.json and drop_test.md")
    p.add_argument("overrides", nargs="*", help="config overrides (every case)")
    args = p.parse_args(argv)
    extra = list(args.overrides)
    cases = [tuple(float(x) for x in c.split(":")) for c in args.cases.split(",")]
    cfg = compose(extra)
    rows = [drop(v, s, extra) for v, s in cases]
    soil, lim = cfg.env.soil, cfg.task.limits
    sloped = [r for r in rows if r["slope_deg"] > 0]
    ends = "; ".join(f"{r['vertical_velocity']} m/s on {r['slope_deg']:.0f} deg: {r['end']}"
                     for r in rows)
    pitch = " and ".join(f"{r['pitch_last_2s_deg']:.1f} deg at {r['vertical_velocity']} m/s"
                         for r in sloped)
    md = (HEADER.format(mass=cfg.robot.total_mass, phi=soil.internal_friction_angle,
                        k=soil.stiffness_modulus)
          + table(rows) + "\n"
          + FOOTER.format(ends=ends, abort=lim.lin_acc.abort, measure=cfg.task.impact_measure,
                          reads=FREE_FALL_READS[cfg.task.impact_measure],
                          lin=lim.lin_acc.limit, ang=lim.ang_acc.limit, pitch=pitch or "-"))
    from experiments.common import write_result

    write_result("drop_test", {"question": QUESTION, "cases": rows}, md, out=args.out,
                 config=cfg)
    return rows, md


QUESTION = "The nominal posture dropped at 0.3 and 0.8 m/s onto 0 and 8 deg slopes"
HEADER = """# Drop test of the nominal posture (zero residual)

The baseline a learned policy must beat: the nominal PD posture alone (`policy=nominal`), robot
at `robot.total_mass` ({mass:g} kg), `randomization=none` otherwise (nominal soil: friction angle
{phi:g} deg, {k:g} kPa/m; no protrusions; touchdown gap 0.03 m), landing straight down at 0.3 and
0.8 m/s on 0 and 8 deg slopes, 8 s each, success does not end the episode.

"""
FOOTER = """
* peak accelerations are episode peaks over every 2 ms physics substep (linear: the impact
  measure `task.impact_measure` = {measure}, {reads}); the paper's limits are {lin:g} m/s^2
  and {ang:g} rad/s^2;
* touchdowns: separate contact intervals of each foot (force above 1 N) at substep resolution;
* settle time: start of the 0.9 s stability window that made the landing a success;
* how each episode ended (time_limit: it ran the 8 s; lin_acc: the body's acceleration passed
  the {abort:g} m/s^2 abort): {ends};
* body pitch against the support plane on 8 deg, mean over the last 2 s: {pitch} (the
  stability window asks at most 2 deg).
"""


if __name__ == "__main__":
    main()
