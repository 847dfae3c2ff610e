"""Build the configured stepper (env.backend) as a TorchRL env."""
from __future__ import annotations

from omegaconf import OmegaConf

BACKENDS = ("batched", "composer")


def scenario_randomization(cfg):
    """The randomization an evaluation scenario runs: the training one with the scenario's
    entries on top (tc1-3 fix mass, velocities, slope and protrusions)."""
    over = cfg.scenario.get("randomization") or {}
    for k in over:
        if k not in cfg.randomization:
            raise ValueError(f"scenario.randomization.{k}: unknown randomization target; "
                             f"known: {sorted(cfg.randomization)}")
    # Each scenario entry replaces the training entry whole (a fixed value replaces a range).
    merged = OmegaConf.to_container(cfg.randomization, resolve=True)
    if over:
        merged.update(OmegaConf.to_container(cfg.scenario.randomization, resolve=True))
    return OmegaConf.create(merged)


def make_env(cfg, num_envs: int, seed: int, randomization=None, backend=None):
    backend = backend or cfg.env.backend
    if backend == "batched":
        from lunar_exp.envs.batched import BatchedLandingEnv

        return BatchedLandingEnv(cfg, num_envs, randomization=randomization, seed=seed,
                                 nthread=cfg.threads)
    if backend == "composer":
        from torchrl.envs import SerialEnv

        from lunar_exp.envs.torchrl_env import ComposerLandingEnv

        if num_envs == 1:
            return ComposerLandingEnv(cfg, randomization=randomization, seed=seed)
        fns = [lambda i=i: ComposerLandingEnv(cfg, randomization=randomization, seed=seed + i)
               for i in range(num_envs)]
        return SerialEnv(num_envs, fns)
    raise ValueError(f"env.backend={backend!r}: allowed {BACKENDS}")
