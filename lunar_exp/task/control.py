"""The classical baseline as a law of named inputs: per-leg joint impedance with a leg extension
and attitude leveling along each leg's vertical (docs/formulation.md, "Classical baseline").

The PD of the paper acts on every joint as tau = Kp (q* - q) - Kd qdot. With the residual
target q* = q_nom + Delta this law shapes it into the impedance

    tau = rho Kp (q_ext - q) - eta Kd qdot + Kp J+ u_att,

a spring rho times as stiff as the PD's about the posture q_ext = q_nom + J+ (e - r), and a
damper eta times the PD's, by choosing

    Delta = (q_ext - q_nom) + (1 - rho) (q - q_ext) + (1 - eta) (Kd / Kp) qdot + J+ u_att.

Touchdown velocity matching: the geared motors' reflected inertia (robot.motor_armature) makes
a leg at rest hit like a rigid one, so below a clearance c_r the target shortens every leg by
r = beta (c_r - c), a fraction beta of the body's descent since c_r: at touchdown the joints
are already turning the way the landing compresses them and the feet arrive at (1 - beta) of
the body's speed. After touchdown the same law lowers the stiffness about c_r.

J is the 1x2 Jacobian of the foot's height in the body frame with respect to (hip pitch,
knee pitch) at the nominal posture (sim/model.LegGeometry, from the stepper's own model), J+
its pseudo-inverse: e (m) lengthens every leg along the body's vertical; u_att (m) levels the
body once a foot touches, from roll phi and pitch theta and their rates (corner height error
y phi - x theta):

    u_att,i = -k_att (y_i phi - x_i theta) - d_att (y_i omega_x - x_i omega_y).

Hip roll keeps the PD (landings barely turn it). The target saturates at the residual
authority (task.action.scale_deg), as any policy's.

The law reads a `ControllerView`, always in the terrain frame: an observation ablation
(task.observation.frame=world) changes what the policy sees, never the controller under it.
Computed in float32, as the observation it used to read.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lunar_exp.sim import names as N

GAINS = ("stiffness_scale", "damping_scale", "extension", "retraction", "retraction_start",
         "attitude_gain", "attitude_rate_gain")
# What a policy's action sets per leg under task.action.space=gains (GainModulation).
LEG_GAINS = ("stiffness", "damping", "extension")
# The joints the law drives: each leg's hip and knee pitch (leg-major).
PITCH = np.array([N.JOINTS.index(f"{leg}_{k}") for leg in N.LEGS for k in ("hip_pitch", "knee_pitch")])

# The controller view: what the law reads, by name and size (terrain frame, float32).
VIEW = {"clearance": 1, "roll_pitch": 2, "ang_vel": 3, "joint_dev": N.N_JOINTS,
        "joint_vel": N.N_JOINTS, "contact": len(N.LEGS)}


@dataclass
class ControllerView:
    """Batched (B, size) float32 inputs of the law, in the terrain frame."""
    clearance: np.ndarray     # (B, 1) m along the support direction
    roll_pitch: np.ndarray    # (B, 2) rad, relative to the support frame
    ang_vel: np.ndarray       # (B, 3) rad/s, body frame
    joint_dev: np.ndarray     # (B, 12) q - q_nominal, rad
    joint_vel: np.ndarray     # (B, 12) rad/s
    contact: np.ndarray       # (B, 4) 1.0 where a foot carries load

    @classmethod
    def of(cls, **parts) -> "ControllerView":
        """From the named parts (arrays of any float type, (B,) or (B, size)), cast to float32."""
        missing = [k for k in VIEW if k not in parts]
        if missing:
            raise ValueError(f"controller view: missing {missing}")
        return cls(**{k: np.asarray(parts[k], dtype=np.float32).reshape(-1, n)
                      for k, n in VIEW.items()})

    @classmethod
    def from_observation(cls, split: dict) -> "ControllerView":
        """From a terrain-frame observation's named parts (task.observations layout)."""
        return cls.of(clearance=split["clearance"], roll_pitch=split["roll_pitch"],
                      ang_vel=split["ang_vel"], joint_dev=split["joint_pos"],
                      joint_vel=split["joint_vel"], contact=split["foot_contact"])

    def rows(self, rows) -> "ControllerView":
        return ControllerView(**{k: getattr(self, k)[rows] for k in VIEW})


def check_gains(gains) -> dict:
    """GAINS -> float, or a (B, 1) float32 array (env b's own value; a search scoring B
    candidates at once). Extra keys (e.g. conf/controller's name) are ignored."""
    missing = [g for g in GAINS if g not in gains]
    if missing:
        raise ValueError(f"controller: missing gains {missing}; expected {list(GAINS)}")

    def value(v):
        if np.ndim(v) == 0:
            return float(v)
        return np.asarray(v, dtype=np.float32).reshape(-1, 1)
    return {g: value(gains[g]) for g in GAINS}


