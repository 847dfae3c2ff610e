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


def motor_velocity(rec: Recording) -> np.ndarray:
    """(T*S, 4 legs, 3 motors) joint-side velocity of the motor coordinates (rad/s): the hip
    joints, and the PFBM knee motor's shank-to-hip-link angle q_hip_pitch + q_knee."""
    qd = rec.stack([N.s_jointvel(j) for j in N.JOINTS]).reshape(-1, 4, 3)
    motor = qd.copy()
    motor[..., 2] = qd[..., 1] + qd[..., 2]
    return motor


def motor_speed_rpm(rec: Recording) -> np.ndarray:
    """(4 legs, 3 motors) max |speed| in rpm: gear x joint-side speed."""
    return np.abs(motor_velocity(rec)).max(0) * rec.gear_ratio * RAD_S_TO_RPM


# How a joint torque is read (the paper does not say): `motor`, the drive's torque command at
# the joint side (what a current-based reading gives; the PD's output); `output`, what the
# gearbox passes on to the link, the command less the drive train's own reflected inertia and
# friction, tau - J qdd - b qd on the motor coordinate (what a torque sensor at the joint
# reads; J and b are robot.motor_armature and robot.motor_damping).
TORQUE_READINGS = ("motor", "output")


def joint_torque(rec: Recording, reading: str = "motor") -> np.ndarray:
    """(4, 3) max |joint torque| (N m) per leg and motor, read as `reading` (TORQUE_READINGS)."""
    tau = rec.stack([N.s_torque(j) for j in N.JOINTS]).reshape(-1, 4, 3)
    if reading == "output":
        if rec.episode is None:
            raise ValueError("the output torque reading needs the recording's episode (its "
                             "drive train)")
        qd = motor_velocity(rec)
        qdd = np.gradient(qd, rec.dt, axis=0)
        tau = tau - rec.episode.motor_armature * qdd - rec.episode.motor_damping * qd
    elif reading != "motor":
        raise ValueError(f"torque reading {reading!r}: one of {', '.join(TORQUE_READINGS)}")
    return np.abs(tau).max(0)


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


def spring_length(rec: Recording, springs: np.ndarray | None = None) -> np.ndarray:
    """(T, 4) each knee spring's length (m) at every substep, as MuJoCo computes it from the
    recorded pose; `springs`: their tendon ids (ModelIndex.springs), if already at hand."""
    import mujoco

    from lunar_exp.sim.model import ModelIndex

    springs = ModelIndex(rec.model).springs if springs is None else springs
    data = mujoco.MjData(rec.model)
    out = []
    for q in rec.qpos:
        data.qpos[:] = q
        mujoco.mj_fwdPosition(rec.model, data)
        out.append(data.ten_length[springs].copy())
    return np.array(out)


def spring_stretch_mm(rec: Recording) -> dict:
    """The knee springs (per leg): their length at the start, their longest, and their most
    stretch over the free length (mm; 0: the spring never pulled)."""
    from lunar_exp.sim.model import ModelIndex

    springs = ModelIndex(rec.model).springs
    free = float(rec.model.tendon_lengthspring[springs[0], 1])
    l = spring_length(rec, springs)
    return {"free_length_mm": round(1000 * free, 1),
            "start_mm": np.round(1000 * l[0], 1).tolist(),
            "max_mm": np.round(1000 * l.max(0), 1).tolist(),
            "max_stretch_mm": np.round(1000 * np.maximum(l.max(0) - free, 0.0), 1).tolist()}


def leg_wrench(rec: Recording) -> np.ndarray:
    """(T, 4, 6) FX FY FZ MX MY MZ of each leg's six-axis sensor at its mount on the body, in
    the mount's frame (names.leg_ft_site): the wrench the leg puts on the body, so a leg under
    load reads FZ > 0 and, with its foot outboard (+x), MY = -FZ x lever < 0, as the paper's
    sensor does. MuJoCo reads the body's wrench on the leg: the negative of this."""
    return -np.concatenate([rec.stack([N.s_leg_force(l) for l in N.LEGS]),
                            rec.stack([N.s_leg_torque(l) for l in N.LEGS])], -1)


def leg_wrench_peaks(rec: Recording) -> np.ndarray:
    """(4, 6) signed value of largest magnitude of FX..MZ per leg, as the paper's tables give."""
    w = leg_wrench(rec)
    idx = np.abs(w).argmax(0)
    return np.take_along_axis(w, idx[None], 0)[0]


JOINT_KEYS = ("hip_roll", "hip_pitch", "knee_pitch")


def comparison(rec: Recording, scenario: str, reading: str = "motor") -> dict | None:
    """The paper's comparison for one test condition: per joint, motor speed and torque of leg
    M01-1 (our fl) and the maximum over legs, measured, simulated and deviation in % of the
    measurement; None for a scenario without hardware data."""
    paper = measured(scenario)
    if not paper:
        return None
    sim = {"speed": motor_speed_rpm(rec), "torque": joint_torque(rec, reading)}
    hw = {"speed": np.array(paper["motor_speed_rpm"], float),
          "torque": np.array(paper["joint_torque_nm"], float)}
    out = {"measured": {}, "simulated": {}, "deviation_pct": {}}
    for j, joint in enumerate(JOINT_KEYS):
        for part in ("measured", "simulated", "deviation_pct"):
            out[part][joint] = {}
        for q in ("speed", "torque"):
            m = {"leg1": float(hw[q][0, j]), "max": float(hw[q][:, j].max())}
            s = {"leg1": float(sim[q][0, j]), "max": float(sim[q][:, j].max())}
            out["measured"][joint][q] = m
            out["simulated"][joint][q] = s
            out["deviation_pct"][joint][q] = {k: 100.0 * (s[k] / m[k] - 1.0) for k in m}
    return out


