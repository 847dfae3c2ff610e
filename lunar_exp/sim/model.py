"""The one model builder: conf -> compiled MuJoCo model and what every stepper needs to drive it.

Both steppers start here: the composer task builds its entities with `build_arena` and
describes the model composer compiled with `describe`; the batched stepper compiles the same
arena itself with `build_model`. Nothing else compiles MJCF or resolves names to ids.
"""
from __future__ import annotations

import copy
import dataclasses
import functools
import json
import math
from dataclasses import dataclass

import mujoco
import numpy as np
from dm_control import mjcf
from omegaconf import OmegaConf

from lunar_exp.config import substeps
from lunar_exp.sim import names as N
from lunar_exp.sim.episode import Episode, apply_episode, place_robot
from lunar_exp.sim.robot import LunarQuadruped
from lunar_exp.sim.robot_params import nominal_posture
from lunar_exp.sim.sensors import SensorLayout
from lunar_exp.sim.surface import BURIED_DEPTH
from lunar_exp.sim.terrain import LunarTerrain


class ModelIndex:
    """Ids and addresses resolved once by name from a compiled model."""

    def __init__(self, model: mujoco.MjModel):
        prefix = self._robot_prefix(model)
        self.prefix = prefix

        def rid(kind, name):
            i = mujoco.mj_name2id(model, kind, prefix + name)
            if i < 0:
                raise KeyError(f"model has no {kind.name} named {prefix + name!r}")
            return i

        g = mujoco.mjtObj
        self.torso = rid(g.mjOBJ_BODY, N.TORSO)
        self.torso_geom = rid(g.mjOBJ_GEOM, N.TORSO_GEOM)
        free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if len(free) != 1:
            raise ValueError("the landing model needs exactly one free joint (the robot's)")
        self.free_qpos = model.jnt_qposadr[free[0]]
        self.free_dof = model.jnt_dofadr[free[0]]
        self.joint_qpos = np.array([model.jnt_qposadr[rid(g.mjOBJ_JOINT, j)] for j in N.JOINTS])
        self.joint_dof = np.array([model.jnt_dofadr[rid(g.mjOBJ_JOINT, j)] for j in N.JOINTS])
        self.actuators = np.array([rid(g.mjOBJ_ACTUATOR, N.actuator(j)) for j in N.JOINTS])
        self.feet = np.array([rid(g.mjOBJ_GEOM, N.foot_geom(leg)) for leg in N.LEGS])
        self.foot_sites = np.array([rid(g.mjOBJ_SITE, N.foot_site(leg)) for leg in N.LEGS])
        self.plane = mujoco.mj_name2id(model, g.mjOBJ_GEOM, N.TERRAIN_PLANE)
        self.terrain_body = mujoco.mj_name2id(model, g.mjOBJ_BODY, N.TERRAIN_BODY)
        rocks = []
        while (i := mujoco.mj_name2id(model, g.mjOBJ_GEOM, N.protrusion(len(rocks)))) >= 0:
            rocks.append(i)
        self.rocks = np.array(rocks, dtype=int)
        self.terrain = np.array([self.plane, *rocks], dtype=int)
        self.robot_geoms = np.array([i for i in range(model.ngeom) if model.geom_bodyid[i]
                                     not in (0, self.terrain_body)], dtype=int)
        self.springs = np.array([rid(g.mjOBJ_TENDON, N.spring(leg)) for leg in N.LEGS])
        self.knee_drives = np.array([rid(g.mjOBJ_TENDON, N.knee_drive(leg)) for leg in N.LEGS])
        self.ankles = np.array([rid(g.mjOBJ_JOINT, f"{leg}_ankle_{axis}") for leg in N.LEGS
                                for axis in ("pitch", "roll")])
        # Knee motors act on the PFBM tendon (q_hip_pitch + q_knee); others on their joint.
        self.knee_slots = np.array([k for k, j in enumerate(N.JOINTS) if j.endswith("knee_pitch")])
        # the hip motors' own dofs (the knee joint's drive train is on its tendon)
        self.motor_dofs = np.delete(self.joint_dof, self.knee_slots)
        # The regolith's sinkage slides under the pads: none where the soil does not compact.
        sink = [mujoco.mj_name2id(model, g.mjOBJ_JOINT, prefix + N.sinkage_joint(leg))
                for leg in N.LEGS]
        self.sinkage_joints = np.array([j for j in sink if j >= 0], dtype=int)
        self.sinkage_qpos = np.array([model.jnt_qposadr[j] for j in sink if j >= 0], dtype=int)
        self.sinkage_dof = np.array([model.jnt_dofadr[j] for j in sink if j >= 0], dtype=int)

    @staticmethod
    def _robot_prefix(model) -> str:
        for b in range(model.nbody):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b) or ""
            if name == N.TORSO or name.endswith("/" + N.TORSO):
                return name[: -len(N.TORSO)]
        raise KeyError(f"no body named {N.TORSO!r} in the model")


