"""Terrain-aware geometry (paper sections 4.1-4.3), batched over envs. docs/formulation.md."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lunar_exp.sim.surface import terrain_height


# These run on every control step for a batch of ~16 envs, where numpy's per-call cost
# dominates: hence element writes instead of stacks and a written-out cross product.

def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """(..., 4) unit quaternions (w, x, y, z) -> (..., 3, 3) rotation matrices."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    m = np.empty(q.shape[:-1] + (3, 3))
    m[..., 0, 0] = 1 - 2 * (y * y + z * z)
    m[..., 0, 1] = 2 * (x * y - w * z)
    m[..., 0, 2] = 2 * (x * z + w * y)
    m[..., 1, 0] = 2 * (x * y + w * z)
    m[..., 1, 1] = 1 - 2 * (x * x + z * z)
    m[..., 1, 2] = 2 * (y * z - w * x)
    m[..., 2, 0] = 2 * (x * z - w * y)
    m[..., 2, 1] = 2 * (y * z + w * x)
    m[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return m


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (np.cross, at a third of its cost for small batches)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.sqrt((v * v).sum(-1, keepdims=True)), 1e-12)


def support_points(foot_pos: np.ndarray, tilt: np.ndarray, rocks: np.ndarray) -> np.ndarray:
    """Terrain points under each foot, (B, 4, 3) world: each foot projected along the slope
    normal onto the surface (plane or protrusion cap)."""
    feet_s = np.einsum("bfi,bij->bfj", foot_pos, tilt)          # world -> slope frame
    h = terrain_height(feet_s, rocks)
    pts_s = np.concatenate([feet_s[..., :2], h[..., None]], -1)
    return np.einsum("bij,bfj->bfi", tilt, pts_s)               # slope -> world


def support_direction(points: np.ndarray, tilt: np.ndarray) -> np.ndarray:
    """Equivalent support direction n_s (B, 3): the unit normal of the plane spanned by the
    two diagonals of the four foot support points (legs fl, fr, rl, rr), oriented like the
    slope normal. On a plane it is the slope normal; a protrusion under one foot tilts it."""
    d1 = points[:, 3] - points[:, 0]   # fl -> rr
    d2 = points[:, 2] - points[:, 1]   # fr -> rl
    n = _unit(cross(d1, d2))
    flip = np.einsum("bi,bi->b", n, tilt[:, :, 2]) < 0
    n[flip] *= -1
    return n


def support_frame(n: np.ndarray, body_rot: np.ndarray) -> np.ndarray:
    """(B, 3, 3) columns e1, e2, n: e1 is the body's heading projected onto the support plane."""
    x = body_rot[:, :, 0]
    e1 = _unit(x - np.einsum("bi,bi->b", x, n)[:, None] * n)
    e2 = cross(n, e1)
    return np.stack([e1, e2, n], -1)


def body_corners(pos: np.ndarray, body_rot: np.ndarray, size) -> np.ndarray:
    """(B, 4, 3) world positions of the body box's bottom corners."""
    lx, ly, lz = (s / 2 for s in size)
    local = np.array([[sx * lx, sy * ly, -lz] for sx in (1, -1) for sy in (1, -1)])
    return pos[:, None] + np.einsum("bij,cj->bci", body_rot, local)


def clearance(corners: np.ndarray, points: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Minimum body-terrain clearance along n: min over bottom corners of the distance to the
    support plane (through the support points' centroid, normal n)."""
    c = points.mean(1)
    return np.einsum("bci,bi->bc", corners - c[:, None], n).min(1)


def decompose_velocity(v: np.ndarray, frame: np.ndarray):
    """World velocity (B, 3) -> normal component v_n (B,) (positive away from the terrain) and
    tangential components (B, 2) along e1, e2 of the support frame."""
    local = np.einsum("bij,bi->bj", frame, v)
    return local[:, 2], local[:, :2]


def roll_pitch(frame: np.ndarray, body_rot: np.ndarray) -> np.ndarray:
    """Body roll and pitch (rad) relative to a frame (ZYX convention), (B, 2)."""
    rel = np.einsum("bji,bjk->bik", frame, body_rot)   # frame^T R
    roll = np.arctan2(rel[:, 2, 1], rel[:, 2, 2])
    pitch = -np.arcsin(np.clip(rel[:, 2, 0], -1.0, 1.0))
    return np.stack([roll, pitch], -1)


def tilt_angle(n: np.ndarray, body_rot: np.ndarray) -> np.ndarray:
    """Angle (rad) between the body's z axis and the support direction."""
    return np.arccos(np.clip(np.einsum("bi,bi->b", body_rot[:, :, 2], n), -1.0, 1.0))


@dataclass
class Geometry:
    """The body relative to the terrain (or, for the world-frame ablation, to world z), (B, ...)."""
    rot: np.ndarray          # (B, 3, 3) body rotation, world
    n: np.ndarray            # (B, 3) support direction (world)
    frame: np.ndarray        # (B, 3, 3) support frame, columns e1, e2, n
    clearance: np.ndarray    # (B,) m, along n
    v_n: np.ndarray          # (B,) m/s, positive away from the terrain
    v_t: np.ndarray          # (B, 2) m/s, along e1, e2
    roll_pitch: np.ndarray   # (B, 2) rad, relative to the support frame
    tilt: np.ndarray         # (B,) rad, body z vs n
    points: np.ndarray       # (B, 4, 3) terrain points under the feet (world)


def _relative_to(n, rot, pos, lin_vel, points, body_size) -> Geometry:
    frame = support_frame(n, rot)
    v_n, v_t = decompose_velocity(lin_vel, frame)
    return Geometry(rot=rot, n=n, frame=frame,
                    clearance=clearance(body_corners(pos, rot, body_size), points, n),
                    v_n=v_n, v_t=v_t, roll_pitch=roll_pitch(frame, rot),
                    tilt=tilt_angle(n, rot), points=points)


def terrain_geometry(pos, quat, lin_vel, foot_pos, tilt, rocks, body_size) -> Geometry:
    """Geometry along the equivalent support direction (sections 4.1-4.3)."""
    rot = quat_to_mat(quat)
    points = support_points(foot_pos, tilt, rocks)
    return _relative_to(support_direction(points, tilt), rot, pos, lin_vel, points, body_size)


def world_geometry(terrain: Geometry, pos, lin_vel, body_size) -> Geometry:
    """The same quantities with world z as the support direction: the ablation without
    terrain awareness (clearance to the plane through the same support points)."""
    z = np.zeros_like(terrain.n)
    z[:, 2] = 1.0
    return _relative_to(z, terrain.rot, pos, lin_vel, terrain.points, body_size)
