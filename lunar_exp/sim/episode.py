"""One episode's physical parameters: drawn from conf/randomization, written into a MuJoCo
model, and turned into a contact-consistent initial state (`start_episode` does all three).

Everything here works on raw `mujoco.MjModel`/`MjData`, so the composer task (one env) and the
batched stepper (N models) share it line for line.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from lunar_exp.sim import robot_params as R
from lunar_exp.sim.surface import (BURIED_DEPTH, on_pad, soil_friction, soil_stiffness,
                                   terrain_height, tilt_matrix)

if TYPE_CHECKING:
    from lunar_exp.sim.model import ModelIndex

# The model's physics that the hardware's tables do not pin (docs/formulation.md, "Physics
# the tables do not pin"): drawn after the rocks, so the envelope's landings are the same
# draws whatever of them is randomized. target -> the conf key of its nominal value.
PHYSICS_KEYS = {"soil_damping_ratio": "env.soil.damping_ratio",
                "yield_pressure": "env.soil.compaction.yield_pressure",
                "soil_viscosity": "env.soil.compaction.viscosity",
                "soil_hardening": "env.soil.compaction.hardening",
                "motor_damping": "robot.motor_damping",
                "motor_armature": "robot.motor_armature",
                "ankle_stiffness": "robot.leg.ankle.stiffness",
                "interface_friction": "env.soil.interface_friction"}
PHYSICS = tuple(PHYSICS_KEYS)
# The draw order of the randomization targets: part of the seed's meaning, so fixed here.
TARGETS = ("total_mass", "inertia_scale", "com_offset", "vertical_velocity",
           "horizontal_velocity", "horizontal_direction", "slope", "slope_azimuth",
           "protrusion_count", "friction_angle", "stiffness_modulus", "initial_gap",
           "attitude_jitter", "jitter_axis", *PHYSICS)
# Drawn after the boundary redraws, where it has always been in the stream.
_DRAWN_LAST = ("jitter_axis",)
DISTRIBUTIONS = ("uniform", "integer", "fixed")
_SIZES = {"com_offset": 2}     # targets drawn as vectors (x and y); the others are scalars


def _draw(spec, rng: np.random.RandomState, size=None):
    kind = spec["distribution"]
    if kind == "fixed":
        v = float(spec["value"])
        return v if size is None else np.full(size, v)
    lo, hi = (float(x) for x in spec["range"])
    if kind == "uniform":
        return rng.uniform(lo, hi, size)
    if kind == "integer":
        return rng.randint(int(lo), int(hi) + 1, size)
    raise ValueError(f"unknown distribution {kind!r}; allowed: {DISTRIBUTIONS}")


def _draw_edge(spec, width: float, rng: np.random.RandomState, size=None, end=None):
    """A draw within `width` of its range from the low or the high end (equal odds; `end`
    "low" or "high": that one, from the same random stream); a fixed target keeps its value
    (e.g. a test condition's)."""
    kind = spec["distribution"]
    if kind not in ("uniform", "integer"):
        return _draw(spec, rng, size)                 # fixed (or refused there)
    lo, hi = (float(x) for x in spec["range"])
    high_end = np.asarray(rng.randint(2, size=size), bool)
    if end is not None:
        high_end = np.full_like(high_end, end == "high")
    if kind == "uniform":
        offset = rng.uniform(0.0, width * (hi - lo), size)
        v = np.where(high_end, hi - offset, lo + offset)
        return float(v) if size is None else v
    k = max(1, round(width * (hi - lo + 1)))          # the k lowest or the k highest values
    offset = rng.randint(0, k, size)
    v = np.where(high_end, int(hi) - offset, int(lo) + offset)
    return int(v) if size is None else v


def training_boundary(cfg, purpose: str):
    """The boundary episodes of cfg.train_boundary (plain dict) for a training stream, else
    None: evaluations (purposes eval, tune) always draw the envelope itself."""
    b = cfg.get("train_boundary")
    if purpose != "train" or b is None or not b.share:
        return None
    ends = {**{n: "low" for n in b.get("low") or []}, **{n: "high" for n in b.get("high") or []}}
    return {"share": float(b.share), "width": float(b.width), "targets": list(b.targets),
            "ends": ends}


@dataclass
class Episode:
    """Physical parameters of one episode (SI units, angles in degrees)."""
    total_mass: float
    inertia_scale: float
    com_offset: np.ndarray          # (2,) m
    vertical_velocity: float
    horizontal_velocity: float
    horizontal_direction: float
    slope: float
    slope_azimuth: float
    protrusion_count: int
    friction_angle: float
    stiffness_modulus: float
    initial_gap: float
    attitude_jitter: float
    jitter_axis: float              # deg, direction of the attitude jitter's tilt axis
    rocks: np.ndarray               # (max_count, 4) slope frame (x, y, z_center, radius)
    soil_damping_ratio: float       # the contact's (env.soil.damping_ratio)
    yield_pressure: float           # kPa, where the regolith compacts (env.soil.compaction)
    soil_viscosity: float           # kPa s/m, its rate dependence
    soil_hardening: float           # kPa/m, the yield's growth with sinkage
    motor_damping: float            # N m s/rad on each motor coordinate (robot.motor_damping)
    motor_armature: float           # kg m^2, reflected rotor inertia (robot.motor_armature)
    ankle_stiffness: float          # N m/rad, the passive ankle's (robot.leg.ankle.stiffness)
    interface_friction: float       # the pad-soil friction angle over the soil's internal one

    @property
    def tilt(self) -> np.ndarray:
        return tilt_matrix(self.slope, self.slope_azimuth)


def sample_episode(rand_cfg, env_cfg, rng: np.random.RandomState, boundary=None) -> Episode:
    """Draw every randomization target once (fixed order), then the protrusion layout, then
    the physics (`PHYSICS`). With `boundary` (training_boundary), a share of the episodes then
    redraws its targets near an end of their ranges: near a vertex of the envelope, where its
    hardest landings are (ADR's boundary sampling, OpenAI et al. 2019)."""
    v = {}
    for name in TARGETS:
        if name not in _DRAWN_LAST + PHYSICS:
            v[name] = _draw(rand_cfg[name], rng, size=_SIZES.get(name))
    if boundary is not None and rng.uniform() < boundary["share"]:
        for name in boundary["targets"]:
            v[name] = _draw_edge(rand_cfg[name], boundary["width"], rng, size=_SIZES.get(name),
                                 end=boundary.get("ends", {}).get(name))
    v["protrusion_count"] = int(v["protrusion_count"])
    for name in _DRAWN_LAST:
        v[name] = _draw(rand_cfg[name], rng)
    p = env_cfg.protrusions
    k = p.max_count
    # Always draw all max_count rocks so the random stream does not depend on the count.
    ang = rng.uniform(0, 2 * math.pi, k)
    rad = p.placement_radius * np.sqrt(rng.uniform(0, 1, k))
    radius = rng.uniform(*p.radius, k)
    frac = rng.uniform(*p.height_fraction, k)
    rocks = np.stack([rad * np.cos(ang), rad * np.sin(ang), (frac - 1) * radius, radius], -1)
    rocks[v["protrusion_count"]:, 2] = -BURIED_DEPTH
    for name in PHYSICS:
        v[name] = _draw(rand_cfg[name], rng)
    return Episode(rocks=rocks, **v)


def motor_targets(joint_targets: np.ndarray, idx: ModelIndex) -> np.ndarray:
    """Joint-space targets (..., 12) -> actuator controls: the PFBM knee motor tracks the
    shank angle to the hip link, q_hip_pitch + q_knee."""
    ctrl = np.array(joint_targets, dtype=float, copy=True)
    ctrl[..., idx.knee_slots] += joint_targets[..., idx.knee_slots - 1]
    return ctrl


def contact_solref(stiffness_n_per_m, damping_ratio: float, calibration: float) -> np.ndarray:
    """MuJoCo direct solref (-K, -B) for a physical contact stiffness (N/m).

    `calibration` is the robot's measured N/m per unit of solref stiffness
    (`calibrate_contact`); B = 2 zeta sqrt(K) is a damped oscillator per unit mass."""
    k = np.asarray(stiffness_n_per_m) / calibration
    return np.stack([-k, -2.0 * damping_ratio * np.sqrt(k)], -1)


def apply_episode(model: mujoco.MjModel, idx: ModelIndex, ep: Episode, robot_cfg,
                  calibration: float) -> None:
    """Write the episode's mass, inertia, terrain pose, protrusions, soil (stiffness, damping,
    compaction), drive train and ankles into `model`."""
    m_body = R.body_mass(robot_cfg, ep.total_mass)
    if m_body <= 0:
        raise ValueError(f"randomization.total_mass drew {ep.total_mass} kg, below the legs' mass")
    model.body_mass[idx.torso] = m_body
    model.body_inertia[idx.torso] = R.box_inertia(m_body, robot_cfg.body.size) * ep.inertia_scale
    model.body_ipos[idx.torso, :2] = ep.com_offset
    # The compiler marks a body whose inertial frame is its own frame (the torso's, offset 0)
    # as sameframe, and MuJoCo then never reads body_ipos: the offset needs the transform.
    model.body_sameframe[idx.torso] = mujoco.mjtSameFrame.mjSAMEFRAME_NONE
    tilt = ep.tilt
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, tilt.ravel())
    model.body_quat[idx.terrain_body] = quat
    for gid, rock in zip(idx.rocks, ep.rocks):
        model.geom_pos[gid] = rock[:3]
        model.geom_size[gid, 0] = rock[3]
        model.geom_rbound[gid] = rock[3]
        model.geom_aabb[gid, 3:] = rock[3]
    # the pad slides on the soil at its interface friction angle, a fraction of the soil's own
    # (docs/formulation.md, "Regolith contact")
    model.geom_friction[idx.terrain, 0] = soil_friction(ep.friction_angle * ep.interface_friction)
    r = robot_cfg.leg.foot_radius
    k = soil_stiffness(ep.stiffness_modulus, r)
    model.geom_solref[idx.terrain] = contact_solref(k, ep.soil_damping_ratio, calibration)
    model.dof_frictionloss[idx.sinkage_dof] = on_pad(ep.yield_pressure, r)
    model.dof_damping[idx.sinkage_dof] = on_pad(ep.soil_viscosity, r)
    model.jnt_stiffness[idx.sinkage_joints] = on_pad(ep.soil_hardening, r)
    # the drive train on the three motor coordinates: the hip joints and the knee's PFBM tendon
    model.dof_damping[idx.motor_dofs] = ep.motor_damping
    model.dof_armature[idx.motor_dofs] = ep.motor_armature
    model.tendon_damping[idx.knee_drives] = ep.motor_damping
    model.tendon_armature[idx.knee_drives] = ep.motor_armature
    model.jnt_stiffness[idx.ankles] = ep.ankle_stiffness


