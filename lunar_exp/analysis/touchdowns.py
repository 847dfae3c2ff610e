"""Touchdowns (contact intervals) of each foot at physics-substep resolution."""
from __future__ import annotations

import numpy as np


def contact_intervals(force: np.ndarray, threshold: float, dt: float) -> list[list[tuple]]:
    """force: (T_substeps, feet) normal force. -> per foot, [(start_s, duration_s), ...] of
    each touchdown (force above threshold); an interval still open at the end runs to it."""
    on = force > threshold
    out = []
    for f in range(on.shape[1]):
        c = np.concatenate([[False], on[:, f], [False]]).astype(int)
        starts = np.flatnonzero(np.diff(c) == 1)
        ends = np.flatnonzero(np.diff(c) == -1)
        out.append([(s * dt, (e - s) * dt) for s, e in zip(starts, ends)])
    return out
