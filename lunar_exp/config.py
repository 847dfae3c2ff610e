"""Composing the Hydra config outside a Hydra app (tests, benchmarks, notebooks)."""
from __future__ import annotations

from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


def compose(overrides=(), config_name: str = "config") -> DictConfig:
    if GlobalHydra.instance().is_initialized():
        # Inside a running Hydra app (a job, a launcher's worker): its search path is ours.
        return hydra_compose(config_name=config_name, overrides=list(overrides))
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return hydra_compose(config_name=config_name, overrides=list(overrides))


class Plain(dict):
    """A resolved config subtree as nested dicts that also read as attributes. Code that runs
    per step or per episode reads these: an OmegaConf read costs ~10 us (interpolation checks),
    which made drawing an episode cost 3 ms."""

    def __getattr__(self, key):
        try:
            return self[key]
        except KeyError:
            raise AttributeError(key) from None


def plain(node) -> Plain:
    def conv(x):
        if isinstance(x, dict):
            return Plain({k: conv(v) for k, v in x.items()})
        return [conv(v) for v in x] if isinstance(x, list) else x
    return conv(OmegaConf.to_container(node, resolve=True))


def substeps(env_cfg) -> int:
    """Physics steps per control step (validation refuses a control step that is not a whole
    multiple of the physics step)."""
    return round(env_cfg.control_timestep / env_cfg.physics_timestep)