def start_episode(model: mujoco.MjModel, data: mujoco.MjData, idx: ModelIndex, calibration: float,
                  rand, env_cfg, robot_cfg, rng: np.random.RandomState,
                  boundary=None) -> Episode:
    """The one episode start of every stepper: draw the episode from `rng` (and `boundary`:
    training_boundary), write it into `model`, and put `data` in its contact-consistent
    initial state (after mj_forward). The stepper then hands data.sensordata to
    LandingLogic.reset."""
    ep = sample_episode(rand, env_cfg, rng, boundary)
    apply_episode(model, idx, ep, robot_cfg, calibration)
    place_robot(model, data, idx, ep, robot_cfg)
    return ep


def _rot_about(axis_xy_deg: float, angle_deg: float) -> np.ndarray:
    a = math.radians(axis_xy_deg)
    axis = np.array([math.cos(a), math.sin(a), 0.0])
    q = np.empty(4)
    mujoco.mju_axisAngle2Quat(q, axis, math.radians(angle_deg))
    m = np.empty(9)
    mujoco.mju_quat2Mat(m, q)
    return m.reshape(3, 3)


def release(ep: Episode, gravity: float) -> tuple[float, float]:
    """(gap, downward speed) at release such that the body reaches the terrain at the episode's
    vertical landing speed: the paper's landing velocities are touchdown velocities. Falling
    the gap (gap / cos(slope) vertically) adds v^2 = 2 g h, so the speed at release is
    sqrt(v^2 - 2 g h); a gap higher than a release from rest allows is lowered to that height
    (0.028 m at 0.3 m/s), so that the touchdown speed is exact."""
    cos = math.cos(math.radians(ep.slope))
    gap = min(ep.initial_gap, ep.vertical_velocity**2 * cos / (2.0 * gravity))
    return gap, math.sqrt(max(ep.vertical_velocity**2 - 2.0 * gravity * gap / cos, 0.0))


