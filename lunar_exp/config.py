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
    """The composed config (a fresh copy: callers may edit it), as Hydra composes it: the
    group choices build the defaults list, then the key=value overrides apply in order. The
    composition of each set of group choices is kept for the process: an edit of conf/ shows
    in a new process (or after `_composed.cache_clear()`)."""
    if GlobalHydra.instance().is_initialized():
        # Inside a running Hydra app (a job, a launcher's worker): its search path is ours.
        return hydra_compose(config_name=config_name, overrides=list(overrides))
    overrides = tuple(map(str, overrides))
    split = _split(overrides)
    if split is None:                   # let Hydra parse (and refuse) what we cannot
        return copy.deepcopy(_composed(overrides, config_name))
    groups, values = split
    cfg = copy.deepcopy(_composed(groups, config_name))
    if values:
        # Hydra's own step for them (hydra-core 1.3.8, pinned): the same values and errors.
        from hydra._internal.config_loader_impl import ConfigLoaderImpl
        ConfigLoaderImpl._apply_overrides_to_config(values, cfg)
    return cfg


def _split(overrides: tuple):
    """-> (the group and Hydra overrides, as strings; the value overrides, parsed), or None
    for a sweep or a line Hydra's parser refuses."""
    from hydra.core.override_parser.overrides_parser import OverridesParser

    try:
        parsed = OverridesParser.create().parse_overrides(list(overrides))
    except Exception:  # noqa: BLE001 - Hydra's compose raises its own error for it
        return None
    groups, values = [], []
    for line, o in zip(overrides, parsed):
        if o.is_sweep_override():
            return None
        key = o.key_or_group
        if key.startswith("hydra") or o.package is not None or (CONF_DIR / key).is_dir():
            groups.append(line)
        else:
            values.append(o)
    return tuple(groups), values


@functools.lru_cache(maxsize=128)
def _composed(overrides: tuple, config_name: str) -> DictConfig:
    # Hydra's composition (the defaults list, ~55 YAML files) costs ~0.35 s; validating a
    # sweep and the tests compose the same group choices many times.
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


# Groups of presets a command line adds (`+experiment=`, `+ablation=`): what one sets is the
# group options it overrides and the keys it writes, read from its file.
PRESET_GROUPS = ("experiment", "ablation")


def preset_overrides(group: str, option: str) -> list[str]:
    """The overrides a preset stands for, as command-line lines (`reward=no_peak`,
    `task.action.base=nominal`): its defaults list's `override /group: option` entries and
    every leaf it sets but the study's own names (study.*)."""
    data = OmegaConf.to_container(OmegaConf.load(CONF_DIR / group / f"{option}.yaml"))
    out = []
    for entry in data.pop("defaults", []) or []:
        if isinstance(entry, dict):
            for k, v in entry.items():
                if k.startswith("override /"):
                    out.append(f"{k.removeprefix('override /')}={v}")
    data.pop("study", None)

    def leaves(node, path):
        for k, v in node.items():
            if isinstance(v, dict):
                leaves(v, f"{path}{k}.")
            else:
                out.append(f"{path}{k}={str(v).lower() if isinstance(v, bool) else v}")
    leaves(data, "")
    return out
