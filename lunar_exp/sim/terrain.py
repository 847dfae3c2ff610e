"""Lunar terrain arena: a tilted plane, sphere-cap protrusions and regolith contact.

Slope and protrusions change per episode by editing model fields (geom pose and size), so the
MJCF is compiled once. The analytic height function `terrain_height` is the same surface the
geoms form; the task uses it for the support direction and clearance (no ray casts).
"""
from __future__ import annotations

import math

import numpy as np
from dm_control import composer

from lunar_exp.sim import names as N

BURIED_DEPTH = 10.0  # m below the surface: where unused protrusion geoms wait


def tilt_matrix(slope_deg: float, azimuth_deg: float) -> np.ndarray:
    """Rotation that tilts world z onto the slope normal, downhill towards `azimuth` (deg from
    the robot's heading, +x), with no twist about the normal."""
    th, ps = math.radians(slope_deg), math.radians(azimuth_deg)
    cz, sz = math.cos(ps), math.sin(ps)
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    ry = np.array([[math.cos(th), 0, math.sin(th)], [0, 1, 0], [-math.sin(th), 0, math.cos(th)]])
    return rz @ ry @ rz.T


def soil_friction(friction_angle_deg) -> np.ndarray:
    """Coulomb friction of regolith from its internal friction angle: mu = tan(phi)."""
    return np.tan(np.deg2rad(friction_angle_deg))


def soil_stiffness(stiffness_modulus_kpa_per_m, foot_radius: float) -> np.ndarray:
    """Foot-soil contact stiffness (N/m) from the equivalent stiffness modulus (kPa/m):
    pressure p = k_eq z on the pad area A = pi r^2 gives force k_eq A z."""
    return np.asarray(stiffness_modulus_kpa_per_m) * 1e3 * math.pi * foot_radius**2


def terrain_height(points_slope: np.ndarray, rocks: np.ndarray) -> np.ndarray:
    """Surface height above the slope plane under points given in the slope frame.

    points_slope: (..., P, 2 or 3) xy in the slope frame; rocks: (..., K, 4) rows
    (x, y, z_center, radius) in the slope frame (buried rocks have z_center << 0).
    Returns (..., P): max(0, highest sphere cap above each point)."""
    d2 = ((points_slope[..., :, None, :2] - rocks[..., None, :, :2]) ** 2).sum(-1)  # (..., P, K)
    r2 = rocks[..., None, :, 3] ** 2
    cap = np.where(d2 < r2, rocks[..., None, :, 2] + np.sqrt(np.maximum(r2 - d2, 0.0)), 0.0)
    return np.maximum(cap.max(-1), 0.0)


class LunarTerrain(composer.Arena):
    """The arena; solver options and gravity come from conf/env."""

    def _build(self, env_cfg, name="lunar_terrain"):
        super()._build(name=name)
        root = self._mjcf_root
        opt = root.option
        opt.timestep = env_cfg.physics_timestep
        opt.gravity = (0.0, 0.0, -env_cfg.gravity)
        opt.integrator = env_cfg.solver.integrator
        opt.cone = env_cfg.solver.cone
        opt.iterations = env_cfg.solver.iterations
        opt.ls_iterations = env_cfg.solver.ls_iterations
        opt.noslip_iterations = env_cfg.solver.noslip_iterations
        root.visual.headlight.ambient = (0.4, 0.4, 0.4)
        d = env_cfg.soil.impedance
        # Terrain geoms take priority in contact mixing, so their friction/solref/solimp (the
        # regolith, set per episode) define every foot contact. Constant impedance d makes the
        # contact force linear in depth (a spring), see docs/formulation.md.
        terrain = dict(contype=0, conaffinity=1, priority=1, solimp=(d, d, 0.001, 0.5, 2),
                       condim=3, group=2)
        # The terrain lives in a jointless body welded to the world: MuJoCo recomputes its pose
        # from body_quat every step (world-body geoms keep their compile-time pose), so the
        # slope is set per episode by one model field, and rocks sit in the slope frame.
        body = root.worldbody.add("body", name=N.TERRAIN_BODY)
        body.add("geom", name=N.TERRAIN_PLANE, type="plane", size=(20, 20, 0.1),
                 rgba=(0.55, 0.53, 0.5, 1), **terrain)
        for i in range(env_cfg.protrusions.max_count):
            body.add("geom", name=N.protrusion(i), type="sphere", size=(0.1,),
                     pos=(0, 0, -BURIED_DEPTH), rgba=(0.45, 0.42, 0.4, 1), **terrain)
        root.worldbody.add("light", pos=(0, 0, 6), dir=(0, 0, -1), directional=True)
