"""Reward terms of the paper's table as small pure functions, and the weighted sum.

Each term returns a non-negative raw value per env (B,); conf/reward/*.yaml gives its weight
(which carries the sign) and params. `RewardFunction` checks every configured term and param
against this registry when the env is built, so a typo fails at start-up, not silently.
Formulas and reasons: docs/formulation.md.
"""
from __future__ import annotations

import functools
import inspect
import math
from dataclasses import dataclass

import numpy as np


@dataclass
class StepContext:
    """Everything a reward term may read, batched (B,) unless noted."""
    step_lin_acc: np.ndarray       # max |a| over this step's substeps
    step_ang_acc: np.ndarray
    peak_lin_growth: np.ndarray    # increase of the episode peak this step
    peak_ang_growth: np.ndarray
    peak_lin_acc: np.ndarray       # episode peak so far
    peak_ang_acc: np.ndarray
    lin_limit: float
    lin_abort: float
    ang_limit: float
    ang_abort: float
    v_n: np.ndarray
    v_t: np.ndarray                # (B, 2)
    roll_pitch: np.ndarray         # (B, 2) rad, relative to the support frame
    ang_vel: np.ndarray            # (B, 3)
    clearance: np.ndarray
    joint_dev: np.ndarray          # (B, 12) q - q_nominal
    joint_vel: np.ndarray          # (B, 12)
    torque: np.ndarray             # (B, 12) mean over the step
    action: np.ndarray             # (B, 12)
    prev_action: np.ndarray        # (B, 12)
    contact: np.ndarray            # (B, 4) bool
    foot_force: np.ndarray         # (B, 4) mean normal force over the step
    done: np.ndarray               # bool: the episode ends this step (any reason)
    failed: np.ndarray             # bool: terminated by a failure
    succeeded: np.ndarray          # bool

    @functools.cached_property
    def contact_fraction(self) -> np.ndarray:
        """Share of feet in contact (B,): once per step for every term that reads it."""
        return self.contact.mean(-1)


def _gate(ctx: StepContext, gated: bool) -> np.ndarray:
    """Contact gate: the fraction of feet in contact. Before touchdown the robot cannot change
    its momentum, so stabilization terms are not charged for it."""
    return ctx.contact_fraction if gated else 1.0


BARRIER_CHOICES = {                 # barrier parameter -> its allowed values
    "shape": ("log", "quadratic"),
    "span": ("abort", "limit"),
    "beyond_cap": ("flat", "linear"),
}


def _barrier(x, limit, abort, shape, cap, span, beyond_cap):
    """0 below the limit, rising above it. With u = (x - limit)/s, the excess in units of the
    span s (abort: s = abort - limit, u = 1 at the abort; limit: s = limit, u = 1 at twice
    the limit): log: -log(1 - min(u, cap)), the interior-point barrier (slope 1 right at the
    limit, large as u nears 1); quadratic: min(u, 1)^2 (flat at the limit). beyond_cap (log
    only): flat keeps the value at the cap for larger u; linear continues along the tangent
    there, -log(1 - cap) + (u - cap)/(1 - cap), so a larger excess always costs more."""
    for key, value in (("shape", shape), ("span", span), ("beyond_cap", beyond_cap)):
        if value not in BARRIER_CHOICES[key]:
            raise ValueError(f"barrier {key} {value!r}: allowed {BARRIER_CHOICES[key]}")
    u = np.clip((x - limit) / ((abort if span == "abort" else 2 * limit) - limit), 0.0, None)
    if shape == "quadratic":
        return np.minimum(u, 1.0) ** 2
    at_cap = -np.log1p(-np.minimum(u, cap))
    if beyond_cap == "flat":
        return at_cap
    return at_cap + np.maximum(u - cap, 0.0) / (1.0 - cap)


def alive(ctx):
    return np.ones_like(ctx.v_n)


def lin_acc_barrier(ctx, shape: str = "log", cap: float = 0.99, span: str = "abort",
                    beyond_cap: str = "flat"):
    return _barrier(ctx.step_lin_acc, ctx.lin_limit, ctx.lin_abort, shape, cap, span, beyond_cap)


def ang_acc_barrier(ctx, shape: str = "log", cap: float = 0.99, span: str = "abort",
                    beyond_cap: str = "flat"):
    return _barrier(ctx.step_ang_acc, ctx.ang_limit, ctx.ang_abort, shape, cap, span, beyond_cap)


def step_peak_lin_acc(ctx):
    return ctx.step_lin_acc ** 2


def step_peak_ang_acc(ctx):
    return ctx.step_ang_acc ** 2


def peak_growth_lin(ctx):
    return ctx.peak_lin_growth


def peak_growth_ang(ctx):
    return ctx.peak_ang_growth


def terminal_peak_lin(ctx):
    return np.where(ctx.done, ctx.peak_lin_acc / ctx.lin_limit, 0.0)


def terminal_peak_ang(ctx):
    return np.where(ctx.done, ctx.peak_ang_acc / ctx.ang_limit, 0.0)


def normal_velocity(ctx, gated: bool = True):
    return _gate(ctx, gated) * ctx.v_n ** 2


def tangential_velocity(ctx, gated: bool = True):
    return _gate(ctx, gated) * (ctx.v_t ** 2).sum(-1)


