"""The public Python API: the landing task as a TorchRL env or a dm_control environment, and a
trained policy as a plain callable. Re-exported by `lunar_exp`.

    import lunar_exp
    env = lunar_exp.make_env(["env.slope=8"], num_envs=4, seed=0)   # TorchRL EnvBase, [4]
    dm_env = lunar_exp.make_composer_env(["randomization=none"])   # composer.Environment
    policy = lunar_exp.load_policy("outputs/.../checkpoints/best.pt")
    env = lunar_exp.make_env(policy.env_overrides + ["scenario=tc3"], num_envs=4)
    action = policy(env.reset()["observation"])

`overrides` are Hydra overrides of conf/config.yaml, as on the command line (`scenario=tc3`
draws that scenario's episodes; the default scenario is the training envelope); a malformed
config raises lunar_exp.validate.ConfigError (one line naming the key) before anything is
built.
"""
from __future__ import annotations

from pathlib import Path

import torch
from tensordict.nn import TensorDictModuleBase


def _config(overrides):
    from lunar_exp.config import compose
    from lunar_exp.validate import validate

    if isinstance(overrides, str):
        raise TypeError("overrides: a list of Hydra overrides, e.g. ['env.slope=8']")
    cfg = compose(list(overrides))
    validate(cfg)
    return cfg


def make_env(overrides=(), num_envs: int = 1, seed: int | None = 0, backend: str | None = None,
             device="cpu", critic_state: bool = False, threads: int | None = None):
    """The landing task as a TorchRL `EnvBase` of batch size [num_envs].

    backend: "batched" (N MuJoCo models stepped in C threads; the default of conf/env) or
    "composer" (the dm_control reference, one composer env per row). Both give the same
    episodes for the same seed. Observations: "observation" (N, D) float32, the policy's
    input, and its named slices (env.observation_layout); "reward_terms" and "diagnostics"
    (names: env.reward_term_names, env.diagnostic_names) can be dropped with
    ExcludeTransform("reward_terms", "diagnostics"). critic_state=True adds "critic_state"
    (task/landing.CRITIC_STATE: the task's state and the episode's drawn parameters, for a
    privileged critic; no policy should read it). threads: the batched stepper's C threads
    (default: the config's `threads`)."""
    from lunar_exp.envs.factory import make_env as _make
    from lunar_exp.validate import MAX_ENVS, MAX_THREADS

    for name, value, hi in (("num_envs", num_envs, MAX_ENVS), ("threads", threads, MAX_THREADS)):
        if name == "threads" and value is None:
            continue
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= hi:
            raise ValueError(f"{name}={value!r}: must be an integer in [1, {hi}]")
    cfg = _config(overrides)
    return _make(cfg, num_envs, seed=seed, randomization=_randomization(cfg, overrides),
                 backend=backend, device=torch.device(device), critic_state=bool(critic_state),
                 threads=threads)


def _randomization(cfg, overrides):
    """The episodes' conditions: a scenario's when the overrides choose one (scenario=tc3: the
    hardware test 3; scenario=random: the paper's envelope), else the training randomization
    (conf/randomization, e.g. randomization=none)."""
    from lunar_exp.envs.factory import scenario_randomization

    chosen = any(str(o).lstrip("+~").startswith("scenario") for o in overrides)
    return scenario_randomization(cfg) if chosen else cfg.randomization


def make_composer_env(overrides=(), seed: int | None = 0):
    """The landing task as a dm_control `composer.Environment` (dm_env API): its episodes
    are those of env 0 of `make_env(overrides, seed=seed)`."""
    from lunar_exp.envs.composer_env import make_composer_env as _make

    cfg = _config(overrides)
    return _make(cfg, randomization=_randomization(cfg, overrides), seed=seed)


class Policy(TensorDictModuleBase):
    """A trained policy, deterministic: flat observation (..., D) -> action (..., 12) in
    [-1, 1]. Called with a TensorDict it reads "observation" and writes "action", so it can
    drive `env.rollout(n, policy)` or a torchrl Collector."""

    in_keys, out_keys = ["observation"], ["action"]

    def __init__(self, actor, description: str, env_overrides=()):
        super().__init__()
        from lunar_exp.rl.export import DeterministicActor

        self.net = DeterministicActor(actor)
        self.description = description
        # what its actions mean (action mapping, residual base and its gains, timing, frame):
        # make_env(policy.env_overrides) builds an env it was trained for
        self.env_overrides = list(env_overrides)

    @torch.no_grad()
    def forward(self, obs):
        if isinstance(obs, torch.Tensor):
            return self.net(obs)
        obs.set("action", self.net(obs.get("observation")))
        return obs


def load_policy(path) -> Policy:
    """A checkpoint written by training (checkpoints/*.pt) as a `Policy`; build its env with
    `make_env(policy.env_overrides)` (e.g. the residual's base, task.action.base)."""
    from lunar_exp.rl import checkpoint as ckpt_io
    from lunar_exp.rl.policies import checkpoint_policy

    _, actor, desc = checkpoint_policy(Path(path))
    return Policy(actor, desc, ckpt_io.meaning_overrides(ckpt_io.load(Path(path))["config"]))
