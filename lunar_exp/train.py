"""python -m lunar_exp.train [reward=paper] [env.slope=8] [+experiment=smoke] [-m ...]

Trains PPO on the landing task; writes metrics.jsonl, the resolved config, checkpoints and an
(offline by default) wandb run into the Hydra run dir."""
from __future__ import annotations

import json
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from lunar_exp.config import CONF_DIR
from lunar_exp.validate import ConfigError, validate


def run(cfg: DictConfig, run_dir: Path, choices: dict | None = None, group: str | None = None,
        progress: bool = True) -> dict:
    from lunar_exp.rl.logger import RunLogger
    from lunar_exp.rl.runner import train

    run_dir = Path(run_dir)
    for old in ("metrics.jsonl", "checkpoints"):
        if (run_dir / old).exists():
            raise ConfigError(f"hydra.run.dir={run_dir}: already holds a run ({old}); choose a "
                              "new run dir (resume=PATH continues a run into a new one)")
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "config.yaml").write_text(OmegaConf.to_yaml(cfg, resolve=True))
    # What the report groups runs by: the Hydra choices (reward variant, ...) and the sweep.
    (run_dir / "run_info.json").write_text(json.dumps({"choices": choices or {}, "group": group,
                                                       "seed": cfg.seed}, indent=2))
    logger = RunLogger(cfg, run_dir, choices=choices, group=group)
    try:
        summary = train(cfg, run_dir, logger, progress=progress)
        logger.summary(summary)
    finally:
        logger.close()
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=str))
    print(format_summary(summary, run_dir))
    return summary


def format_summary(s: dict, run_dir: Path) -> str:
    def f(k, fmt="{:.3f}"):
        v = s.get(k)
        return "-" if v is None else fmt.format(v)

    lines = [
        "", f"run dir      {run_dir}",
        f"frames       {s.get('frames')}  iterations {s.get('iteration')}  "
        f"wall {f('wall_time_s', '{:.0f}')} s  {f('fps_total', '{:.0f}')} frames/s  "
        f"stopped by {s.get('stopped_by')}",
        f"train        return {f('train/recent_return', '{:.1f}')}  "
        f"success {f('train/recent_success_rate', '{:.2f}')}",
        f"eval         return {f('eval/return', '{:.1f}')}  success {f('eval/success_rate', '{:.2f}')}  "
        f"peak lin acc {f('eval/peak_lin_acc', '{:.2f}')} m/s^2  "
        f"peak ang acc {f('eval/peak_ang_acc', '{:.2f}')} rad/s^2",
        f"checkpoints  {run_dir / 'checkpoints'}",
    ]
    return "\n".join(lines)


def _sweep_group() -> tuple[dict, str | None]:
    hc = HydraConfig.get()
    choices = {k: v for k, v in hc.runtime.choices.items() if v is not None}
    group = Path(hc.sweep.dir).name if hc.mode.name == "MULTIRUN" else None
    return choices, group


@hydra.main(config_path=str(CONF_DIR), config_name="config", version_base="1.3")
def main(cfg: DictConfig) -> None:
    try:
        validate(cfg)
    except ConfigError as e:
        print(f"config error: {e}", file=sys.stderr)
        sys.exit(2)
    choices, group = _sweep_group()
    try:
        run(cfg, Path(HydraConfig.get().runtime.output_dir), choices=choices, group=group)
    except ConfigError as e:
        print(f"config error: {e}", file=sys.stderr)
        sys.exit(2)


if __name__ == "__main__":
    main()
