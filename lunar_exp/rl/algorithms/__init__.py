"""Learning algorithms, chosen by `algo.name`. An algorithm owns its networks, optimizer and
update; the runner (lunar_exp.rl.runner) owns the loop and calls only what `base.Algorithm`
lists. A new algorithm is one module here (a class with `check_config` for its own keys), one
entry in ALGORITHMS (or `register`) and one conf/algo/NAME.yaml, which is also its schema
(lunar_exp.validate checks cfg.algo against the file its name selects)."""
from __future__ import annotations

from typing import Callable

import torch

from lunar_exp.rl.algorithms.base import Algorithm, TrainingDiverged, frames_per_batch  # noqa: F401
from lunar_exp.sim.names import N_JOINTS


def _ppo():
    from lunar_exp.rl.algorithms.ppo import PPO
    return PPO


def _a2c():
    from lunar_exp.rl.algorithms.a2c import A2C
    return A2C


# name -> a function returning the class (imported on first use: validating a config does not
# pull in every algorithm's dependencies)
ALGORITHMS: dict[str, Callable[[], type]] = {"ppo": _ppo, "a2c": _a2c}


def register(name: str, cls: type) -> None:
    """Add an algorithm class under `name` (an extension, or a test)."""
    ALGORITHMS[name] = lambda: cls


def algorithm_class(name) -> type:
    if name not in ALGORITHMS:
        from lunar_exp.config import ConfigError
        raise ConfigError(f"algo.name={name!r}: allowed {sorted(ALGORITHMS)}")
    return ALGORITHMS[name]()


def make_algorithm(algo_cfg, obs_size: int, device: torch.device,
                   action_size: int = N_JOINTS) -> Algorithm:
    """action_size: lunar_exp.task.action.action_size of the env it acts in."""
    return algorithm_class(algo_cfg.name)(algo_cfg, obs_size, device, action_size)
