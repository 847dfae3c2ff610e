"""Phase analysis of a recorded episode (paper 3.1): per-phase statistics and shaded plots."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from lunar_exp.analysis.record import Recording
from lunar_exp.analysis.tables import foot_forces
from lunar_exp.analysis.touchdowns import contact_intervals
from lunar_exp.sim import names as N
from lunar_exp.task.landing import PHASES

COLORS = ("#cfe3ff", "#ffd9c9", "#d6f5d6")


def substep_phase(rec: Recording) -> np.ndarray:
    return np.repeat(rec.info["phase"], rec.substeps)


def body_energy(rec: Recording) -> np.ndarray:
    """Kinetic plus potential energy of the body (J) at every substep."""
    v = rec.sensor(N.S_LINVEL)
    z = rec.sensor(N.S_POS)[:, 2]
    return 0.5 * rec.body_mass * (v**2).sum(-1) + rec.body_mass * rec.gravity * z


def lin_acc(rec: Recording) -> np.ndarray:
    """Per substep: the task's impact measure as recorded (task.impact_measure), else |a|."""
    if rec.lin_acc is not None:
        return rec.lin_acc
    return np.linalg.norm(rec.sensor(N.S_LINACC) - [0.0, 0.0, rec.gravity], axis=-1)


def ang_acc(rec: Recording) -> np.ndarray:
    return np.linalg.norm(rec.sensor(N.S_ANGACC), axis=-1)


def phase_stats(rec: Recording) -> list[dict]:
    ph = substep_phase(rec)
    e, la, aa = body_energy(rec), lin_acc(rec), ang_acc(rec)
    comp = np.repeat(rec.info["compression"], rec.substeps)
    starts = [s for iv in contact_intervals(foot_forces(rec), rec.contact_threshold, rec.dt)
              for s, _ in iv]
    attitude = np.maximum(np.abs(rec.info["roll"]), np.abs(rec.info["pitch"]))   # per control step
    out = []
    for k, name in enumerate(PHASES):
        idx = np.flatnonzero(ph == k)
        if not len(idx):
            out.append({"phase": name, "duration_s": 0.0})
            continue
        i0, i1 = idx[0], idx[-1]
        t0, t1 = i0 * rec.dt, (i1 + 1) * rec.dt
        out.append({
            "phase": name, "start_s": round(t0, 3), "duration_s": round(t1 - t0, 3),
            "energy_dissipated_j": float(e[max(i0 - 1, 0)] - e[i1]),
            "peak_lin_acc": float(la[idx].max()), "peak_ang_acc": float(aa[idx].max()),
            "compression_m": float(comp[i1] - (comp[i0 - 1] if i0 else 0.0)),
            "max_attitude_deg": float(attitude[rec.info["phase"] == k].max()),
            "touchdowns": int(sum(t0 <= s < t1 for s in starts)),
        })
    return out


def stats_markdown(stats: list[dict]) -> str:
    rows = ["| phase | start (s) | duration (s) | energy dissipated (J) | peak lin acc (m/s^2) | "
            "peak ang acc (rad/s^2) | compression (m) | max roll or pitch (deg) | touchdowns |",
            "|---" * 9 + "|"]
    for s in stats:
        if s["duration_s"] == 0:
            rows.append(f"| {s['phase']} | - | 0 | - | - | - | - | - | - |")
            continue
        rows.append(f"| {s['phase']} | {s['start_s']:.3f} | {s['duration_s']:.3f} | "
                    f"{s['energy_dissipated_j']:.1f} | {s['peak_lin_acc']:.2f} | "
                    f"{s['peak_ang_acc']:.2f} | {s['compression_m']:.3f} | "
                    f"{s['max_attitude_deg']:.2f} | {s['touchdowns']} |")
    return "\n".join(rows) + "\n"


def shade_phases(ax, rec: Recording, legend: bool = True):
    """Each phase of the episode as a coloured band over its control steps."""
    step = rec.dt * rec.substeps
    t_ctl = (np.arange(len(rec.info["phase"])) + 1) * step
    for k in range(len(PHASES)):
        idx = np.flatnonzero(rec.info["phase"] == k)
        if len(idx):
            ax.axvspan(t_ctl[idx[0]] - step, t_ctl[idx[-1]], color=COLORS[k],
                       label=PHASES[k] if legend else None)


def plot_accelerations(rec: Recording, path: Path, limits: dict, title: str = ""):
    """Body linear and angular acceleration at every physics substep against their limits
    (limits: quantity -> (limit, abort), conf/task), phases shaded, each foot's touchdowns
    marked; the abort threshold is drawn only where the curve comes near it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = rec.time
    starts = contact_intervals(foot_forces(rec), rec.contact_threshold, rec.dt)
    fig, axes = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True)
    for ax, (key, label, y) in zip(axes, (("lin_acc", "linear acc (m/s^2)", lin_acc(rec)),
                                          ("ang_acc", "angular acc (rad/s^2)", ang_acc(rec)))):
        shade_phases(ax, rec, legend=ax is axes[0])
        limit, abort = limits[key]
        ax.plot(t, y, lw=0.8, color="k", label="body")
        ax.axhline(limit, color="tab:red", ls="--", lw=1, label=f"limit {limit:g}")
        if np.nanmax(y) > 0.5 * abort:
            ax.axhline(abort, color="tab:red", ls=":", lw=1, label=f"abort {abort:g}")
        for f, (leg, iv) in enumerate(zip(N.LEGS, starts)):
            for s0, _ in iv:
                ax.axvline(s0, color=f"C{f}", lw=0.8, alpha=0.8,
                           label=f"touchdown {leg}" if ax is axes[0] and s0 == iv[0][0] else None)
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def plot(rec: Recording, path: Path, title: str = ""):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t_sub = rec.time
    t_ctl = (np.arange(len(rec.info["phase"])) + 1) * rec.dt * rec.substeps
    torque = rec.stack([N.s_torque(j) for j in N.JOINTS])
    series = [
        ("clearance (m)", t_ctl, [rec.info["clearance"]], None),
        ("v_n (m/s)", t_ctl, [rec.info["v_n"]], None),
        ("linear acc (m/s^2)", t_sub, [lin_acc(rec)], None),
        ("angular acc (rad/s^2)", t_sub, [ang_acc(rec)], None),
        ("feet in contact", t_ctl, [rec.info["contact_count"]], None),
        ("joint torque (N m)", t_sub, list(torque.T), [f"{j}" for j in N.JOINTS]),
    ]
    fig, axes = plt.subplots(len(series), 1, figsize=(10, 13), sharex=True)
    for ax, (label, t, ys, names) in zip(axes, series):
        shade_phases(ax, rec, legend=ax is axes[0])
        for i, y in enumerate(ys):
            ax.plot(t, y, lw=0.8, label=names[i] if names and i % 3 == 1 else None)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].legend(loc="upper right", fontsize=6, ncol=4)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
