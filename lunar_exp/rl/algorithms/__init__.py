"""Learning algorithms, chosen by `algo.name`. An algorithm owns its networks, optimizer and
update; the runner (lunar_exp.rl.runner) owns the loop and calls only what `Algorithm` lists.
A new algorithm is one module here, one entry in ALGORITHMS and one conf/algo/*.yaml."""
from __future__ import annotations

from typing import Protocol

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule

from lunar_exp.sim.names import N_JOINTS


class TrainingDiverged(FloatingPointError):
    """A non-finite loss or gradient: the update was not applied, the networks are as they were
    before this batch. str() is one line naming the quantity and the iteration."""


class Algorithm(Protocol):
    name: str

    def collection_policy(self) -> TensorDictModule:
        """The exploring policy collectors call (observation -> action and what update reads)."""

    def evaluation_policy(self) -> TensorDictModule:
        """The deterministic policy evaluation and export use (observation -> action)."""

    def set_progress(self, fraction: float) -> float:
        """Before each update: the run is `fraction` of the way through its frames; -> the
        learning rate it will use (its schedule)."""

    def update(self, batch: TensorDict) -> dict:
        """Learn from one collected batch [N, T] (rewards unscaled); returns loss statistics
        for the log (empty when the batch was used otherwise, e.g. to seed a normalizer)."""

    def state_dict(self) -> dict: ...

    def load_state_dict(self, state: dict, with_optimizer: bool = True) -> None: ...


def _ppo():
    from lunar_exp.rl.algorithms.ppo import PPO
    return PPO


ALGORITHMS = {"ppo": _ppo}


def frames_per_batch(algo_cfg) -> int:
    """Frames collected per update: algo.rollout_length steps of each of algo.num_envs envs (the
    paper's table gives the rollout length per env, as Stable-Baselines3's n_steps)."""
    return int(algo_cfg.rollout_length) * int(algo_cfg.num_envs)


def make_algorithm(algo_cfg, obs_size: int, device: torch.device,
                   action_size: int = N_JOINTS) -> Algorithm:
    """action_size: lunar_exp.task.landing.action_size of the env it acts in."""
    if algo_cfg.name not in ALGORITHMS:
        raise ValueError(f"algo.name={algo_cfg.name!r}: allowed {sorted(ALGORITHMS)}")
    return ALGORITHMS[algo_cfg.name]()(algo_cfg, obs_size, device, action_size)
