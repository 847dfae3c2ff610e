"""Identify what the paper does not give from its test condition 1 (200 kg, 0.3 m/s, flat)
only; TC2 and TC3 stay held out for experiments/test_conditions.py.

Unknowns (bounds): the nominal stance (hip and knee pitch), the knee spring's anchors, the
drive train's damping and reflected inertia, the foot pad's radius (its area carries the soil
pressure), the soil's stiffness modulus (within the soil
table's 840-2800 kPa/m) and contact damping ratio; the gear ratio in closed form (it only
scales motor speed). Never fitted: anything the paper gives (Table 1, the PD table, masses,
the test conditions themselves).

Targets, all from TC1's tables: hip- and knee-pitch motor speed and joint torque, each the
mean over the four legs (weight 1 each; see `pairs`), the leg sensor's peak FZ (mean over
legs, weight 0.25) and its lever arm |MY| / FZ, the mean over legs of the peak ratios
(weight 0.5): the horizontal distance from the sensor at the leg's mount to the foot; and that
the robot is at rest from 2.5 s (base speed < 5 mm/s; a hinge, weight 1), as the hardware's
attitude at landing completion shows it is.
Loss: weighted sum of squared log ratios sim / measured (a relative error, symmetric in over-
and under-estimate). One deterministic episode per evaluation (randomization=none with TC1's
values; 4 s). Search in the unit box of the bounds: the conf's start, an earlier fit's
stance and a Latin hypercube of starts, then Nelder-Mead from the best four (the loss has
several basins).

Run:  python -m experiments.identify_tc1 --evals 640 --out DIR        (stage 1, ~12 min)
      python -m experiments.identify_tc1 --refine-from DIR/identification_tc1.json \
             --evals 300 --out experiments/results                    (stage 2, ~6 min)
      (about 1.2 s per evaluation on one core of this machine)
Writes identification_tc1.json (fitted values, loss, every evaluation's loss; its provenance,
lunar_exp.results) and prints the
conf lines; conf/robot/paper.yaml and conf/env/paper.yaml carry the result, and
tests/test_identification.py checks that they match the JSON.
"""
from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path

import numpy as np
from experiments.common import ROOT, latin_hypercube, nelder_mead, write_json_result

from lunar_exp.analysis import tables as T
from lunar_exp.analysis.record import record_episode
from lunar_exp.config import compose
from lunar_exp.envs.factory import scenario_randomization
from lunar_exp.rl.policies import NominalPolicy
from lunar_exp.sim import names as N

# config key -> (low, high, start)
UNKNOWNS = {
    "robot.nominal_posture_deg.hip_pitch": (-80.0, 0.0, -30.0),     # joint range -90..30
    "robot.nominal_posture_deg.knee_pitch": (-150.0, -5.0, -40.0),  # joint range -180..70
    "robot.spring.thigh_anchor": (0.10, 0.45, 0.30),
    "robot.spring.shank_anchor": (0.04, 0.20, 0.12),
    "robot.motor_damping": (0.0, 5.0, 0.5),
    "robot.motor_armature": (0.001, 5.0, 0.05),     # rotor inertia x gear^2: up to ~5 kg m^2
    "robot.leg.foot_radius": (0.06, 0.2, 0.1),
    "env.soil.stiffness_modulus": (840.0, 2800.0, 1500.0),
    "env.soil.damping_ratio": (0.05, 1.0, 0.7),
}
# A start besides the conf's: the best stance of an earlier TC1 fit of this model (before the
# free-fall posture and touchdown-speed fixes), a spring-loaded basin the hypercube can miss.
EARLIER_FIT = {"robot.nominal_posture_deg.hip_pitch": -24.95,
               "robot.nominal_posture_deg.knee_pitch": -110.0, "robot.spring.thigh_anchor": 0.40,
               "robot.spring.shank_anchor": 0.13, "robot.motor_damping": 0.01,
               "robot.motor_armature": 0.0054, "robot.leg.foot_radius": 0.142,
               "env.soil.stiffness_modulus": 1547.0, "env.soil.damping_ratio": 0.67}
