"""Offscreen pictures of a recorded episode: its physics states on the episode's own model
(slope and rocks as drawn), seen from beside the slope by a camera that follows the body.

Not mujoco.Renderer: that takes its GL backend from MUJOCO_GL once, when mujoco is first
imported, and lunar_exp sets MUJOCO_GL=disable before that (lunar_exp/__init__.py); this one
makes the context of the backend chosen when a picture is asked for (video/gl.py)."""
from __future__ import annotations

import copy
import math

import mujoco
import numpy as np

from lunar_exp.sim.model import ModelIndex
from lunar_exp.video import gl

GRID_RGBA = (0.3, 0.29, 0.28, 1.0)
ROCK_RGBA = (0.3, 0.27, 0.24, 1.0)     # darker than the regolith: the protrusions stand out
GRID_LIFT = 0.003            # m above the plane: the lines must not z-fight with it
GRID_LINE_PX = 1.5


class SceneRenderer:
    """Pictures (H, W, 3) uint8 of a Recording's physics substeps."""

    def __init__(self, rec, width: int, height: int, video_cfg, backend: str):
        if rec.qpos is None or rec.model is None:
            raise ValueError("the recording has no physics states (analysis.record_episode "
                             "keeps them)")
        self.rec, self.width, self.height = rec, width, height
        model = copy.deepcopy(rec.model)
        model.vis.global_.offwidth, model.vis.global_.offheight = width, height
        model.vis.quality.shadowsize = int(video_cfg.shadow_size)
        model.vis.quality.offsamples = int(video_cfg.multisamples)
        model.vis.map.znear = 0.01           # of the model's extent: no z-fighting far off
        model.geom_rgba[ModelIndex(model).rocks] = ROCK_RGBA
        self.model, self.data = model, mujoco.MjData(model)
        self._gl = gl.context(backend, width, height)
        self._gl.make_current()
        self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        self._grid = grid_segments(rec.episode.tilt, video_cfg.grid.spacing,
                                   video_cfg.grid.half_size)
        self.scene = mujoco.MjvScene(model, maxgeom=model.ngeom + len(self._grid) + 64)
        self.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = int(video_cfg.shadow_size > 0)
        self.option = mujoco.MjvOption()
        cam = self.camera = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.distance = video_cfg.camera.distance
        cam.elevation = video_cfg.camera.elevation
        # Looking along the slope's contour line: downhill runs to the right of the picture.
        cam.azimuth = rec.episode.slope_azimuth + 90.0
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._pixels = np.empty((height, width, 3), np.uint8)

    def render(self, substep: int) -> np.ndarray:
        d = self.data
        d.qpos[:] = self.rec.qpos[substep]
        mujoco.mj_kinematics(self.model, d)
        mujoco.mj_camlight(self.model, d)
        self.camera.lookat[:] = d.xpos[self.rec.torso]
        self._gl.make_current()
        mujoco.mjv_updateScene(self.model, d, self.option, None, self.camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self.scene)
        self._add_grid()
        mujoco.mjr_render(self._rect, self.scene, self._mjr)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._mjr)
        return np.flipud(self._pixels).copy()

    def _add_grid(self):
        s = self.scene
        for a, b in self._grid:
            if s.ngeom >= s.maxgeom:
                break
            g = s.geoms[s.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_LINE, np.zeros(3), np.zeros(3),
                                np.eye(3).ravel(), np.array(GRID_RGBA, np.float32))
            mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_LINE, GRID_LINE_PX, a, b)
            s.ngeom += 1

    def close(self):
        if self._mjr is not None:
            self._gl.make_current()
            self._mjr.free()
            self._gl.free()
            self._mjr = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def grid_segments(tilt: np.ndarray, spacing: float, half_size: float) -> list[tuple]:
    """Line segments (world frame) of a square grid on the slope plane through the origin,
    lifted GRID_LIFT along its normal: the slope's tilt reads off the lines."""
    n = int(math.floor(half_size / spacing))
    ticks = np.arange(-n, n + 1) * spacing
    lift = tilt @ np.array([0.0, 0.0, GRID_LIFT])
    out = []
    for t in ticks:
        for a, b in (((t, -half_size), (t, half_size)), ((-half_size, t), (half_size, t))):
            out.append((tilt @ np.array([*a, 0.0]) + lift, tilt @ np.array([*b, 0.0]) + lift))
    return out
