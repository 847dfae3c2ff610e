"""Terminations as an ordered table (cause, predicate): the order is the priority when several
happen in one step. A predicate is a pure function of the step's readings and the limits.

To add a termination, add a row; its cause name joins `CAUSES` (and the logs' cause/<name>)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from lunar_exp.task.geometry import Geometry
from lunar_exp.task.signals import Signals


@dataclass
class TerminationContext:
    sig: Signals
    geo: Geometry
    step_lin_acc: np.ndarray      # (B,) max over the step's substeps
    step_ang_acc: np.ndarray


@dataclass(frozen=True)
class Limits:
    lin_abort: float              # m/s^2
    ang_abort: float              # rad/s^2
    tilt: float                   # rad
    divergence_velocity: float    # m/s or rad/s

    @classmethod
    def from_config(cls, cfg) -> "Limits":
        lim = cfg.task.limits
        return cls(lin_abort=float(lim.lin_acc.abort), ang_abort=float(lim.ang_acc.abort),
                   tilt=math.radians(lim.tilt_deg),
                   divergence_velocity=float(cfg.env.divergence_velocity))


def diverged(c: TerminationContext, lim: Limits) -> np.ndarray:
    """A non-finite reading, or a velocity no landing reaches: the simulation blew up."""
    v = lim.divergence_velocity
    s = c.sig
    return ~s.finite | (np.abs(s.lin_vel).max(-1) > v) | (np.abs(s.ang_vel).max(-1) > v) | \
        (np.abs(s.joint_vel).max(-1) > v)


TERMINATIONS: tuple[tuple[str, Callable[[TerminationContext, Limits], np.ndarray]], ...] = (
    ("physics", diverged),
    ("body_contact", lambda c, lim: (c.sig.torso_touch > 0).any(1)),
    ("lin_acc", lambda c, lim: c.step_lin_acc > lim.lin_abort),
    ("ang_acc", lambda c, lim: c.step_ang_acc > lim.ang_abort),
    ("tilt", lambda c, lim: c.geo.tilt > lim.tilt),
)

# Every way an episode step can end: none, the failures in priority order, success, time.
CAUSES = ("none", *(name for name, _ in TERMINATIONS), "success", "time_limit")
CAUSE = {c: i for i, c in enumerate(CAUSES)}


def failure_cause(ctx: TerminationContext, lim: Limits) -> np.ndarray:
    """(B,) int: the CAUSE code of the first failure in table order, 0 where none."""
    cause = np.zeros(ctx.step_lin_acc.shape[0], dtype=np.int64)
    for name, predicate in reversed(TERMINATIONS):
        cause[predicate(ctx, lim)] = CAUSE[name]
    return cause
