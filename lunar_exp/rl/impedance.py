"""The classical baseline: per-leg joint impedance with a leg extension and attitude leveling
along each leg's vertical, computed from the policy's own observation (docs/formulation.md,
"Classical baseline").

The PD of the paper acts on every joint as tau = Kp (q* - q) - Kd qdot. With the residual
target q* = q_nom + Delta this controller shapes it into the impedance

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
knee pitch) at the nominal posture, J+ its pseudo-inverse: e (m) lengthens every leg along
the body's vertical; u_att (m) levels the body once a foot touches, from roll phi and pitch
theta and their rates (corner height error y phi - x theta):

    u_att,i = -k_att (y_i phi - x_i theta) - d_att (y_i omega_x - x_i omega_y).

Hip roll keeps the PD (landings barely turn it). The target saturates at the residual
authority (task.action.scale_deg), as any policy's.
"""
from __future__ import annotations

import math

import mujoco
import numpy as np
import torch
from tensordict.nn import TensorDictModule

from lunar_exp.rl.models import OBS_KEY
from lunar_exp.sim import names as N
from lunar_exp.task import observations as O

GAINS = ("stiffness_scale", "damping_scale", "extension", "retraction", "retraction_start",
         "attitude_gain", "attitude_rate_gain")
# What a policy's action sets per leg under task.action.space=gains (GainModulation).
LEG_GAINS = ("stiffness", "damping", "extension")


def leg_jacobian(cfg) -> tuple[np.ndarray, np.ndarray]:
    """-> (J (4, 2), hips (4, 2)): d(foot height in the body frame)/d(hip pitch, knee pitch)
    at the nominal posture, by central differences on the compiled robot, and each hip's
    (x, y) in the body frame."""
    from lunar_exp.sim.model import build_model
    from lunar_exp.sim.robot_params import nominal_posture

    c = build_model(cfg)
    model, idx = c.model, c.index
    data = mujoco.MjData(model)
    q_nom = nominal_posture(cfg.robot)

    def feet(q):
        data.qpos[:] = model.qpos0
        data.qpos[idx.joint_qpos] = q
        mujoco.mj_kinematics(model, data)
        rot = data.xmat[idx.torso].reshape(3, 3)
        return (data.site_xpos[idx.foot_sites] - data.xpos[idx.torso]) @ rot

    h = 1e-4
    jac = np.zeros((len(N.LEGS), 2))
    for leg in range(len(N.LEGS)):
        for col, kind in enumerate(("hip_pitch", "knee_pitch")):
            k = N.JOINTS.index(f"{N.LEGS[leg]}_{kind}")
            dq = np.zeros(N.N_JOINTS)
            dq[k] = h
            jac[leg, col] = (feet(q_nom + dq)[leg, 2] - feet(q_nom - dq)[leg, 2]) / (2 * h)
    # The hips sit at the body's bottom corners (robot.leg.hip_inset in from them).
    lx, ly = (0.5 * s - cfg.robot.leg.hip_inset for s in cfg.robot.body.size[:2])
    hips = np.array([[sx * lx, sy * ly] for sx, sy in (N.LEG_SIGNS[leg] for leg in N.LEGS)])
    return jac, hips


