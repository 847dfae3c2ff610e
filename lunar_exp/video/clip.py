"""Recordings -> frames -> an MP4 (or GIF): one picture per policy side by side, each with its
strip, on one timeline: one frame every 1/fps s of simulated time (real time), or every physics
substep inside the slow-motion window around the first touchdown."""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from lunar_exp.analysis.phases import ang_acc, lin_acc
from lunar_exp.analysis.tables import foot_forces
from lunar_exp.task.landing import PHASES
from lunar_exp.task.terminations import CAUSES
from lunar_exp.video.scene import SceneRenderer
from lunar_exp.video.strip import Strip, StripState


@dataclass(frozen=True)
class ClipSettings:
    width: int                  # px of one policy's picture
    height: int
    strip_height: int
    fps: float
    slow_motion: bool
    slow_window: tuple          # s before, after the first touchdown
    seconds: float | None = None  # cut after this much simulated time (None: whole episodes)

    @classmethod
    def from_config(cls, video_cfg) -> "ClipSettings":
        v = video_cfg
        return cls(int(v.width), int(v.height), int(v.strip_height), float(v.fps),
                   bool(v.slow_motion), tuple(v.slow_window))

    def gif(self, gif_cfg) -> "ClipSettings":
        """The README GIF's settings: smaller, fewer frames, a cut, no slow motion."""
        scale = gif_cfg.width / self.width
        even = lambda x: int(round(x * scale / 2)) * 2              # noqa: E731
        return replace(self, width=int(gif_cfg.width), height=even(self.height),
                       strip_height=even(self.strip_height), fps=float(gif_cfg.fps),
                       slow_motion=False, seconds=float(gif_cfg.seconds))


def limits_of(cfg) -> dict:
    """The strip's limits, from conf/task: quantity -> (limit, abort)."""
    lim = cfg.task.limits
    return {q: (float(lim[q].limit), float(lim[q].abort)) for q in ("lin_acc", "ang_acc")}


def first_touchdown(rec) -> float | None:
    """Time (s) of the first substep with a foot above the contact threshold."""
    on = (foot_forces(rec) > rec.contact_threshold).any(-1)
    return float(rec.time[np.argmax(on)]) if on.any() else None


def schedule(recs, s: ClipSettings) -> tuple[np.ndarray, np.ndarray]:
    """-> (substep index per frame, slow-motion flag per frame) over the longest recording."""
    dt = recs[0].dt
    n = max(len(r.qpos) for r in recs)
    if s.seconds is not None:
        n = min(n, int(round(s.seconds / dt)))
    t = (np.arange(n) + 1) * dt
    per_frame = 1.0 / (s.fps * dt)                 # substeps per real-time frame
    k = np.arange(1, int(n / per_frame + 1e-9) + 1)
    real = np.zeros(n, bool)
    real[np.clip(np.round(k * per_frame).astype(int) - 1, 0, n - 1)] = True
    slow = np.zeros(n, bool)
    if s.slow_motion:
        for td in filter(None, (first_touchdown(r) for r in recs)):
            slow |= (t >= td - s.slow_window[0]) & (t < td + s.slow_window[1])
    idx = np.flatnonzero(real | slow)
    return idx, slow[idx]


class _Track:
    """One policy's recording as strip states, precomputed per substep."""

    def __init__(self, rec):
        self.rec = rec
        self.lin, self.ang = lin_acc(rec), ang_acc(rec)
        self.peak_lin, self.peak_ang = np.maximum.accumulate(self.lin), np.maximum.accumulate(self.ang)
        self.contacts = foot_forces(rec) > rec.contact_threshold
        self.end_cause = CAUSES[int(rec.info["cause"][-1])]

    def state(self, i: int, note: str) -> tuple[int, StripState]:
        r = self.rec
        last = len(r.qpos) - 1
        j = min(i, last)
        if i > last:
            note = f"ended: {self.end_cause.replace('_', ' ')}"
        phase = PHASES[int(r.info["phase"][j // r.substeps])]
        return j, StripState(time=float(r.time[j]), phase=phase, lin_acc=float(self.lin[j]),
                             peak_lin_acc=float(self.peak_lin[j]), ang_acc=float(self.ang[j]),
                             peak_ang_acc=float(self.peak_ang[j]),
                             contacts=self.contacts[j], note=note)


def write_clip(recs, titles, path: Path, s: ClipSettings, video_cfg, limits: dict,
               backend: str) -> dict:
    """Render `recs` (one per policy, the same episode) side by side into `path` (.mp4 or
    .gif); video_cfg: conf/video (camera, shadows, grid). -> {"frames", "seconds",
    "render_fps", "path"}."""
    import imageio.v2 as imageio

    path = Path(path)
    idx, slow = schedule(recs, s)
    slow_note = f"slow motion x{s.fps * recs[0].dt:g}"
    tracks = [_Track(r) for r in recs]
    strips = [Strip(s.width, s.strip_height, t, limits) for t in titles]
    renderers = []
    if path.suffix == ".gif":
        writer = imageio.get_writer(path, mode="I", duration=1000.0 / s.fps, loop=0)
    else:
        # macro_block_size=1: keep the exact size (validation makes it even, as H.264 needs).
        writer = imageio.get_writer(path, fps=s.fps, codec="libx264", macro_block_size=1,
                                    pixelformat="yuv420p", ffmpeg_log_level="error")
    t0 = time.perf_counter()
    try:
        renderers = [SceneRenderer(r, s.width, s.height, video_cfg, backend) for r in recs]
        for i, is_slow in zip(idx, slow):
            panels = []
            for track, strip, ren in zip(tracks, strips, renderers):
                j, state = track.state(int(i), slow_note if is_slow else "")
                panels.append(np.concatenate([ren.render(j), strip.draw(state)], axis=0))
            writer.append_data(np.concatenate(panels, axis=1))
    finally:
        for ren in renderers:
            ren.close()
        writer.close()
    wall = time.perf_counter() - t0
    return {"path": str(path), "frames": int(len(idx)), "seconds": len(idx) / s.fps,
            "render_fps": len(idx) / max(wall, 1e-9)}