class ImpedanceLaw:
    """The law above for one robot: `(view, gains) -> joint action (B, 12)` in [-1, 1]."""

    def __init__(self, legs, robot_cfg, scale_deg: float):
        jac = np.asarray(legs.jacobian)
        # Joint change per metre of leg extension (the foot lowered along the body's z).
        ext = -jac / (jac ** 2).sum(-1, keepdims=True)                    # (4, 2)
        self.ext = ext.reshape(-1).astype(np.float32)                     # (8,) per PITCH slot
        self.hips = np.asarray(legs.hips, dtype=np.float32)               # (4, 2) x, y
        self.kd_over_kp = float(robot_cfg.pd.kd) / float(robot_cfg.pd.kp)
        self.authority = math.radians(float(scale_deg))

    def corner_height_error(self, view: ControllerView) -> tuple[np.ndarray, np.ndarray]:
        """How far each body corner sits too high relative to the support frame,
        y phi - x theta (m), and its rate, y omega_x - x omega_y (m/s): (B, 4) each."""
        roll, pitch = view.roll_pitch[:, 0:1], view.roll_pitch[:, 1:2]
        wx, wy = view.ang_vel[:, 0:1], view.ang_vel[:, 1:2]
        x, y = self.hips[:, 0], self.hips[:, 1]
        return y * roll - x * pitch, y * wx - x * wy

    def offsets(self, view: ControllerView, g: dict) -> np.ndarray:
        """The law's pitch-joint target offsets Delta (B, 8), rad, before saturation. Gains `g`
        (check_gains' form; stiffness_scale, damping_scale and extension may also be (B, 8):
        one per leg, each value twice, for the leg's hip and knee pitch slots)."""
        dev = view.joint_dev[:, PITCH]
        qd = view.joint_vel[:, PITCH]
        retract = g["retraction"] * np.maximum(g["retraction_start"] - view.clearance, 0.0)
        offset = self.ext * (g["extension"] - retract)
        delta = offset + (1 - g["stiffness_scale"]) * (dev - offset) \
            + (1 - g["damping_scale"]) * self.kd_over_kp * qd
        corner, corner_rate = self.corner_height_error(view)
        u = -g["attitude_gain"] * corner - g["attitude_rate_gain"] * corner_rate   # (B, 4) m
        touched = view.contact.max(-1, keepdims=True)               # level once a foot is down
        return delta + np.repeat(touched * u, 2, -1) * self.ext

    def to_action(self, delta: np.ndarray) -> np.ndarray:
        """Pitch offsets (B, 8), rad -> the joint action (B, 12) in [-1, 1], float32."""
        action = np.zeros((delta.shape[0], N.N_JOINTS), dtype=np.float32)
        action[:, PITCH] = delta / self.authority
        return np.clip(action, -1.0, 1.0)

    def __call__(self, view: ControllerView, gains: dict) -> np.ndarray:
        return self.to_action(self.offsets(view, gains))


class GainModulation:
    """task.action.space=gains: the policy's action a in [-1, 1]^12 modulates the law's gains
    every control step, per leg (leg-major, LEG_GAINS within a leg):

        rho_i = rho * f_rho ** a_i,rho     eta_i = eta * f_eta ** a_i,eta     e_i = e + r_e a_i,e

    (f_rho, f_eta, r_e: task.action.gains; rho, eta, e and the other gains: conf/controller).
    a = 0 is the controller; the applied joint action is the law's, saturated as any policy's."""

    def __init__(self, law: ImpedanceLaw, tuned: dict, ranges):
        self.law, self.tuned = law, check_gains(tuned)
        self.log_factors = np.array([math.log(float(ranges.stiffness_factor)),
                                     math.log(float(ranges.damping_factor))], dtype=np.float32)
        self.extension_range = float(ranges.extension_range)

    def gains(self, action: np.ndarray) -> dict:
        """action (B, 12) -> the law's gains: per leg (B, 8) for LEG_GAINS, the rest as tuned."""
        a = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
        a = a.reshape(a.shape[0], len(N.LEGS), len(LEG_GAINS))
        base = self.tuned
        per_leg = {
            "stiffness_scale": base["stiffness_scale"] * np.exp(self.log_factors[0] * a[..., 0]),
            "damping_scale": base["damping_scale"] * np.exp(self.log_factors[1] * a[..., 1]),
            "extension": base["extension"] + self.extension_range * a[..., 2],
        }
        return {**base, **{k: np.repeat(v, 2, -1) for k, v in per_leg.items()}}

    def __call__(self, view: ControllerView, action: np.ndarray) -> np.ndarray:
        return self.law(view, self.gains(action))
