"""The paper's hardware test conditions (section 8.1-8.3) in simulation, compared as the paper
compares them: per joint the motor speed and torque of leg M01-1 and the maximum over legs,
measured vs simulated with the deviation in %; the hip/knee ratios; the touchdowns of each
foot beside the hardware's; the peak wrench at each leg's six-axis sensor; the attitude; how
far each knee spring stretches (the paper gives no measurement of it).

One deterministic episode per condition: randomization=none (the nominal soil, inertia and
touchdown gap of conf/env and conf/robot, the values identified) with the condition's
mass, velocities and slope, recorded whole (8 s: no success end, no acceleration abort).
The conditions the identification fitted (experiments/results/IDENTIFICATION) are marked
"identification", the others "held out".

Run: python -m experiments.test_conditions --policy nominal --out experiments/results
     python -m experiments.test_conditions --policy checkpoint --checkpoint PATH --out DIR
     [--scenarios tc1,tc2,tc3] [--max-steps N: a shorter recording, for a smoke test]
Writes DIR/test_conditions.md and DIR/test_conditions.json (each with its provenance,
lunar_exp.results); the JSON's "deviation_pct" maps
tc1|tc2|tc3 -> hip_roll|hip_pitch|knee_pitch -> speed|torque -> {"leg1": %, "max": %}.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from experiments.common import RESULTS, policy_overrides, write_result
from lunar_exp.analysis import tables as T
from lunar_exp.analysis.record import record_episode
from lunar_exp.config import compose
from lunar_exp.envs.factory import flown_randomization
from lunar_exp.evaluate import policy_config

SCENARIOS = ("tc1", "tc2", "tc3")
# The hardware lands and stands, whatever the task would call it: record the whole 8 s, with
# no success end and no acceleration abort (the peaks are reported, not acted on).
RECORD_WHOLE = ["task.success.terminate=false", "task.limits.lin_acc.abort=1e9",
                "task.limits.ang_acc.abort=1e9"]
# The identification conf/ carries (tests/test_identification.py): the conditions it fitted.
IDENTIFICATION = "identification_tc1_tc2.json"
FITTED = tuple(json.loads((RESULTS / IDENTIFICATION).read_text())["fit_on"])
ROLE = {sc: "identification" if sc in FITTED else "held out" for sc in SCENARIOS}


# What the model is held to against the hardware, per condition (|deviation| in % of the
# measurement, at most): the pitch joints' speed and torque in every cell (leg M01-1 and the
# maximum over legs), TC3's hip-roll torque (maximum over legs), the leg sensor's FZ and FX
# (maximum |.| over legs), TC3's roll change; and at most MAX_TOUCHDOWNS per foot, the last
# lasting to the episode's end. Ours, not the paper's: its own simulation misses its
# hardware by up to 38 % (conf/measured/hardware.yaml, paper_sim_vs_measured).
PITCH_BOUND, HIP_ROLL_BOUND, FZ_BOUND, FX_BOUND, ROLL_CHANGE_BOUND = 30.0, 50.0, 30.0, 50.0, 50.0
MAX_TOUCHDOWNS = 5


def wrench_deviation(cond: dict, column: int) -> float:
    """Deviation in % of the largest |wrench component| over legs at the leg sensor (FX 0 ..
    MZ 5) of one condition of `run`'s data."""
    w = cond["leg_wrench_peaks"]
    sim, hw = (np.abs(np.asarray(w[s], float)[:, column]).max() for s in ("simulated", "measured"))
    return 100.0 * (sim / hw - 1.0)


def criteria(data: dict) -> list[dict]:
    """The fidelity criteria of `run`'s data: one {"name", "value", "bound", "met"} each;
    value is a deviation in % (a touchdown count for the touchdowns)."""
    out = []

    def add(name, value, bound, met=None):
        out.append({"name": name, "value": round(float(value), 2), "bound": bound,
                    "met": bool(abs(value) <= bound if met is None else met)})

    for sc, dev in data["deviation_pct"].items():
        for joint in ("hip_pitch", "knee_pitch"):
            for q in ("speed", "torque"):
                for leg in ("leg1", "max"):
                    add(f"{sc} {joint} {q} {leg}", dev[joint][q][leg], PITCH_BOUND)
        if sc == "tc3":
            add(f"{sc} hip_roll torque max", dev["hip_roll"]["torque"]["max"], HIP_ROLL_BOUND)
        cond = data["conditions"][sc]
        for col, name, bound in ((2, "FZ", FZ_BOUND), (0, "FX", FX_BOUND)):
            add(f"{sc} {name} max", wrench_deviation(cond, col), bound)
        feet = cond["touchdowns_ms"]["simulated"]
        most = max(len(t) for t in feet)
        add(f"{sc} touchdowns", most, MAX_TOUCHDOWNS,
            most <= MAX_TOUCHDOWNS and all(t and t[-1] == "rest" for t in feet))
        if sc == "tc3":
            roll = cond["attitude_deg"]["max_deviation"][1]
            hw_roll = T.measured(sc)["attitude_deg"]["max_deviation"][1]
            add(f"{sc} roll change", 100.0 * (roll / hw_roll - 1.0), ROLL_CHANGE_BOUND)
    return out


