"""Build the configured stepper (env.backend) as a TorchRL env."""
from __future__ import annotations

from omegaconf import OmegaConf

BACKENDS = ("batched", "composer")


def scenario_randomization(cfg):
    """The randomization an evaluation scenario runs, absolute: its own envelope (the paper's,
    conf/scenario/*.yaml) with its `randomization` entries on top, each replacing the envelope's
    entry whole (tc1-3 fix mass, velocities, slope and protrusions). The training
    randomization never enters: every training variant scores the same episodes."""
    envelope = OmegaConf.to_container(cfg.scenario.envelope, resolve=True)
    over = OmegaConf.to_container(cfg.scenario.randomization, resolve=True) or {}
    for k in over:
        if k not in envelope:
            raise ValueError(f"scenario.randomization.{k}: unknown randomization target; "
                             f"known: {sorted(envelope)}")
    return OmegaConf.create({**envelope, **over})


def flown_randomization(cfg):
    """A hardware test condition as it was flown: the scenario's pins over the nominal episode
    (conf/randomization/none: the nominal soil, inertia, gap and attitude of conf/env and
    conf/robot), every target fixed. The hardware replicas (experiments/test_conditions.py,
    the identification) run this; scenario_randomization instead draws the unpinned targets
    from the envelope, for evaluating policies on many episodes of a condition."""
    from lunar_exp.config import compose

    # conf/randomization/none unresolved: its values point into env and robot, which are
    # this run's (its overrides, e.g. a soil being fitted, included)
    none = OmegaConf.to_container(compose(["randomization=none"]).randomization, resolve=False)
    nominal = OmegaConf.to_container(OmegaConf.create(
        {"env": cfg.env, "robot": cfg.robot, "randomization": none}).randomization, resolve=True)
    over = OmegaConf.to_container(cfg.scenario.randomization, resolve=True) or {}
    return OmegaConf.create({**nominal, **over})


def episodes_hash(cfg, randomization, seed: int, count: int, purpose: str = "eval") -> str:
    """sha256 (16 hex digits) of every parameter of the first `count` episodes of the streams
    (seed, purpose, 0 .. count - 1) under `randomization`: the episodes an evaluation with that
    seed scores (each env's first episode is the first draw of its stream). Two evaluations
    with the same hash scored the same landings."""
    import dataclasses
    import hashlib
    import json

    import numpy as np

    from lunar_exp.config import plain
    from lunar_exp.seeding import stream
    from lunar_exp.sim.episode import sample_episode

    rand, env_cfg = plain(randomization), plain(cfg.env)
    h = hashlib.sha256()
    for i in range(count):
        ep = dataclasses.asdict(sample_episode(rand, env_cfg, stream(seed, i, purpose)))
        h.update(json.dumps({k: np.asarray(v).tolist() for k, v in ep.items()},
                            sort_keys=True).encode())
    return h.hexdigest()[:16]


PERIODIC_STREAMS = ("tune", "eval")


def periodic_stream(cfg) -> str:
    """The stream purpose of a run's periodic evaluation (eval.stream); a run's config from
    before the key existed scored the "eval" stream."""
    return cfg.eval.get("stream", "eval")


def make_env(cfg, num_envs: int, seed: int | None, randomization=None, backend=None,
             purpose: str = "train", first_stream: int = 0, device="cpu",
             critic_state: bool = False, threads: int | None = None):
    """The configured stepper (env.backend, or `backend`) as a TorchRL env of batch size
    [num_envs]; env i draws its episodes from the stream (seed, purpose, first_stream + i) on
    either backend (lunar_exp.seeding). critic_state: also output "critic_state" (a privileged
    critic's input). threads: the batched stepper's C threads (default: the config's)."""
    backend = backend or cfg.env.backend
    if backend == "batched":
        from lunar_exp.envs.batched import BatchedLandingEnv

        return BatchedLandingEnv(cfg, num_envs, randomization=randomization, seed=seed,
                                 nthread=threads or cfg.threads, purpose=purpose,
                                 first_stream=first_stream, device=device,
                                 critic_state=critic_state)
    if backend == "composer":
        from lunar_exp.envs.torchrl_env import ComposerLandingEnv

        return ComposerLandingEnv(cfg, num_envs, randomization=randomization, seed=seed,
                                  purpose=purpose, first_stream=first_stream, device=device,
                                  critic_state=critic_state)
    raise ValueError(f"env.backend={backend!r}: allowed {BACKENDS}")
