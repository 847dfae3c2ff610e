"""Videos of a training run's periodic evaluation: every eval.video_every-th evaluation (and
the last) renders its episode 0 with the policy being trained into run_dir/videos/, which the
logger hands to wandb and the report links."""
from __future__ import annotations

import copy
import sys
from pathlib import Path

from lunar_exp.envs.factory import periodic_stream
from lunar_exp.video import gl


class EvalVideos:
    def __init__(self, cfg, run_dir: Path, randomization):
        self.cfg, self.dir, self.rand = cfg, Path(run_dir) / "videos", randomization
        self.every, self.count, self.backend = int(cfg.eval.video_every), 0, None
        if self.every:
            try:
                self.backend = gl.select_backend()
            except gl.NoGLBackend as e:
                # A run is worth more than its videos: train on, say so once.
                print(f"warning: eval.video_every={self.every}: {e}; training without videos "
                      "(eval.video_every=0 silences this)", file=sys.stderr)
                self.every = 0

    def after_evaluation(self, policy, iteration: int, frames: int, last: bool) -> Path | None:
        """Count one evaluation; if a video is due, render it -> its path (else None)."""
        from lunar_exp.analysis.record import record_episode
        from lunar_exp.video.clip import ClipSettings, limits_of, write_clip

        self.count += 1
        if not self.every or (self.count % self.every and not last):
            return None
        # The composer env steps on the CPU, whatever device trains.
        cpu_policy = copy.deepcopy(policy).to("cpu")
        rec = record_episode(self.cfg, cpu_policy, self.rand, seed=self.cfg.eval.seed,
                             purpose=periodic_stream(self.cfg), stream=0)
        self.dir.mkdir(parents=True, exist_ok=True)
        path = self.dir / f"eval_iter_{iteration:06d}.mp4"
        write_clip([rec], [f"iteration {iteration}, {frames} frames: eval episode 0"], path,
                   ClipSettings.from_config(self.cfg.video), self.cfg.video,
                   limits_of(self.cfg), self.backend)
        return path