def criteria_markdown(rows: list[dict]) -> str:
    unmet = [r for r in rows if not r["met"]]
    lines = [f"## Fidelity criteria: {len(rows) - len(unmet)} of {len(rows)} met\n",
             "Deviation in % of the hardware's (touchdowns: the most on any foot); the bounds "
             "are this project's (experiments/test_conditions.py). Not met:\n",
             "| criterion | value | bound |", "| --- | --- | --- |"]
    lines += [f"| {r['name']} | {r['value']:+.1f} | {r['bound']:g} |" for r in unmet]
    return "\n".join(lines) + "\n"


def roles_line() -> str:
    fitted = [sc.upper() for sc in SCENARIOS if ROLE[sc] == "identification"]
    held = [sc.upper() for sc in SCENARIOS if ROLE[sc] == "held out"]
    return (f"{' and '.join(fitted)} identified the unknowns (experiments/results/"
            f"{IDENTIFICATION}); {' and '.join(held) or 'none'} held out.")


def load(policy: str, checkpoint: str | None):
    """-> (the policy, the overrides its actions need: a checkpoint's own action mapping, e.g.
    a residual about the nominal posture; none for the baselines)."""
    from lunar_exp.evaluate import load_policy

    if policy != "checkpoint":
        return load_policy(compose([f"policy={policy}"], config_name="evaluate"))[0], []
    over = policy_overrides(checkpoint)
    return load_policy(compose(over, config_name="evaluate"))[0], over[2:]


def run(policy_name: str, policy, seed: int = 0, scenarios=SCENARIOS,
        max_steps: int | None = None, overrides=(), label: str | None = None,
        torque_reading: str = "motor") -> tuple[str, dict]:
    """The tables and data of each condition for policy_name (nominal, impedance or
    checkpoint: what the env runs, evaluate.policy_config); `overrides` (load's) give a
    checkpoint's actions their meaning; `label` names the policy in the tables (default:
    policy_name); `torque_reading`: how the joint torques are read (analysis.tables
    TORQUE_READINGS)."""
    label = label or policy_name
    parts = ["# Test conditions (paper 8.1-8.3), simulated: %s\n" % label,
             "One deterministic episode per condition (randomization=none with the condition's "
             "mass, velocities and slope; seed %d; the whole 8 s: no success end, no acceleration abort). Legs 1-4 of the paper are our fl, fr, rl, rr. "
             f"{roles_line()} The leg sensor sits at the leg's mount on the body, as the paper's evidently "
             "does (its |MY| / FZ is 0.54-0.62 m, the foot's horizontal distance from the hip); "
             "the paper's attitude is the rig's absolute orientation, ours is relative to the "
             "world.\n" % seed]
    if torque_reading != "motor":
        parts.append(f"Joint torques read at the gearbox output (`{torque_reading}`: the drive's "
                     "command less its reflected inertia and friction, analysis.tables).\n")
    out = {"policy": label, "overrides": list(overrides), "torque_reading": torque_reading,
           "deviation_pct": {}, "conditions": {}}
    for sc in scenarios:
        cfg = policy_config(compose([f"scenario={sc}", "randomization=none", *RECORD_WHOLE,
                                     *overrides]), policy_name)
        rec = record_episode(cfg, policy, flown_randomization(cfg), seed=seed,
                             max_steps=max_steps)
        parts.append(f"*{sc}: {ROLE[sc]}*\n")
        parts.append(T.tables_markdown(rec, sc, label, torque_reading))
        cmp = T.comparison(rec, sc, torque_reading)
        out["deviation_pct"][sc] = cmp["deviation_pct"]
        hw = T.measured(sc)
        out["conditions"][sc] = {
            "role": ROLE[sc], "measured": cmp["measured"], "simulated": cmp["simulated"],
            "hip_knee_ratios": T.hip_knee_ratios(rec, sc, torque_reading),
            "touchdowns_ms": {"simulated": T.touchdowns_ms(rec), "measured": hw["touchdowns_ms"]},
            "leg_wrench_peaks": {"simulated": T.leg_wrench_peaks(rec).round(3).tolist(),
                                 "measured": hw["foot_wrench"]},
            "attitude_deg": {k: np.round(v, 3).tolist() for k, v in T.attitude(rec).items()},
            # whether Table 1's tension spring does work in the landing (0: it never pulled)
            "knee_spring_mm": T.spring_stretch_mm(rec),
        }
    return "\n".join(parts), out


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--policy", choices=("nominal", "impedance", "checkpoint"), default="nominal")
    p.add_argument("--checkpoint")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"))
    p.add_argument("--scenarios", default=",".join(SCENARIOS))
    p.add_argument("--max-steps", type=int, help="record at most N control steps (default: all)")
    p.add_argument("--torque-reading", choices=T.TORQUE_READINGS, default="motor",
                   help="motor: the drive's command (default); output: at the gearbox output, "
                        "less the drive train's inertia and friction")
    args = p.parse_args(argv)
    if args.policy == "checkpoint" and not args.checkpoint:
        p.error("--policy checkpoint needs --checkpoint PATH")
    scenarios = args.scenarios.split(",")
    if set(scenarios) - set(SCENARIOS):
        p.error(f"--scenarios: of {', '.join(SCENARIOS)}")
    policy, overrides = load(args.policy, args.checkpoint)
    md, data = run(args.policy, policy, args.seed, scenarios, args.max_steps, overrides,
                   torque_reading=args.torque_reading)
    data["checkpoint"] = args.checkpoint
    data["criteria"] = criteria(data)
    md += "\n" + criteria_markdown(data["criteria"])
    write_result("test_conditions", data, md, out=args.out)


if __name__ == "__main__":
    main()
