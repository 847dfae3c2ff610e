"""The nominal posture on the regolith, measured at the contacts: effective soil stiffness of
the standing robot, slip at the foot contacts and base speed after a landing.

Slip is the velocity of the foot's material point at the contact (foot velocity plus its
angular velocity times the lever to the contact point), tangential to the surface: a rolling
foot pad moves its centre without slipping, a creeping one slides."""
from __future__ import annotations

import copy

import mujoco
import numpy as np

from lunar_exp.config import plain
from lunar_exp.sim import episode as E
from lunar_exp.sim.model import build_model, stand
from lunar_exp.sim.surface import BURIED_DEPTH, soil_stiffness


def _episode(cfg, n_rocks, **over) -> E.Episode:
    r = plain(cfg.randomization)
    values = {name: (spec["value"] if spec["distribution"] == "fixed" else
                     0.5 * sum(spec["range"])) for name, spec in r.items()}
    values.update(over)
    values["com_offset"] = np.asarray(over.get("com_offset", (0.0, 0.0)), float)
    values["jitter_axis"] = 0.0
    values["protrusion_count"] = int(values["protrusion_count"])
    return E.Episode(rocks=np.tile([0.0, 0.0, -BURIED_DEPTH, 0.1], (n_rocks, 1)), **values)


def placed(cfg, **episode):
    """A fresh compiled robot placed for the episode (randomization midpoints, overridden by
    `episode`): -> (compiled model, its MjModel copy, MjData, Episode)."""
    c = build_model(cfg)
    m = copy.deepcopy(c.model)
    d = mujoco.MjData(m)
    rob = plain(cfg.robot)
    ep = _episode(cfg, len(c.index.rocks), **episode)
    E.apply_episode(m, c.index, ep, rob, c.calibration)
    E.place_robot(m, d, c.index, ep, rob)
    return c, m, d, ep


def standing_stiffness(cfg, friction_angle: float, stiffness_modulus: float,
                       total_mass: float = 250.0, seconds: float = 6.0) -> float:
    """Effective foot-soil stiffness of the robot standing on flat ground, over the soil table's
    mapping soil_stiffness(k_eq, foot radius): mean foot load / mean sinkage, second half."""
    c, m, d, _ = placed(cfg, total_mass=total_mass, inertia_scale=1.0, vertical_velocity=0.0,
                        horizontal_velocity=0.0, slope=0.0, initial_gap=0.002,
                        attitude_jitter=0.0, friction_angle=friction_angle,
                        stiffness_modulus=stiffness_modulus, protrusion_count=0)
    load, sinkage = stand(m, d, c.index.feet, seconds)
    return float(load / sinkage / soil_stiffness(stiffness_modulus, cfg.robot.leg.foot_radius))


def landing(cfg, seconds: float = 8.0, **episode) -> dict:
    """Land the nominal posture (zero residual) on the configured slope; per control step:
    base speed (m/s) and each foot's slip speed (m/s, 0 in the air; a pad touching at several
    points: the fastest of them)."""
    c, m, d, ep = placed(cfg, **episode)
    feet = c.index.feet
    foot_body = m.geom_bodyid[feet]
    normal = ep.tilt[:, 2]
    base, slip = [], []
    vel = np.zeros(6)
    for _ in range(int(round(seconds / cfg.env.control_timestep))):
        for _ in range(c.substeps):
            mujoco.mj_step(m, d)
        mujoco.mj_forward(m, d)
        s = np.zeros(len(feet))
        for k in range(d.ncon):
            g = {d.contact.geom1[k], d.contact.geom2[k]}
            for j, f in enumerate(feet):
                if f in g:
                    # velocity of the foot's material point at the contact point (world)
                    mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, foot_body[j], vel, 0)
                    lever = d.contact.pos[k] - d.xpos[foot_body[j]]
                    v = vel[3:] + np.cross(vel[:3], lever)
                    s[j] = max(s[j], np.linalg.norm(v - (v @ normal) * normal))
        slip.append(s)
        base.append(np.linalg.norm(d.qvel[c.index.free_dof:c.index.free_dof + 3]))
    return {"dt": cfg.env.control_timestep, "base_speed": np.array(base), "slip_speed": np.array(slip)}


def standing(cfg, motion_from_s: float = 4.0, speed_from_s: float = 6.0) -> dict:
    """The env of `cfg` without a policy (zero actions: its base alone, the controller on
    task.action.base=impedance), one episode from its start to its end on the reference
    stepper: the base's net motion from `motion_from_s` to the end (mm) and its top speed from
    `speed_from_s` on (mm/s): whether the stance comes to rest and stays there."""
    from lunar_exp.envs.composer_env import make_composer_env
    from lunar_exp.sim import names as N

    env = make_composer_env(cfg, seed=0)
    ts, layout = env.reset(), env.task.compiled.layout
    pos, vel = [], []
    while not ts.last():
        ts = env.step(np.zeros(env.action_spec().shape))
        last = env.task.last_substep_sensors[-1]
        pos.append(layout.get(last, N.S_POS).copy())
        vel.append(layout.get(last, N.S_LINVEL).copy())
    dt = cfg.env.control_timestep
    pos, vel = np.array(pos), np.array(vel)
    if len(pos) * dt <= max(motion_from_s, speed_from_s):
        raise ValueError(f"the episode ended at {len(pos) * dt:.2f} s, before "
                         f"{max(motion_from_s, speed_from_s)} s")
    return {"motion_mm": float(1000 * np.linalg.norm(pos[-1] - pos[int(motion_from_s / dt) - 1])),
            "speed_mm_s": float(1000 * np.linalg.norm(vel[int(speed_from_s / dt):], axis=1).max()),
            "seconds": round(len(pos) * dt, 3)}
