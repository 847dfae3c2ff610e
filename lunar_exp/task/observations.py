"""The policy's observation (paper 6.2.1) as registered terms: name, size, function.

The observation is one flat float32 vector per env, the terms concatenated in table order:
the paper's TERMS, then the EXTRA terms that `task.observation.extra` names (ours, off by
default), in the order listed. An `ObservationLayout` names the slices; `PAPER` is the paper's
layout (LAYOUT, SIZE, OBSERVATIONS, split: its parts), and since extras come after, every
paper term sits at the same slice in any layout. To add an observation, add one row to TERMS
or EXTRA (checkpoints record the layout and refuse another one).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from lunar_exp.sim import names as N
from lunar_exp.task.geometry import Geometry
from lunar_exp.task.signals import Signals


@dataclass
class ObservationContext:
    """What an observation term may read, batched (B, ...)."""
    geo: Geometry              # in the observed frame (terrain, or world for the ablation)
    sig: Signals               # the current reading (its last substep)
    joint_dev: np.ndarray      # (B, 12) q - q_nominal
    contact: np.ndarray        # (B, 4) bool, foot normal force above the threshold now
    step_force: np.ndarray     # (B, 4) mean foot normal force over the last control step, N
    peak_lin_acc: np.ndarray   # (B,) episode peaks so far
    peak_ang_acc: np.ndarray
    specific_force: np.ndarray  # (B, 3) mean over the last control step of what an
                                # accelerometer reads (a - g, world), m/s^2


@dataclass(frozen=True)
class ObservationTerm:
    name: str
    size: int
    fn: Callable[[ObservationContext], np.ndarray]     # -> (B, size)


TERMS = (
    ObservationTerm("clearance", 1, lambda c: c.geo.clearance[:, None]),
    # the support direction seen from the body: world n in body coordinates, R^T n
    ObservationTerm("support_dir", 3, lambda c: np.einsum("bji,bj->bi", c.geo.rot, c.geo.n)),
    ObservationTerm("velocity_nt", 3, lambda c: np.concatenate([c.geo.v_n[:, None], c.geo.v_t], -1)),
    ObservationTerm("roll_pitch", 2, lambda c: c.geo.roll_pitch),
    ObservationTerm("ang_vel", 3, lambda c: c.sig.ang_vel),                # body frame
    ObservationTerm("joint_pos", N.N_JOINTS, lambda c: c.joint_dev),
    ObservationTerm("joint_vel", N.N_JOINTS, lambda c: c.sig.joint_vel),
    ObservationTerm("foot_contact", 4, lambda c: c.contact),
    # contact-gated: no force reading in the air
    ObservationTerm("foot_force", 4, lambda c: c.step_force * c.contact),
    ObservationTerm("peak_acc", 2, lambda c: np.stack([c.peak_lin_acc, c.peak_ang_acc], -1)),
)

# Ours, beyond the paper's list (task.observation.extra; docs/formulation.md "Observations").
EXTRA = {t.name: t for t in (
    # the body's IMU accelerometer, body frame, mean over the last control step: with the foot
    # forces it shows the mass once the feet push (their normal forces sum to m f.n), which no
    # paper term does
    ObservationTerm("accelerometer", 3,
                    lambda c: np.einsum("bji,bj->bi", c.geo.rot, c.specific_force)),
)}


class ObservationLayout:
    """The terms of one observation, their slices and the flat size."""

    def __init__(self, extra=()):
        unknown = [k for k in extra if k not in EXTRA]
        if unknown:
            raise ValueError(f"task.observation.extra: unknown terms {unknown}; known {list(EXTRA)}")
        if len(set(extra)) != len(extra):
            raise ValueError(f"task.observation.extra: {list(extra)} names a term twice")
        self.extra = tuple(extra)
        self.terms = TERMS + tuple(EXTRA[k] for k in self.extra)
        self.sizes = {t.name: t.size for t in self.terms}        # name -> size, in order
        self.slices: dict[str, slice] = {}
        start = 0
        for t in self.terms:
            self.slices[t.name] = slice(start, start + t.size)
            start += t.size
        self.size = start

    def observe(self, ctx: ObservationContext) -> np.ndarray:
        """(B, size) float32. A non-finite value is an error: the physics guard should have
        ended the episode before any observation could be NaN."""
        B = ctx.geo.v_n.shape[0]
        out = np.empty((B, self.size), dtype=np.float32)
        for t in self.terms:
            out[:, self.slices[t.name]] = t.fn(ctx)
        if not np.isfinite(out).all():
            bad = next(k for k, s in self.slices.items() if not np.isfinite(out[:, s]).all())
            raise FloatingPointError(
                f"non-finite observation {bad!r}: the physics guard should have ended this "
                "episode; check env.divergence_velocity and the contact parameters")
        return out

    def split(self, flat):
        """Flat observations (..., size), numpy or torch -> {name: view (..., size)}."""
        return {k: flat[..., s] for k, s in self.slices.items()}


def layout_of(observation_cfg) -> ObservationLayout:
    """The layout a config's task.observation selects."""
    return ObservationLayout(tuple(observation_cfg.extra))


PAPER = ObservationLayout()
OBSERVATIONS, LAYOUT, SIZE = PAPER.sizes, PAPER.slices, PAPER.size
observe, split = PAPER.observe, PAPER.split
