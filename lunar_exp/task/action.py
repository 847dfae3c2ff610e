"""What the policy's action means (task.action; docs/formulation.md "Residual base", "Variable
impedance"): its size, and the map from it to the joint action the PD tracks.

    base=nominal, space=joints    the joint action is the policy's (the paper's residual about
                                  the nominal posture, or end-to-end targets: residual=false)
    base=impedance, space=joints  the classical law's action plus the policy's (a residual
                                  policy on a classical one), saturated
    base=impedance, space=gains   the law with the per-leg gains the action modulates
"""
from __future__ import annotations

import numpy as np

from lunar_exp.sim import names as N
from lunar_exp.task.control import LEG_GAINS, ControllerView, GainModulation, ImpedanceLaw, check_gains

BASES = ("nominal", "impedance")
SPACES = ("joints", "gains")


def check(action_cfg) -> tuple[str, str]:
    """task.action -> (base, space), or ValueError naming the key."""
    base, space = action_cfg.base, action_cfg.space
    if base not in BASES:
        raise ValueError(f"task.action.base={base!r}: allowed {list(BASES)}")
    if space not in SPACES:
        raise ValueError(f"task.action.space={space!r}: allowed {list(SPACES)}")
    if base == "nominal" and space != "joints":
        raise ValueError(f"task.action.space={space}: modulates a base controller's gains; "
                         "needs task.action.base=impedance")
    return base, space


def as_actions(action) -> np.ndarray:
    """A policy's actions (array, tensor or list) as float64, where every stepper takes them;
    complex values are refused (a cast would silently drop their imaginary part)."""
    a = np.asarray(action)
    if np.iscomplexobj(a):
        raise ValueError(f"action: complex values (dtype {a.dtype}); actions must be real "
                         "numbers in [-1, 1]")
    return a.astype(np.float64, copy=False)


def action_size(cfg) -> int:
    """The policy's action dimension: 12 joint residuals or targets (space=joints), or per leg
    its LEG_GAINS modulations (space=gains)."""
    return len(N.LEGS) * len(LEG_GAINS) if cfg.task.action.space == "gains" else N.N_JOINTS


def action_map(cfg, legs):
    """-> None (the policy's action is the joint action) or a function (ControllerView,
    action (B, A)) -> the joint action applied (B, 12) in [-1, 1]. `legs`: the stepper's
    sim/model.LegGeometry."""
    base, space = check(cfg.task.action)
    if base == "nominal":
        return None
    law = ImpedanceLaw(legs, cfg.robot, cfg.task.action.scale_deg)
    if space == "gains":
        modulated = GainModulation(law, cfg.controller, cfg.task.action.gains)
        return lambda view, a: modulated(view, a).astype(np.float64)
    gains = check_gains(cfg.controller)

    def apply(view: ControllerView, a: np.ndarray) -> np.ndarray:
        return np.clip(a + law(view, gains).astype(np.float64), -1.0, 1.0)
    return apply
