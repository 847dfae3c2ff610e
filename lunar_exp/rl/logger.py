"""Run logging: local JSONL always (reports and tests read it), wandb when enabled."""
from __future__ import annotations

import os
from pathlib import Path

from omegaconf import OmegaConf

from lunar_exp import jsonio


# Overrides that do not make a run a different condition (the same arm, another seed or box).
NOT_A_CONDITION = ("seed=", "hydra.", "hydra/", "resume=", "wandb.", "threads=", "device=",
                   "study.")
JOB_TYPE_MAX = 64                 # wandb's limit


def condition(overrides) -> str:
    """What a run is a run of: its command-line overrides but the seed and bookkeeping, sorted
    ("default" for none). The report groups runs by it and wandb's job_type is it."""
    kept = sorted(o for o in map(str, overrides) if not o.lstrip("+~").startswith(NOT_A_CONDITION))
    return " ".join(kept) or "default"


class RunLogger:
    """overrides: the run's command-line overrides (a sweep job's). In wandb the run's group is
    its study (study.name; else the sweep's), its job_type the arm (study.arm; else the
    overrides' condition), its name `<arm>-s<seed>`; its tags every group choice, every
    override but bookkeeping ones, `tags` (what the run's presets set) and the seed."""

    def __init__(self, cfg, run_dir: Path, choices: dict | None = None, group: str | None = None,
                 overrides=None, tags=()):
        self.run_dir = Path(run_dir)
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.metrics_path = self.run_dir / "metrics.jsonl"
        self._file = open(self.metrics_path, "a")
        self._wandb = None
        w = cfg.wandb
        if w.mode != "disabled":
            # Through the environment, before wandb starts: wandb.init(mode="offline") alone
            # still opens a connection at exit (telemetry); WANDB_MODE=offline makes none.
            os.environ["WANDB_MODE"] = w.mode
            import wandb

            choices = choices or {}
            study = cfg.get("study") or {}
            arm = study.get("arm") or condition(overrides or [])
            tags = [*(f"{k}={v}" for k, v in sorted(choices.items()) if not k.startswith("hydra")),
                    *map(str, tags)]
            tags += [o for o in map(str, overrides or [])
                     if not o.lstrip("+~").startswith(NOT_A_CONDITION)]
            tags += [f"seed={cfg.seed}", *w.tags]
            self._wandb = wandb.init(
                project=w.project, entity=w.entity, mode=w.mode, dir=str(self.run_dir),
                group=w.group or study.get("name") or group or "single",
                name=f"{arm}-s{cfg.seed}", job_type=arm[:JOB_TYPE_MAX],
                tags=sorted(set(t[:64] for t in tags)),
                config=OmegaConf.to_container(cfg, resolve=True), reinit="finish_previous")

    def log(self, row: dict, step: int, videos: dict | None = None):
        """videos: key -> MP4 path; metrics.jsonl records the path relative to the run dir,
        wandb the video itself."""
        row = jsonio.finite_or_none({"frames": step, **row})
        videos = videos or {}
        local = {k: str(Path(p).relative_to(self.run_dir)) for k, p in videos.items()}
        self._file.write(jsonio.dumps({**row, **local}) + "\n")
        self._file.flush()
        if self._wandb is not None:
            import wandb

            self._wandb.log({**row, **{k: wandb.Video(str(p), format="mp4")
                                       for k, p in videos.items()}}, step=step)

    def summary(self, values: dict):
        if self._wandb is not None:
            for k, v in values.items():
                self._wandb.summary[k] = v

    def close(self):
        if not self._file.closed:
            self._file.close()
        if self._wandb is not None:
            self._wandb.finish()
            self._wandb = None

