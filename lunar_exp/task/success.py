"""Success (paper 5.4) as pure functions: the stability window, held continuously after
touchdown, and buffering sufficiency, evidence that the legs absorbed the landing."""
from __future__ import annotations

import math

import numpy as np

from lunar_exp.task.geometry import Geometry


def stable(geo: Geometry, ang_vel: np.ndarray, contact_fraction: np.ndarray, s) -> np.ndarray:
    """(B,) bool: every condition of the success table holds at this step. s: task.success."""
    return (np.abs(geo.roll_pitch).max(-1) <= math.radians(s.roll_pitch_deg)) \
        & (np.abs(geo.v_n) <= s.normal_velocity) \
        & (np.linalg.norm(geo.v_t, axis=-1) <= s.tangential_velocity) \
        & (np.linalg.norm(ang_vel, axis=-1) <= s.angular_velocity) \
        & (geo.clearance >= s.min_clearance) & (contact_fraction >= s.contact_ratio)


def hold_window(stable_steps: np.ndarray, stable_now: np.ndarray, touched: np.ndarray) -> np.ndarray:
    """Consecutive stable steps since touchdown: +1 while stable, back to 0 otherwise (a
    break restarts the window; before the first touchdown nothing counts)."""
    return np.where(stable_now & touched, stable_steps + 1, 0)


def buffering_sufficient(touched: np.ndarray, max_stroke: np.ndarray, td_speed: np.ndarray,
                         lin_limit: float, stroke_fraction: float, min_stroke: float) -> np.ndarray:
    """The legs compressed at least `stroke_fraction` of the stroke needed to stop the
    touchdown speed at the linear-acceleration limit, v_td^2 / (2 a_limit), and at least
    `min_stroke` (for very slow touchdowns)."""
    need = stroke_fraction * td_speed ** 2 / (2 * lin_limit)
    return touched & (max_stroke >= np.maximum(need, min_stroke))


def succeeded(stable_steps: np.ndarray, window_steps: int, buffered: np.ndarray,
              failed: np.ndarray) -> np.ndarray:
    return (stable_steps >= window_steps) & buffered & ~failed