# The legs' PD, spring and ankles settle in flight: at least FLIGHT_SETTLE_S, then on until the
# joints are still (FLIGHT_STILL rad/s), at most FLIGHT_SETTLE_MAX_S. A spring preloaded at
# the nominal posture on a heavy drive train rings for over a second; placed mid-swing, the
# legs moved on in the fall and a 0.3 m/s landing touched down at 0.36 m/s.
FLIGHT_SETTLE_S = 0.4
FLIGHT_SETTLE_MAX_S = 3.0
FLIGHT_STILL = 1e-4


def flight_posture(model: mujoco.MjModel, data: mujoco.MjData, idx: ModelIndex,
                   q_nominal: np.ndarray) -> np.ndarray:
    """qpos of the legs as they hang in free fall with the PD holding the nominal targets: the
    knee spring and the ankles pull them off the nominal angles, so the robot is placed in
    this posture (else the feet would drop some centimetres during the fall and touch down
    early and slowly). In free fall gravity acts on nothing relative to the body, so this is
    the posture at rest without gravity or contact. The regolith's sinkage slides stay at
    zero: with no soil under the pad there is nothing to compact (a pad that has spun off its
    ankle on a slide's compliant dry friction would land already sunk). Leaves `data` to be
    reset."""
    gravity, flags = model.opt.gravity.copy(), model.opt.disableflags
    model.opt.gravity[:] = 0.0
    model.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_CONTACT
    try:
        mujoco.mj_resetData(model, data)
        data.qpos[idx.joint_qpos] = q_nominal
        data.ctrl[idx.actuators] = motor_targets(q_nominal, idx)

        def step():
            mujoco.mj_step(model, data)
            data.qpos[idx.sinkage_qpos] = 0.0
            data.qvel[idx.sinkage_dof] = 0.0
        for _ in range(int(FLIGHT_SETTLE_S / model.opt.timestep)):
            step()
        legs = np.ones(model.nv, bool)
        legs[idx.free_dof:idx.free_dof + 6] = False      # the body drifts freely: not the legs
        for _ in range(int((FLIGHT_SETTLE_MAX_S - FLIGHT_SETTLE_S) / model.opt.timestep)):
            if np.abs(data.qvel[legs]).max() < FLIGHT_STILL:
                break
            step()
        return data.qpos.copy()
    finally:
        model.opt.gravity[:] = gravity
        model.opt.disableflags = flags


