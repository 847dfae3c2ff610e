"""Policies that are not being trained: the nominal posture (the zero-residual baseline), a
trained checkpoint's deterministic actor, and the evaluation loop they all run through. A
classical controller is one more TensorDictModule here (observation -> action)."""
from __future__ import annotations

import torch
from omegaconf import OmegaConf
from tensordict.nn import TensorDictModule
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor

from lunar_exp.rl.models import OBS_KEY, sampling_policy
from lunar_exp.sim.names import N_JOINTS


class NominalPolicy(TensorDictModule):
    """Zero residual: the nominal PD posture alone (the baseline)."""

    def __init__(self):
        super().__init__(lambda x: torch.zeros(*x.shape[:-1], N_JOINTS, dtype=x.dtype),
                         in_keys=[OBS_KEY], out_keys=["action"])


def checkpoint_policy(path, cfg=None):
    """-> (the checkpoint's algorithm, its evaluation policy, description). With cfg, the
    checkpoint must fit that config's robot (lunar_exp.rl.checkpoint.load)."""
    from lunar_exp.rl import checkpoint as ckpt_io

    ck = ckpt_io.load(path, cfg)
    algo = checkpoint_algorithm(ck, path)
    return algo, algo.evaluation_policy(), f"checkpoint {path} (frames {ck['frames']})"


def checkpoint_algorithm(ck: dict, path):
    """A loaded checkpoint (rl.checkpoint.load) -> its algorithm with its state, built from its
    own config; a state that does not fit is a CheckpointError naming `path`."""
    from lunar_exp.rl import checkpoint as ckpt_io
    from lunar_exp.rl.algorithms import make_algorithm
    from lunar_exp.task import observations as O
    from lunar_exp.task.action import action_size

    config = OmegaConf.create(ck["config"])
    algo = make_algorithm(config.algo, O.layout_of(config.task.observation).size, "cpu",
                          action_size(config))
    ckpt_io.load_state(algo, ck, path, with_optimizer=False)
    return algo


@torch.no_grad()
def evaluate_policy(env, policy, episodes_needed: int, max_steps: int) -> list[dict]:
    """Deterministic rollouts of a (batched) env until each env finished one episode; the
    first episode of each env, in env order."""
    from lunar_exp.envs.batched import BatchedLandingEnv
    from lunar_exp.rl.collect import evaluate_rollout
    from lunar_exp.rl.episodes import first_episodes

    if isinstance(env, BatchedLandingEnv):
        if isinstance(policy, ProbabilisticActor):
            policy = sampling_policy(policy)
        td = evaluate_rollout(env, policy, max_steps)
    else:
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            td = env.rollout(max_steps, policy, break_when_any_done=False, auto_reset=True)
    eps = first_episodes(td, env.batch_size[0], env.reward_term_names)
    return eps[:episodes_needed]