def attitude(ctx, gated: bool = True):
    return _gate(ctx, gated) * (ctx.roll_pitch ** 2).sum(-1)


def angular_velocity(ctx, gated: bool = True):
    return _gate(ctx, gated) * (ctx.ang_vel ** 2).sum(-1)


def height_barrier(ctx, floor: float = 0.15):
    return np.clip((floor - ctx.clearance) / floor, 0.0, 1.0) ** 2


def joint_deviation(ctx):
    return (ctx.joint_dev ** 2).sum(-1)


def joint_velocity(ctx):
    return (ctx.joint_vel ** 2).sum(-1)


def torque_effort(ctx, scale: float = 1.0):
    """sum (tau / scale)^2: scale 1 reads N m; the torque limit makes it a fraction."""
    return ((ctx.torque / scale) ** 2).sum(-1)


def action_smoothness(ctx):
    return ((ctx.action - ctx.prev_action) ** 2).sum(-1)


def contact_ratio(ctx):
    return ctx.contact_fraction


def normal_force_variance(ctx):
    return ctx.foot_force.var(-1)


def failure(ctx):
    return ctx.failed.astype(float)


def success(ctx):
    return ctx.succeeded.astype(float)


TERMS = {f.__name__: f for f in (
    alive, lin_acc_barrier, ang_acc_barrier, step_peak_lin_acc, step_peak_ang_acc,
    peak_growth_lin, peak_growth_ang, terminal_peak_lin, terminal_peak_ang, normal_velocity,
    tangential_velocity, attitude, angular_velocity, height_barrier, joint_deviation,
    joint_velocity, torque_effort, action_smoothness, contact_ratio, normal_force_variance,
    failure, success)}
# Terms paid once, at an event; never scaled by dt.
SPARSE = frozenset({"terminal_peak_lin", "terminal_peak_ang", "failure", "success"})
# Parameters that divide: > 0 (why, for the message).
POSITIVE_PARAMS = {"scale": "the torque that counts as 1", "floor": "the clearance in m below "
                   "which the barrier rises; it divides"}
# Terms that must be penalties (weight <= 0) or bonuses (weight >= 0).
BONUSES = frozenset({"contact_ratio", "success"})


def _finite_number(x) -> bool:
    return not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x)


class RewardFunction:
    """Weighted sum of the configured terms; validated against TERMS at construction."""

    def __init__(self, reward_cfg, control_timestep: float):
        self.terms = {}
        if not isinstance(reward_cfg.get("dt_scaled"), bool):
            raise ValueError(f"reward.dt_scaled={reward_cfg.get('dt_scaled')!r}: must be true or false")
        for name, entry in reward_cfg.terms.items():
            if entry is None:   # an ablation removes a term by setting it to null
                continue
            if not hasattr(entry, "get"):
                raise ValueError(f"reward.terms.{name}={entry!r}: must be {{weight, params}} or null")
            if name not in TERMS:
                raise ValueError(f"reward.terms.{name}: unknown reward term; known: {sorted(TERMS)}")
            params = dict(entry.get("params") or {})
            allowed = list(inspect.signature(TERMS[name]).parameters)[1:]
            for p in params:
                if p not in allowed:
                    raise ValueError(f"reward.terms.{name}.params.{p}: unknown parameter; "
                                     f"allowed: {allowed}")
            for p, choices in BARRIER_CHOICES.items():
                if p in params and params[p] not in choices:
                    raise ValueError(f"reward.terms.{name}.params.{p}={params[p]!r}: "
                                     f"allowed {list(choices)}")
            if "cap" in params and _finite_number(params["cap"]) and not 0 < params["cap"] < 1:
                raise ValueError(f"reward.terms.{name}.params.cap={params['cap']}: must be in (0, 1)")
            weight = entry.get("weight")
            if not _finite_number(weight):
                raise ValueError(f"reward.terms.{name}.weight={weight!r}: must be a finite number")
            for p, v in params.items():
                # A parameter takes the type of its default (bool flags, float bounds).
                default = inspect.signature(TERMS[name]).parameters[p].default
                if isinstance(default, bool) and not isinstance(v, bool) or \
                        isinstance(default, float) and not _finite_number(v):
                    kind = "true or false" if isinstance(default, bool) else "a finite number"
                    raise ValueError(f"reward.terms.{name}.params.{p}={v!r}: must be {kind}")
            for p in POSITIVE_PARAMS:
                if p in params and params[p] <= 0:
                    raise ValueError(f"reward.terms.{name}.params.{p}={params[p]}: must be > 0 "
                                     f"({POSITIVE_PARAMS[p]})")
            weight = float(weight)
            if name in BONUSES and weight < 0 or name not in BONUSES and weight > 0:
                kind = "a bonus (>= 0)" if name in BONUSES else "a penalty (<= 0)"
                raise ValueError(f"reward.terms.{name}.weight={weight}: must be {kind}")
            scale = control_timestep if (reward_cfg.dt_scaled and name not in SPARSE) else 1.0
            self.terms[name] = (TERMS[name], weight * scale, params)

    def __call__(self, ctx: StepContext):
        """-> (total (B,), {term: weighted value (B,)})"""
        parts = {name: w * fn(ctx, **p) for name, (fn, w, p) in self.terms.items()}
        total = sum(parts.values()) if parts else np.zeros_like(ctx.v_n)
        return total, parts
