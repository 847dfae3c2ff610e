"""What every algorithm provides (the runner calls only this) and the config keys every
algorithm shares: the runner's collection keys and, for actor-critic ones, the networks'."""
from __future__ import annotations

from typing import Protocol

import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule

from lunar_exp.config import ConfigError, check_number

COLLECTORS = ("auto", "batched", "torchrl")
MATMUL_DTYPES = ("auto", "bfloat16", "float32")


class TrainingDiverged(FloatingPointError):
    """A non-finite loss or gradient: the update was not applied, the networks are as they were
    before this batch. str() is one line naming the quantity and the iteration."""


class Algorithm(Protocol):
    name: str

    @staticmethod
    def check_config(cfg) -> None:
        """Refuse a bad value of this algorithm's own keys (cfg.algo.*) with a ConfigError
        naming the key; runs before anything is built (lunar_exp.validate)."""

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


def frames_per_batch(algo_cfg) -> int:
    """Frames collected per update: algo.rollout_length steps of each of algo.num_envs envs (the
    paper's table gives the rollout length per env, as Stable-Baselines3's n_steps)."""
    return int(algo_cfg.rollout_length) * int(algo_cfg.num_envs)


def check_collection(cfg) -> None:
    """The keys the runner reads of every algorithm: envs, rollout, budget, collector (their
    sizes: lunar_exp.validate.check_sizes, which runs first)."""
    a = cfg.algo
    check_number(cfg, "algo.total_frames", lo=1, integer=True)
    fpb = frames_per_batch(a)
    if not cfg.get("resume") and a.total_frames < 2 * fpb:
        raise ConfigError(f"algo.total_frames={a.total_frames}: below two batches "
                          f"({batch_text(a)}); the first batch only seeds the observation "
                          "normalizer, so nothing would be trained")
    if a.collector not in COLLECTORS:
        raise ConfigError(f"algo.collector={a.collector!r}: allowed {list(COLLECTORS)}")
    if a.collector == "batched" and cfg.env.backend != "batched":
        raise ConfigError(f"algo.collector=batched: needs env.backend=batched, not "
                          f"{cfg.env.backend!r} (use algo.collector=auto or torchrl)")


def batch_text(a) -> str:
    return (f"algo.rollout_length={a.rollout_length} x algo.num_envs={a.num_envs} = "
            f"{frames_per_batch(a)} frames per batch")


def check_networks(cfg) -> None:
    """The keys of lunar_exp.rl.models.build_actor_critic (actor-critic algorithms)."""
    from lunar_exp.rl.models import ACTIVATIONS, CRITIC_INPUTS

    a = cfg.algo                     # (algo.hidden's sizes: lunar_exp.validate.check_sizes)
    if a.activation not in ACTIVATIONS:
        raise ConfigError(f"algo.activation={a.activation!r}: allowed {sorted(ACTIVATIONS)}")
    if a.critic_inputs not in CRITIC_INPUTS:
        raise ConfigError(f"algo.critic_inputs={a.critic_inputs!r}: allowed {list(CRITIC_INPUTS)}")
    if a.matmul_dtype not in MATMUL_DTYPES:
        raise ConfigError(f"algo.matmul_dtype={a.matmul_dtype!r}: allowed {list(MATMUL_DTYPES)}")
    check_number(cfg, "algo.init_std", lo=0, lo_open=True)


def check_actor_critic(cfg, positive=()) -> None:
    """The keys every ActorCritic algorithm reads: collection, networks, the discount and GAE,
    the learning rate, gradient limit and reward scale (and `positive`: more keys > 0), the
    losses' weights."""
    check_collection(cfg)
    check_networks(cfg)
    for k in ("gamma", "gae_lambda"):
        check_number(cfg, f"algo.{k}", lo=0, hi=1)
    for k in ("lr", "max_grad_norm", "reward_scale", *positive):
        check_number(cfg, f"algo.{k}", lo=0, lo_open=True)
    for k in ("entropy_coef", "value_coef"):
        check_number(cfg, f"algo.{k}", lo=0)


class ActorCritic:
    """What the actor-critic algorithms share: the networks and normalizers of
    lunar_exp.rl.models (so checkpoints, evaluation and export treat them alike), the two
    policies, the normalizer statistics after each batch, and the state."""

    def _build(self, algo_cfg, obs_size: int, action_size: int, device) -> None:
        from lunar_exp.rl.models import build_actor_critic, sampling_policy

        self.cfg = algo_cfg
        self.device = torch.device(device)
        self.actor, self.critic, self.normalizer = build_actor_critic(
            algo_cfg, obs_size, action_size, device=self.device)
        self._sampling = sampling_policy(self.actor)

    def collection_policy(self):
        # The actor's TanhNormal in one module (shared parameters): both collectors use it.
        return self._sampling

    def evaluation_policy(self):
        return self.actor

    def _update_normalizers(self, data: TensorDict) -> None:
        """After the update: the update saw the normalization the batch was collected with."""
        from lunar_exp.rl.models import OBS_KEY

        self.normalizer.update(data[OBS_KEY])
        if self.critic.privileged_normalizer is not None:
            self.critic.privileged_normalizer.update(data["critic_state"])

    def state_dict(self) -> dict:
        return {"actor": self.actor.state_dict(), "critic": self.critic.state_dict(),
                "optimizer": self.optimizer.state_dict()}

    def load_state_dict(self, state: dict, with_optimizer: bool = True) -> None:
        self.actor.load_state_dict(state["actor"])
        self.critic.load_state_dict(state["critic"])
        if with_optimizer and state.get("optimizer") is not None:
            self.optimizer.load_state_dict(state["optimizer"])
