"""The body's linear acceleration as the impact measure that the peaks, limits and rewards use
(`task.impact_measure`; docs/formulation.md "Peaks").

Both read the body's kinematic acceleration `a` (world frame, gravity removed from MuJoCo's
reading: at rest a = 0, in free fall a = -g z):

  kinematic  |a|: every acceleration, including free fall's, so a landing's episode peak is
             never below g (1.62 m/s^2); the earlier default (its results are marked history).
  braking    sqrt(max(a . n, 0)^2 + c |a - (a . n) n|^2): the deceleration along the support
             direction n (away from the ground; free fall's -g cos(slope) reads 0) and, once a
             foot has touched (c = 1; c = 0 before), the tangential part. Free fall reads 0
             before touchdown, and g sin(slope) in a bounce after it (0.23 m/s^2 on 8 deg).
"""
from __future__ import annotations

import numpy as np

# Over what the step peaks are taken (`task.impact_window`; docs/formulation.md "Peaks"):
#   substep       every physics substep (2 ms): contact transients of a few ms count in full.
#   control_step  the mean acceleration over each control step (20 ms, a boxcar filter with
#                 its first zero at the control rate): what the 50 Hz loop can act on.
WINDOWS = ("substep", "control_step")


def kinematic(acc: np.ndarray, n: np.ndarray, touched: np.ndarray) -> np.ndarray:
    """acc (B, S, 3) world, n (B, 3) unit, touched (B, S) bool -> (B, S) m/s^2."""
    return np.sqrt((acc * acc).sum(-1))


def braking(acc: np.ndarray, n: np.ndarray, touched: np.ndarray) -> np.ndarray:
    along = np.einsum("bsi,bi->bs", acc, n)
    tangential = acc - along[..., None] * n[:, None, :]
    t2 = np.where(touched, (tangential * tangential).sum(-1), 0.0)
    return np.sqrt(np.maximum(along, 0.0) ** 2 + t2)


MEASURES = {"braking": braking, "kinematic": kinematic}
# What free fall reads under each measure, in words for the reports (the why: above).
FREE_FALL_READS = {"kinematic": "every acceleration without gravity, so free fall reads g",
                   "braking": "the deceleration along the support direction, so free fall "
                              "reads 0"}


def windowed(acc: np.ndarray, window: str) -> np.ndarray:
    """acc (B, S, 3) -> the accelerations the peaks read under `window`, (B, S, 3): as they
    are, or each control step's mean repeated over its substeps."""
    if window == "substep":
        return acc
    if window == "control_step":
        return np.broadcast_to(acc.mean(1, keepdims=True), acc.shape)
    raise ValueError(f"task.impact_window={window!r}: allowed {list(WINDOWS)}")


def measure(name: str):
    try:
        return MEASURES[name]
    except KeyError:
        raise ValueError(f"task.impact_measure={name!r}: allowed {list(MEASURES)}") from None