def hip_knee_ratios(rec: Recording, scenario: str, reading: str = "motor") -> dict:
    """Hip-pitch over knee-pitch maxima (over legs) of torque and motor speed, sim and
    hardware: the leg's geometry under load, independent of scale and gear ratio."""
    ms, tq = motor_speed_rpm(rec).max(0), joint_torque(rec, reading).max(0)
    out = {"simulated": {"torque": float(tq[1] / tq[2]), "speed": float(ms[1] / ms[2])}}
    paper = measured(scenario)
    if paper:
        hs = np.array(paper["motor_speed_rpm"], float).max(0)
        ht = np.array(paper["joint_torque_nm"], float).max(0)
        out["measured"] = {"torque": float(ht[1] / ht[2]), "speed": float(hs[1] / hs[2])}
    return out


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


def _durations(t) -> str:
    return ", ".join(str(x) for x in t) or "-"


def tables_markdown(rec: Recording, scenario: str, policy: str, reading: str = "motor") -> str:
    ms, tq = motor_speed_rpm(rec), joint_torque(rec, reading)
    wr, att = leg_wrench_peaks(rec), attitude(rec)
    tds = touchdowns_ms(rec)
    paper = measured(scenario)
    out = [f"### {scenario}: {policy}", "",
           "Motor speed (rpm, gear ratio %.0f) and joint torque (N m), maxima per leg" % rec.gear_ratio, "",
           _row(["leg", "hip roll rpm", "hip pitch rpm", "knee rpm", "hip roll N m",
                 "hip pitch N m", "knee N m"]), _row(["---"] * 7)]
    for i, leg in enumerate(N.LEGS):
        out.append(_row([leg, *(f"{v:.0f}" for v in ms[i]), *(f"{v:.2f}" for v in tq[i])]))
    out.append(_row(["max", *(f"**{v:.0f}**" for v in ms.max(0)), *(f"**{v:.2f}**" for v in tq.max(0))]))
    hw_td = paper["touchdowns_ms"] if paper else [[]] * 4
    out += ["", "Touchdowns per foot (duration of each, ms; rest = in contact to the end)", "",
            _row(["leg", "count", "durations", "hardware count", "hardware durations"]),
            _row(["---"] * 5)]
    for leg, t, h in zip(N.LEGS, tds, hw_td):
        out.append(_row([leg, len(t), _durations(t), len(h) if paper else "-", _durations(h)]))
    out += ["", "Peak leg wrench at the leg's six-axis sensor (its mount on the body, mount frame; "
            "compression FZ > 0; N, N m)", "", _row(["leg", *WRENCH]), _row(["---"] * 7)]
    for leg, w in zip(N.LEGS, wr):
        out.append(_row([leg, *(f"{v:.2f}" for v in w)]))
    out.append(_row(["max abs", *(f"**{v:.2f}**" for v in np.abs(wr).max(0))]))
    out += ["", "Attitude (deg)", "", _row(["", "pitch", "roll", "yaw"]), _row(["---"] * 4)]
    for k in ("first_touchdown", "max_deflection", "completion", "max_deviation"):
        out.append(_row([k.replace("_", " "), *(f"{v:.2f}" for v in att[k])]))
    cmp = comparison(rec, scenario, reading)
    if cmp:
        out += ["", "Simulation against the paper's hardware measurement: leg M01-1 (fl) and the "
                "maximum over legs; deviation in % of the measurement", "",
                _row(["joint", "quantity", "leg1 measured", "leg1 sim", "leg1 dev %",
                      "max measured", "max sim", "max dev %"]), _row(["---"] * 8)]
        for joint in JOINT_KEYS:
            for q, unit in (("speed", "motor speed (rpm)"), ("torque", "joint torque (N m)")):
                m, sv, d = (cmp[k][joint][q] for k in ("measured", "simulated", "deviation_pct"))
                out.append(_row([joint.replace("_", " "), unit,
                                 f"{m['leg1']:.2f}", f"{sv['leg1']:.2f}", f"{d['leg1']:+.1f}",
                                 f"{m['max']:.2f}", f"{sv['max']:.2f}", f"{d['max']:+.1f}"]))
        r = hip_knee_ratios(rec, scenario, reading)
        out += ["", _row(["hip / knee ratio (maxima over legs)", "measured", "this sim"]),
                _row(["---"] * 3)]
        for q in ("torque", "speed"):
            out.append(_row([q, f"{r['measured'][q]:.2f}", f"{r['simulated'][q]:.2f}"]))
        out += ["", _row(["leg sensor", "measured max abs", "this sim", "deviation"]),
                _row(["---"] * 4)]
        mw = np.abs(np.array(paper["foot_wrench"])).max(0)
        for c, m, sv in zip(WRENCH, mw, np.abs(wr).max(0)):
            out.append(_row([c, f"{m:.2f}", f"{sv:.2f}", f"{sv - m:+.2f}"]))
        dev = paper["attitude_deg"]["max_deviation"]
        out += ["", _row(["attitude", "measured max deviation (deg)", "this sim", "deviation"]),
                _row(["---"] * 4)]
        for c, m, sv in zip(("pitch", "roll", "yaw"), dev, att["max_deviation"]):
            out.append(_row([c, f"{m:.2f}", f"{sv:.2f}", f"{sv - m:+.2f}"]))
    return "\n".join(out) + "\n"
