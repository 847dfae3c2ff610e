"""Named views of MuJoCo sensordata recorded at every physics substep of a control step.

Both steppers hand the task an array (B, S, nsensordata): S substeps, sensordata[:, j] measured
at the state before substep j (MuJoCo computes sensors inside mj_step before integrating)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lunar_exp.sim import names as N
from lunar_exp.sim.sensors import SensorLayout


@dataclass
class Signals:
    """What one control step measured, batched (B = envs, S = physics substeps)."""
    lin_acc: np.ndarray        # (B, S, 3) body acceleration, world, gravity removed, m/s^2
    ang_acc: np.ndarray        # (B, S, 3) alpha of the body, world, rad/s^2
    foot_force: np.ndarray     # (B, S, 4) foot normal force, N
    torque: np.ndarray         # (B, S, 12) applied joint torques, N m
    torso_touch: np.ndarray    # (B, S) body-terrain normal force, N
    pos: np.ndarray            # (B, 3) last substep, world
    quat: np.ndarray           # (B, 4)
    lin_vel: np.ndarray        # (B, 3) world
    ang_vel: np.ndarray        # (B, 3) body frame
    joint_pos: np.ndarray      # (B, 12)
    joint_vel: np.ndarray      # (B, 12)
    foot_pos: np.ndarray       # (B, 4, 3) world
    finite: np.ndarray         # (B,) every sensor reading finite


# Sensor groups read every step (tuples: the layout caches their indices).
_FOOT_TOUCH = tuple(N.s_foot_touch(l) for l in N.LEGS)
_TORQUE = tuple(N.s_torque(j) for j in N.JOINTS)
_JOINT_POS = tuple(N.s_jointpos(j) for j in N.JOINTS)
_JOINT_VEL = tuple(N.s_jointvel(j) for j in N.JOINTS)
_FOOT_POS = tuple(N.s_foot_pos(l) for l in N.LEGS)


def extract(layout: SensorLayout, sd: np.ndarray, gravity: float) -> Signals:
    """sd: (B, S, nsensordata)."""
    ok = np.isfinite(sd)
    finite = ok.all(axis=(1, 2))
    if not finite.all():
        sd = np.where(ok, sd, 0.0)
    last = sd[:, -1]
    g_up = np.array([0.0, 0.0, gravity])  # framelinacc reads +g at rest: remove it
    return Signals(
        lin_acc=layout.get(sd, N.S_LINACC) - g_up,
        ang_acc=layout.get(sd, N.S_ANGACC),
        foot_force=layout.stack(sd, _FOOT_TOUCH),
        torque=layout.stack(sd, _TORQUE),
        torso_touch=layout.get(sd, N.S_TORSO_TOUCH)[..., 0],
        pos=layout.get(last, N.S_POS),
        quat=layout.get(last, N.S_QUAT),
        lin_vel=layout.get(last, N.S_LINVEL),
        ang_vel=layout.get(last, N.S_ANGVEL),
        joint_pos=layout.stack(last, _JOINT_POS),
        joint_vel=layout.stack(last, _JOINT_VEL),
        foot_pos=layout.stack(last, _FOOT_POS),
        finite=finite,
    )
