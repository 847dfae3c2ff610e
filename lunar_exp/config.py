"""Composing the Hydra config outside a Hydra app (tests, benchmarks, notebooks)."""
from __future__ import annotations

import copy
import functools
import math
from pathlib import Path

from hydra import compose as hydra_compose
from hydra import initialize_config_dir
from hydra.core.global_hydra import GlobalHydra
from omegaconf import DictConfig, OmegaConf

CONF_DIR = Path(__file__).resolve().parent.parent / "conf"


def compose(overrides=(), config_name: str = "config") -> DictConfig:
    """The composed config (a fresh copy: callers may edit it)."""
    if GlobalHydra.instance().is_initialized():
        # Inside a running Hydra app (a job, a launcher's worker): its search path is ours.
        return hydra_compose(config_name=config_name, overrides=list(overrides))
    return copy.deepcopy(_composed(tuple(map(str, overrides)), config_name))


@functools.lru_cache(maxsize=128)
def _composed(overrides: tuple, config_name: str) -> DictConfig:
    # Hydra's composition costs ~0.35 s; validating a sweep and the tests compose the same
    # overrides many times. conf/ is read once per process and overrides.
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


class ConfigError(ValueError):
    """A malformed config; str() is a one-line message naming the offending key."""


def check_number(cfg, key: str, *, lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
    """The number at dotted `key` of cfg, or ConfigError naming the key (missing, not a finite
    number, not an integer, or outside [lo, hi] / open ends)."""
    node = cfg
    for part in key.split("."):
        if not isinstance(node, DictConfig) or part not in node:
            raise ConfigError(f"{key}: missing")
        node = node[part]
    if isinstance(node, bool) or not isinstance(node, (int, float)) or \
            (integer and not isinstance(node, int)) or not math.isfinite(node):
        raise ConfigError(f"{key}={node!r}: must be {'an integer' if integer else 'a number'}")
    bad = (lo is not None and (node <= lo if lo_open else node < lo)) or \
          (hi is not None and (node >= hi if hi_open else node > hi))
    if bad:
        lb = "" if lo is None else ("(" if lo_open else "[") + f"{lo}"
        ub = "" if hi is None else f"{hi}" + (")" if hi_open else "]")
        raise ConfigError(f"{key}={node}: allowed range {lb or '(-inf'}, {ub or 'inf)'}")
    return node