GEAR_BOUNDS = (30.0, 300.0)
STEPS = 200                 # 4 s: the impact, its rebound, and whether the stance is at rest
REST_FROM_S = 2.5           # the hardware's TC1 attitude at landing completion equals its
REST_SPEED = 0.005          # maximum deflection: it is at rest. Base speed < 5 mm/s from 2.5 s.
FAILED_SPEED = 10.0         # m/s, what a landing that failed before then counts as
UNUSABLE = 100.0            # loss of a stance that cannot stand on its feet at all


def simulate(values: dict) -> dict:
    """TC1 with these unknowns, gear ratio 1: the simulated quantities the targets compare."""
    over = [f"{k}={v}" for k, v in values.items()] + ["robot.gear_ratio=1.0"]
    cfg = compose(["scenario=tc1", "randomization=none", "task.success.terminate=false",
                   "task.action.base=nominal", *over])        # the nominal posture's landing
    rec = record_episode(cfg, NominalPolicy(), scenario_randomization(cfg), seed=0,
                         max_steps=STEPS)
    w = np.abs(T.leg_wrench(rec)).max(0)                      # (4, 6) peak |FX..MZ|
    v = np.linalg.norm(rec.sensor(N.S_LINVEL), axis=-1)[int(REST_FROM_S / rec.dt):]
    return {"speed": T.motor_speed_rpm(rec), "torque": T.joint_torque(rec),
            "fz": w[:, 2], "lever": float(np.mean(w[:, 4] / np.maximum(w[:, 2], 1e-9))),
            # an episode that failed (fell, hit the body) before REST_FROM_S never rests
            "rest_speed": float(v.max()) if len(v) else FAILED_SPEED}


def targets() -> dict:
    hw = T.measured("tc1")
    w = np.abs(np.array(hw["foot_wrench"], float))
    return {"speed": np.array(hw["motor_speed_rpm"], float),
            "torque": np.array(hw["joint_torque_nm"], float),
            "fz": w[:, 2], "lever": float(np.mean(w[:, 4] / w[:, 2]))}


def pairs(sim: dict, hw: dict) -> list[tuple[str, float, float, float]]:
    """(name, simulated, measured, weight) of every target. The simulated landing is
    symmetric (four equal legs: flat, vertical, level), the hardware's legs differ by up to
    +-15 % about their mean (the rig's asymmetry), so each leg quantity is fitted to the mean
    over the hardware's four legs; experiments/test_conditions.py then compares leg M01-1 and
    the maximum as the paper does."""
    out = []
    for j, joint in ((1, "hip_pitch"), (2, "knee_pitch")):
        for q in ("speed", "torque"):
            out.append((f"{joint}.{q}", sim[q][:, j].mean(), hw[q][:, j].mean(), 1.0))
    out.append(("fz", sim["fz"].mean(), hw["fz"].mean(), 0.25))
    out.append(("lever", sim["lever"], hw["lever"], 0.5))
    return out


def gear_ratio(sim: dict, hw: dict) -> float:
    """Least-squares gear ratio in log space over the four speed targets (closed form)."""
    logs = [math.log(m / s) for name, s, m, _ in pairs(sim, hw) if name.endswith(".speed") and s > 0]
    return float(np.clip(math.exp(np.mean(logs)), *GEAR_BOUNDS))


def scaled(sim: dict, gear: float) -> dict:
    return {**sim, "speed": sim["speed"] * gear}


def loss(sim: dict, hw: dict) -> float:
    fit = sum(w * math.log(max(s, 1e-9) / m) ** 2 for _, s, m, w in pairs(sim, hw))
    # at rest, as the hardware is: a hinge on log(speed / REST_SPEED), weight 1
    return float(fit + max(0.0, math.log(sim["rest_speed"] / REST_SPEED)) ** 2)


def from_unit(u: np.ndarray) -> dict:
    u = np.clip(u, 0.0, 1.0)
    return {k: round(lo + x * (hi - lo), 4) for x, (k, (lo, hi, _)) in zip(u, UNKNOWNS.items())}


