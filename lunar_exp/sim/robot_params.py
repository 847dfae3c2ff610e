"""Robot quantities derived from conf/robot (Table 1), as plain numbers: no simulator needed,
so the task, the episode sampler and validation read them without importing dm_control."""
from __future__ import annotations

import numpy as np

from lunar_exp.sim import names as N

LEG_PART_MASSES = ("joint_mass", "joint_mass", "thigh_mass", "shank_mass", "foot_mass")


def leg_mass(leg_cfg) -> float:
    """Mass below each hip-roll joint: hip-pitch and knee motors, thigh, shank, foot pad.

    The hip-roll motor (the third joint mass) is fixed to the body and counted in it."""
    return float(sum(leg_cfg[k] for k in LEG_PART_MASSES))


def body_mass(robot_cfg, total_mass: float) -> float:
    return total_mass - 4 * leg_mass(robot_cfg.leg)


def box_inertia(mass: float, size) -> np.ndarray:
    lx, ly, lz = size
    return mass / 12.0 * np.array([ly**2 + lz**2, lx**2 + lz**2, lx**2 + ly**2])


def nominal_posture(robot_cfg) -> np.ndarray:
    """Nominal joint angles (rad) in names.JOINTS order."""
    deg = robot_cfg.nominal_posture_deg
    return np.deg2rad([deg[kind] for _ in N.LEGS for kind in N.JOINT_KINDS])


def joint_ranges(robot_cfg) -> np.ndarray:
    """(12, 2) joint limits in rad, names.JOINTS order."""
    rng = robot_cfg.joint_range_deg
    return np.deg2rad([list(rng[kind]) for _ in N.LEGS for kind in N.JOINT_KINDS])