def corner_height_error(o: dict, hips: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Split observation `o`, hips (4, 2) -> how far each body corner sits too high relative to
    the support frame, y phi - x theta (m), and its rate, y omega_x - x omega_y (m/s): (..., 4)."""
    roll, pitch = o["roll_pitch"][..., 0:1], o["roll_pitch"][..., 1:2]
    wx, wy = o["ang_vel"][..., 0:1], o["ang_vel"][..., 1:2]
    x, y = hips[:, 0], hips[:, 1]
    return y * roll - x * pitch, y * wx - x * wy


class ImpedancePolicy(TensorDictModule):
    """observation -> action of the impedance law above; `gains` maps GAINS to numbers."""

    def __init__(self, cfg, gains):
        self.set_gains(gains)
        jac, hips = leg_jacobian(cfg)
        # Joint change per metre of leg extension (the foot lowered along the body's z).
        ext = -jac / (jac ** 2).sum(-1, keepdims=True)              # (4, 2)
        pitch = [N.JOINTS.index(f"{leg}_{k}") for leg in N.LEGS for k in ("hip_pitch", "knee_pitch")]
        self.pitch = torch.tensor(pitch)
        self.ext = torch.tensor(ext.reshape(-1), dtype=torch.float32)    # (8,) per pitch slot
        self.hips = torch.tensor(hips, dtype=torch.float32)              # (4, 2) x, y
        pd = cfg.robot.pd
        self.kd_over_kp = float(pd.kd) / float(pd.kp)
        self.authority = math.radians(float(cfg.task.action.scale_deg))
        super().__init__(self.act, in_keys=[OBS_KEY], out_keys=["action"])

    def set_gains(self, gains) -> None:
        """New gains for the same robot (a tuning search re-uses the kinematics). A gain is a
        number, or a (B,) sequence that gives env b of a batch of B its own value (a search
        scoring B candidates at once)."""
        missing = [g for g in GAINS if g not in gains]
        if missing:
            raise ValueError(f"controller: missing gains {missing}; expected {list(GAINS)}")

        def value(v):
            if np.ndim(v) == 0:
                return float(v)
            return torch.as_tensor(np.asarray(v, dtype=np.float32)).reshape(-1, 1)
        self.gains = {g: value(gains[g]) for g in GAINS}

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        return self.law(obs, self.gains)

    def law(self, obs: torch.Tensor, g: dict) -> torch.Tensor:
        """The action of gains `g` (GAINS -> a number, a (B, 1) tensor: one per env, or for
        stiffness_scale, damping_scale and extension a (B, 8) tensor: one per leg, each value
        twice, for the leg's hip and knee pitch slots)."""
        o = O.split(obs)
        dev = o["joint_pos"][..., self.pitch]                            # (..., 8)
        qd = o["joint_vel"][..., self.pitch]
        clearance = o["clearance"]                                    # (..., 1)
        retract = g["retraction"] * (g["retraction_start"] - clearance).clamp(min=0.0)
        offset = self.ext * (g["extension"] - retract)
        delta = offset + (1 - g["stiffness_scale"]) * (dev - offset) \
            + (1 - g["damping_scale"]) * self.kd_over_kp * qd
        corner, corner_rate = corner_height_error(o, self.hips)
        u = -g["attitude_gain"] * corner - g["attitude_rate_gain"] * corner_rate   # (..., 4) m
        touched = o["foot_contact"].amax(-1, keepdim=True)           # level once a foot is down
        delta = delta + (touched * u).repeat_interleave(2, -1) * self.ext
        action = torch.zeros(*obs.shape[:-1], N.N_JOINTS, dtype=obs.dtype)
        action[..., self.pitch] = delta / self.authority
        return action.clamp(-1.0, 1.0)


class GainModulation:
    """task.action.space=gains: the policy's action a in [-1, 1]^12 modulates the classical
    law's gains every control step, per leg (leg-major, LEG_GAINS within a leg):

        rho_i = rho * f_rho ** a_i,rho     eta_i = eta * f_eta ** a_i,eta     e_i = e + r_e a_i,e

    (f_rho, f_eta, r_e: task.action.gains; rho, eta, e and the other gains: conf/controller).
    a = 0 is the controller; the applied joint action is the law's, saturated as any policy's."""

    def __init__(self, cfg):
        self.law = ImpedancePolicy(cfg, cfg.controller)
        r = cfg.task.action.gains
        self.log_factors = torch.tensor([math.log(float(r.stiffness_factor)),
                                         math.log(float(r.damping_factor))])
        self.extension_range = float(r.extension_range)

    def gains(self, action: torch.Tensor) -> dict:
        """action (B, 12) -> the law's gains: per leg (B, 8) for LEG_GAINS, the rest as tuned."""
        a = action.clamp(-1.0, 1.0).reshape(*action.shape[:-1], len(N.LEGS), len(LEG_GAINS))
        base = self.law.gains
        per_leg = {
            "stiffness_scale": base["stiffness_scale"] * torch.exp(self.log_factors[0] * a[..., 0]),
            "damping_scale": base["damping_scale"] * torch.exp(self.log_factors[1] * a[..., 1]),
            "extension": base["extension"] + self.extension_range * a[..., 2],
        }
        return {**base, **{k: v.repeat_interleave(2, -1) for k, v in per_leg.items()}}

    def __call__(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        return self.law.law(obs, self.gains(action))