@dataclass(frozen=True)
class CompiledModel:
    """A compiled landing model and its fixed facts; every stepper's models are copies of
    `model` (per-episode edits touch only mass, terrain pose, rocks and soil fields)."""
    model: mujoco.MjModel
    index: ModelIndex
    layout: SensorLayout
    calibration: float          # N/m of foot-soil stiffness per unit of direct solref stiffness
    substeps: int               # physics steps per control step
    legs: "LegGeometry"         # the classical controller's kinematics (lunar_exp.task.control)


@dataclass(frozen=True)
class LegGeometry:
    """What the classical controller needs of the robot's legs at the nominal posture."""
    jacobian: np.ndarray        # (4, 2) d(foot height in the body frame)/d(hip pitch, knee pitch)
    hips: np.ndarray            # (4, 2) each hip's (x, y) in the body frame, m


def leg_geometry(model: mujoco.MjModel, index: ModelIndex, robot_cfg) -> LegGeometry:
    """The Jacobian by central differences on this compiled model (kinematics only: the episode
    edits of a copy change no joint or body placement) and the hips' positions."""
    data = mujoco.MjData(model)
    q_nom = nominal_posture(robot_cfg)

    def feet(q):
        data.qpos[:] = model.qpos0
        data.qpos[index.joint_qpos] = q
        mujoco.mj_kinematics(model, data)
        rot = data.xmat[index.torso].reshape(3, 3)
        return (data.site_xpos[index.foot_sites] - data.xpos[index.torso]) @ rot

    h = 1e-4
    jac = np.zeros((len(N.LEGS), 2))
    for leg in range(len(N.LEGS)):
        for col, kind in enumerate(("hip_pitch", "knee_pitch")):
            dq = np.zeros(N.N_JOINTS)
            dq[N.JOINTS.index(f"{N.LEGS[leg]}_{kind}")] = h
            jac[leg, col] = (feet(q_nom + dq)[leg, 2] - feet(q_nom - dq)[leg, 2]) / (2 * h)
    # The hips sit at the body's bottom corners (robot.leg.hip_inset in from them).
    lx, ly = (0.5 * s - robot_cfg.leg.hip_inset for s in robot_cfg.body.size[:2])
    hips = np.array([[sx * lx, sy * ly] for sx, sy in (N.LEG_SIGNS[leg] for leg in N.LEGS)])
    return LegGeometry(jacobian=jac, hips=hips)


def build_arena(cfg) -> LunarTerrain:
    """The arena (conf/env) with the robot (conf/robot) attached by a free joint."""
    arena = LunarTerrain(cfg.env)
    c = cfg.env.soil.compaction
    arena.add_free_entity(LunarQuadruped(cfg.robot, c.max_sinkage if c.enabled else None,
                                         cfg.env.physics_timestep))
    return arena


def describe(model: mujoco.MjModel, cfg) -> CompiledModel:
    """Name index, sensor layout, contact calibration and substeps of a compiled model."""
    index = ModelIndex(model)
    return CompiledModel(model=model, index=index,
                         layout=SensorLayout.from_model(model, index.prefix),
                         calibration=calibrate_contact(model, cfg.robot),
                         substeps=substeps(cfg.env),
                         legs=leg_geometry(model, index, cfg.robot))