def place_robot(model: mujoco.MjModel, data: mujoco.MjData, idx: ModelIndex, ep: Episode,
                robot_cfg) -> None:
    """Contact-consistent initial state: the legs as the PD holds the nominal targets in free
    fall (flight_posture), body parallel to the slope (plus the jitter), the lowest pad point
    the release gap above the local terrain (protrusions included), the release speed that
    lands at the episode's velocity (`release`), nothing interpenetrating. Ends with
    mj_forward."""
    tilt = ep.tilt
    rot = tilt @ _rot_about(ep.jitter_axis, ep.attitude_jitter)
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    q_nom = R.nominal_posture(robot_cfg)
    f = idx.free_qpos
    legs = flight_posture(model, data, idx, q_nom)
    mujoco.mj_resetData(model, data)
    data.qpos[:] = legs
    data.qpos[f:f + 3] = tilt @ np.array([0.0, 0.0, 2.0])
    data.qpos[f + 3:f + 7] = quat
    r_pad, t_pad = robot_cfg.leg.foot_radius, robot_cfg.leg.foot_thickness / 2
    target_gap, speed = release(ep, -model.opt.gravity[2])
    for _ in range(3):  # one pass is exact on a plane; repeat in case a rock lies under a foot
        mujoco.mj_kinematics(model, data)
        soles = data.site_xpos[idx.foot_sites] @ tilt  # world -> slope frame
        # The pad's lowest point below the sole's centre, with a = cos(angle between the pad's
        # axis and the slope normal): a flat sole's rim r sqrt(1 - a^2) lower; an ellipsoid
        # (semi-axes r, r, t about its centre t above the sole) sqrt(r^2 (1 - a^2) + t^2 a^2)
        # below its centre.
        axis_n = data.site_xmat[idx.foot_sites].reshape(-1, 3, 3)[:, :, 2] @ tilt[:, 2]
        sin2 = np.clip(1.0 - axis_n**2, 0.0, 1.0)
        if robot_cfg.leg.foot_shape == "ellipsoid":
            below = np.sqrt(r_pad**2 * sin2 + t_pad**2 * axis_n**2) - t_pad * axis_n
        else:
            below = r_pad * np.sqrt(sin2)
        gap = (soles[:, 2] - below - terrain_height(soles, ep.rocks)).min()
        data.qpos[f:f + 3] += tilt[:, 2] * (target_gap - gap)
        if abs(target_gap - gap) < 1e-9:
            break
    d = math.radians(ep.horizontal_direction)
    data.qvel[idx.free_dof:idx.free_dof + 3] = (ep.horizontal_velocity * math.cos(d),
                                                ep.horizontal_velocity * math.sin(d),
                                                -speed)
    data.ctrl[idx.actuators] = motor_targets(q_nom, idx)
    # A rock under a pad's rim (the height above is taken under its centre) can still
    # interpenetrate: lift along the normal by the deepest penetration until none is left.
    terrain = set(idx.terrain.tolist())
    for _ in range(4):
        mujoco.mj_forward(model, data)
        depth = max([-data.contact.dist[c] for c in range(data.ncon)
                     if {data.contact.geom1[c], data.contact.geom2[c]} & terrain], default=0.0)
        if depth <= 1e-9:
            return
        data.qpos[f:f + 3] += tilt[:, 2] * (depth + max(target_gap, 1e-6))
    raise RuntimeError("initial state interpenetrates the terrain; raise initial_gap")
