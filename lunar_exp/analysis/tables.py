"""The paper's hardware-test tables (section 8), built from a recorded episode."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from lunar_exp.analysis.record import Recording
from lunar_exp.analysis.touchdowns import contact_intervals
from lunar_exp.sim import names as N

MEASURED = Path(__file__).resolve().parents[2] / "conf" / "measured" / "hardware.yaml"
WRENCH = ("FX", "FY", "FZ", "MX", "MY", "MZ")
RAD_S_TO_RPM = 60.0 / (2.0 * np.pi)


def measured(scenario: str) -> dict | None:
    data = OmegaConf.to_container(OmegaConf.load(MEASURED))
    return data.get(scenario)


def motor_speed_rpm(rec: Recording) -> np.ndarray:
    """(4 legs, 3 motors) max |speed| in rpm: gear x joint speed; the PFBM knee motor turns
    with q_hip_pitch + q_knee."""
    qd = rec.stack([N.s_jointvel(j) for j in N.JOINTS]).reshape(-1, 4, 3)
    motor = qd.copy()
    motor[..., 2] = qd[..., 1] + qd[..., 2]
    return np.abs(motor).max(0) * rec.gear_ratio * RAD_S_TO_RPM


def joint_torque(rec: Recording) -> np.ndarray:
    """(4, 3) max |motor torque| (N m)."""
    return np.abs(rec.stack([N.s_torque(j) for j in N.JOINTS]).reshape(-1, 4, 3)).max(0)


def foot_forces(rec: Recording) -> np.ndarray:
    return rec.stack([N.s_foot_touch(l) for l in N.LEGS])


def touchdowns_ms(rec: Recording) -> list[list]:
    """Per leg, the duration (ms) of each touchdown; one still open at the end is "rest"."""
    f = foot_forces(rec)
    end = len(f) * rec.dt
    out = []
    for iv in contact_intervals(f, rec.contact_threshold, rec.dt):
        out.append(["rest" if abs(s + d - end) < 1e-9 else round(1000 * d, 1) for s, d in iv])
    return out


def foot_wrench_peaks(rec: Recording) -> np.ndarray:
    """(4, 6) signed value of largest magnitude of FX..MZ in each foot's frame."""
    w = np.concatenate([rec.stack([N.s_foot_force(l) for l in N.LEGS]),
                        rec.stack([N.s_foot_torque(l) for l in N.LEGS])], -1)   # (T, 4, 6)
    idx = np.abs(w).argmax(0)
    return np.take_along_axis(w, idx[None], 0)[0]


def attitude(rec: Recording) -> dict:
    """Pitch, roll, yaw (deg) at first touchdown, at maximum deflection from it, at landing
    completion (episode end), and the maximum deviation from first touchdown per axis."""
    att = rec.attitude_deg()
    touch = np.flatnonzero((foot_forces(rec) > rec.contact_threshold).any(1))
    t0 = int(touch[0]) if len(touch) else 0
    dev = att[t0:] - att[t0]
    k = t0 + int(np.linalg.norm(dev, axis=1).argmax())
    return {"first_touchdown": att[t0], "max_deflection": att[k], "completion": att[-1],
            "max_deviation": np.abs(dev).max(0)}


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def tables_markdown(rec: Recording, scenario: str, policy: str) -> str:
    ms, tq, wr, att = motor_speed_rpm(rec), joint_torque(rec), foot_wrench_peaks(rec), attitude(rec)
    tds = touchdowns_ms(rec)
    paper = measured(scenario)
    out = [f"### {scenario}: {policy}", "",
           "Motor speed (rpm, gear ratio %.0f) and joint torque (N m), maxima per leg" % rec.gear_ratio, "",
           _row(["leg", "hip roll rpm", "hip pitch rpm", "knee rpm", "hip roll N m",
                 "hip pitch N m", "knee N m"]), _row(["---"] * 7)]
    for i, leg in enumerate(N.LEGS):
        out.append(_row([leg, *(f"{v:.0f}" for v in ms[i]), *(f"{v:.2f}" for v in tq[i])]))
    out.append(_row(["max", *(f"**{v:.0f}**" for v in ms.max(0)), *(f"**{v:.2f}**" for v in tq.max(0))]))
    out += ["", "Touchdowns per foot (duration of each, ms; rest = in contact to the end)", "",
            _row(["leg", "count", "durations"]), _row(["---"] * 3)]
    for leg, t in zip(N.LEGS, tds):
        out.append(_row([leg, len(t), ", ".join(map(str, t)) or "-"]))
    out += ["", "Peak foot force and moment in the foot frame (N, N m)", "",
            _row(["leg", *WRENCH]), _row(["---"] * 7)]
    for leg, w in zip(N.LEGS, wr):
        out.append(_row([leg, *(f"{v:.2f}" for v in w)]))
    out.append(_row(["max abs", *(f"**{v:.2f}**" for v in np.abs(wr).max(0))]))
    out += ["", "Attitude (deg)", "", _row(["", "pitch", "roll", "yaw"]), _row(["---"] * 4)]
    for k in ("first_touchdown", "max_deflection", "completion", "max_deviation"):
        out.append(_row([k.replace("_", " "), *(f"{v:.2f}" for v in att[k])]))
    if paper:
        out += ["", "Simulation against the paper's hardware measurement (maxima over legs)", "",
                _row(["joint", "quantity", "measured", "this sim", "deviation"]), _row(["---"] * 5)]
        meas_speed = np.array(paper["motor_speed_rpm"]).max(0)
        meas_tq = np.array(paper["joint_torque_nm"]).max(0)
        for j, name in enumerate(("hip roll", "hip pitch", "knee pitch")):
            for q, m, s in (("motor speed (rpm)", meas_speed[j], ms.max(0)[j]),
                            ("joint torque (N m)", meas_tq[j], tq.max(0)[j])):
                out.append(_row([name, q, f"{m:.2f}", f"{s:.2f}", f"{s - m:+.2f}"]))
        mw = np.abs(np.array(paper["foot_wrench"])).max(0)
        for c, m, s in zip(WRENCH, mw, np.abs(wr).max(0)):
            out.append(_row(["foot", f"max abs {c}", f"{m:.2f}", f"{s:.2f}", f"{s - m:+.2f}"]))
        dev = paper["attitude_deg"]["max_deviation"]
        for c, m, s in zip(("pitch", "roll", "yaw"), dev, att["max_deviation"]):
            out.append(_row(["body", f"max {c} deviation (deg)", f"{m:.2f}", f"{s:.2f}", f"{s - m:+.2f}"]))
    return "\n".join(out) + "\n"