def build_model(cfg) -> CompiledModel:
    """Compile the arena exactly as composer does (mjcf.Physics.from_mjcf_model) and describe
    it; the returned model is a standalone copy (no composer, no Physics kept alive), the
    caller's own. It depends on conf/env and conf/robot only: one compile and contact
    calibration (~1 s) per process serves every env, evaluation and video of that config."""
    key = json.dumps({k: OmegaConf.to_container(OmegaConf.create(cfg[k]), resolve=True)
                      for k in ("env", "robot")},
                     sort_keys=True)
    compiled = _compiled(key)
    return dataclasses.replace(compiled, model=copy.deepcopy(compiled.model))


@functools.lru_cache(maxsize=8)
def _compiled(key: str) -> CompiledModel:
    cfg = OmegaConf.create(json.loads(key))
    physics = mjcf.Physics.from_mjcf_model(build_arena(cfg).mjcf_model)
    model = copy.deepcopy(physics.model.ptr)
    del physics
    return describe(model, cfg)


def calibrate_contact(model: mujoco.MjModel, robot_cfg, seconds: float = 6.0,
                      reference_stiffness: float = 2000.0) -> float:
    """N/m of foot-soil stiffness per unit of MuJoCo's direct solref stiffness, measured on this
    robot: stand it on flat ground with a reference solref and divide the mean foot load by the
    mean foot sinkage. MuJoCo scales direct solref by each contact's compile-time effective
    mass, so the factor is a property of the compiled robot, not of a test block. With the
    elliptic cone it holds at every friction coefficient; the pyramidal cone's normal stiffness
    grows as friction falls (tests/test_stance.py)."""
    model = copy.deepcopy(model)
    data = mujoco.MjData(model)
    idx = ModelIndex(model)
    ep = Episode(total_mass=robot_cfg.total_mass, inertia_scale=1.0, com_offset=np.zeros(2),
                 vertical_velocity=0.0, horizontal_velocity=0.0, horizontal_direction=0.0,
                 slope=0.0, slope_azimuth=0.0, protrusion_count=0, friction_angle=45.0,
                 stiffness_modulus=1.0, initial_gap=0.005, attitude_jitter=0.0, jitter_axis=0.0,
                 rocks=np.tile([0.0, 0.0, -BURIED_DEPTH, 0.1], (len(idx.rocks), 1)),
                 # the elastic contact alone: a soil that never yields (the slides stay at 0)
                 soil_damping_ratio=1.0, yield_pressure=1e6, soil_viscosity=0.0,
                 soil_hardening=0.0,
                 motor_damping=robot_cfg.motor_damping, motor_armature=robot_cfg.motor_armature,
                 ankle_stiffness=robot_cfg.leg.ankle.stiffness, interface_friction=1.0)
    apply_episode(model, idx, ep, robot_cfg, calibration=1.0)
    model.geom_solref[idx.terrain] = (-reference_stiffness, -2.0 * math.sqrt(reference_stiffness))
    place_robot(model, data, idx, ep, robot_cfg)
    load, sinkage = stand(model, data, idx.feet, seconds)
    return load / (sinkage * reference_stiffness)


def stand(model: mujoco.MjModel, data: mujoco.MjData, feet, seconds: float) -> tuple[float, float]:
    """Step a placed robot for `seconds`; -> (mean normal load per foot, mean sinkage) over the
    second half (N, m). A flat pad touches at several contact points: its load is their sum,
    its sinkage their mean depth."""
    n = int(seconds / model.opt.timestep)
    feet = np.asarray(feet).tolist()
    load = np.zeros(len(feet))
    depth = [[] for _ in feet]
    f6 = np.zeros(6)
    samples = 0
    for i in range(n):
        mujoco.mj_step(model, data)
        if i < n // 2:
            continue
        samples += 1
        for c in range(data.ncon):
            for j, foot in enumerate(feet):
                if foot in (data.contact.geom1[c], data.contact.geom2[c]):
                    mujoco.mj_contactForce(model, data, c, f6)
                    load[j] += f6[0]
                    depth[j].append(-data.contact.dist[c])
    if not all(depth) or min(np.mean(d) for d in depth) <= 0:
        raise RuntimeError("the robot did not stand on its feet")
    return float(load.mean() / samples), float(np.mean([np.mean(d) for d in depth]))
