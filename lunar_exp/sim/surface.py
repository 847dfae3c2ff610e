"""The lunar surface as numbers: slope rotation, protrusion caps and regolith contact laws.

Pure numpy, no simulator: the task's geometry, the episode sampler and the arena all read
these, and the analytic height function is the same surface the arena's geoms form.
"""
from __future__ import annotations

import math

import numpy as np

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


def on_pad(kpa_per_unit, foot_radius: float) -> np.ndarray:
    """A soil law in kPa (per m, per m/s, ...) acting on the pad area A = pi r^2, in N (per m,
    per m/s, ...)."""
    return np.asarray(kpa_per_unit) * 1e3 * math.pi * foot_radius**2


def soil_stiffness(stiffness_modulus_kpa_per_m, foot_radius: float) -> np.ndarray:
    """Foot-soil contact stiffness (N/m) from the equivalent stiffness modulus (kPa/m):
    pressure p = k_eq z on the pad area A gives force k_eq A z."""
    return on_pad(stiffness_modulus_kpa_per_m, foot_radius)


def terrain_height(points_slope: np.ndarray, rocks: np.ndarray) -> np.ndarray:
    """Surface height above the slope plane under points given in the slope frame.

    points_slope: (..., P, 2 or 3) xy in the slope frame; rocks: (..., K, 4) rows
    (x, y, z_center, radius) in the slope frame (buried rocks have z_center << 0).
    Returns (..., P): max(0, highest sphere cap above each point); 0 with no rocks (K = 0)."""
    if rocks.shape[-2] == 0:
        return np.zeros(points_slope.shape[:-1])
    d2 = ((points_slope[..., :, None, :2] - rocks[..., None, :, :2]) ** 2).sum(-1)  # (..., P, K)
    r2 = rocks[..., None, :, 3] ** 2
    cap = np.where(d2 < r2, rocks[..., None, :, 2] + np.sqrt(np.maximum(r2 - d2, 0.0)), 0.0)
    return np.maximum(cap.max(-1), 0.0)