def main(argv=None):
    p = argparse.ArgumentParser()
    p.add_argument("--evals", type=int, default=600, help="evaluations in all")
    p.add_argument("--starts", type=int, default=64, help="Latin-hypercube starting points")
    p.add_argument("--refine", type=int, default=4, help="best starts refined by Nelder-Mead")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--refine-from", help="stage 2: refine the best of an earlier run's JSON")
    p.add_argument("--out", default=str(ROOT / "experiments" / "results"))
    args = p.parse_args(argv)
    hw = targets()
    history = []
    t0 = time.time()

    def objective(u):
        values = from_unit(u)
        outside = 10.0 * float(np.sum(np.clip(u - 1, 0, None) ** 2 + np.clip(-u, 0, None) ** 2))
        try:
            sim = simulate(values)
        except RuntimeError as e:      # a stance that cannot stand (the calibration says so)
            history.append({"values": values, "gear_ratio": None, "loss": UNUSABLE, "error": str(e)})
            return UNUSABLE + outside
        g = gear_ratio(sim, hw) if np.isfinite(sim["speed"]).all() else 1.0
        f = loss(scaled(sim, g), hw)
        if not math.isfinite(f):       # the physics diverged (NaN readings)
            f = UNUSABLE
        f += outside
        history.append({"values": values, "gear_ratio": g, "loss": f})
        if len(history) % 10 == 0:
            best = min(h["loss"] for h in history)
            print(f"eval {len(history)}: loss {f:.4f} best {best:.4f} ({time.time() - t0:.0f} s)",
                  flush=True)
        return f

    dim = len(UNKNOWNS)

    def refine(u, budget):
        nelder_mead(objective, u, budget)

    previous = None
    if args.refine_from:
        # Stage 2: Nelder-Mead again from an earlier run's best (a fresh simplex there).
        previous = json.loads(Path(args.refine_from).read_text())
        refine(np.array([(previous["fitted"][k] - lo) / (hi - lo)
                         for k, (lo, hi, _) in UNKNOWNS.items()]), args.evals)
    else:
        # The loss has several basins (a folded or a splayed stance, the spring doing more or
        # less of the work): the conf's start, an earlier fit's stance and a Latin hypercube,
        # then Nelder-Mead from the best few.
        rng = np.random.default_rng(args.seed)
        lhs = latin_hypercube(args.starts, dim, rng)
        first = np.array([(s - lo) / (hi - lo) for lo, hi, s in UNKNOWNS.values()])
        earlier = np.array([(EARLIER_FIT[k] - lo) / (hi - lo) for k, (lo, hi, _) in UNKNOWNS.items()])
        starts = sorted(((objective(u), i, u) for i, u in enumerate([first, earlier, *lhs])),
                        key=lambda t: t[:2])
        per_start = max(1, (args.evals - len(history)) // max(1, args.refine))
        for _, _, u in starts[:args.refine]:
            refine(u, per_start)
    best = min(history, key=lambda h: h["loss"])
    sim = scaled(simulate(best["values"]), best["gear_ratio"])
    result = {
        "source": "paper section 8.1, test condition 1 (conf/measured/hardware.yaml: tc1)",
        "fitted": {**best["values"], "robot.gear_ratio": round(best["gear_ratio"], 1)},
        "loss": best["loss"], "rest_speed_m_s": sim["rest_speed"],
        "targets": [{"name": n, "simulated": float(s), "measured": float(m), "weight": w,
                     "deviation_pct": 100.0 * (float(s) / m - 1.0)} for n, s, m, w in pairs(sim, hw)],
        "bounds": {k: [lo, hi] for k, (lo, hi, _) in UNKNOWNS.items()},
        "search": {"starts": args.starts, "refine": args.refine, "seed": args.seed,
                   "evaluations": len(history), "seconds": round(time.time() - t0, 1)},
        "stages": ([*previous.get("stages", [previous["search"]])] if previous else [])
                  + [{"refine_from": args.refine_from, "evaluations": len(history),
                      "loss": best["loss"]}],
        "history": [h["loss"] for h in history],
    }
    result = {"question": "The unknowns the paper does not give, identified on its test "
                          "condition 1", **result}
    write_json_result(Path(args.out) / "identification_tc1.json", result)
    for k, v in result["fitted"].items():
        print(f"{k}: {v}")
    for t in result["targets"]:
        print(f"  {t['name']}: sim {t['simulated']:.2f} measured {t['measured']:.2f} "
              f"({t['deviation_pct']:+.1f} %)")


if __name__ == "__main__":
    main()
