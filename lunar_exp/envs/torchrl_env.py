"""TorchRL environments over the landing MDP.

Contract (both steppers): observations are float32 entries named as in
`lunar_exp.task.landing.OBSERVATIONS`; ("terms", name) holds each weighted reward term of the
step, ("info", name) the diagnostics of `INFO`; `terminated` marks a true end (failure or
success: no bootstrap), `truncated` the 400-step limit; a non-finite observation is an error.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import Binary, Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from lunar_exp.sim.names import N_JOINTS
from lunar_exp.task.landing import INFO, OBSERVATIONS

_DTYPES = {"float": torch.float32, "int": torch.int64, "bool": torch.bool}


class LandingEnvBase(EnvBase):
    """Specs and packing shared by the composer and the batched stepper."""

    def _make_specs(self, term_names):
        b = self.batch_size
        obs = {k: Unbounded(shape=(*b, n), dtype=torch.float32) for k, n in OBSERVATIONS.items()}
        obs["terms"] = Composite({k: Unbounded(shape=(*b, 1), dtype=torch.float32)
                                  for k in term_names}, shape=b)
        obs["info"] = Composite({k: Unbounded(shape=(*b, 1), dtype=_DTYPES[t])
                                 for k, t in INFO.items()}, shape=b)
        self.observation_spec = Composite(obs, shape=b)
        self.action_spec = Bounded(-1.0, 1.0, shape=(*b, N_JOINTS), dtype=torch.float32)
        self.reward_spec = Unbounded(shape=(*b, 1), dtype=torch.float32)
        self.done_spec = Composite(
            done=Binary(1, shape=(*b, 1), dtype=torch.bool),
            terminated=Binary(1, shape=(*b, 1), dtype=torch.bool),
            truncated=Binary(1, shape=(*b, 1), dtype=torch.bool), shape=b)
        self._term_names = list(term_names)

    def _pack(self, obs: dict, terms=None, info=None, squeeze=False) -> dict:
        """numpy batch (B, ...) -> tensors shaped like the specs (B dropped when squeeze)."""
        def t(x, dtype=torch.float32):
            x = torch.as_tensor(np.asarray(x), dtype=dtype)
            return x[0] if squeeze else x

        out = {k: t(v) for k, v in obs.items()}
        n = next(iter(obs.values())).shape[0]
        out["terms"] = {k: t((terms[k] if terms else np.zeros(n))[:, None]) for k in self._term_names}
        out["info"] = {k: t((info[k] if info else np.zeros(n))[:, None], _DTYPES[d])
                       for k, d in INFO.items()}
        return out


class ComposerLandingEnv(LandingEnvBase):
    """One composer environment (the reference path), batch_size []."""

    def __init__(self, cfg, randomization=None, seed: int | None = None, device="cpu"):
        from lunar_exp.envs.composer_env import make_composer_env

        super().__init__(device=device, batch_size=torch.Size([]))
        self.cfg = cfg
        self._env = make_composer_env(cfg, randomization=randomization, seed=seed)
        self.task = self._env.task
        self._make_specs(self.task.logic.reward_fn.terms)

    def _reset(self, tensordict=None, **kwargs):
        ts = self._env.reset()
        obs = {k: v[None] for k, v in ts.observation.items()}
        out = self._pack(obs, squeeze=True)
        out.update(done=torch.zeros(1, dtype=torch.bool), terminated=torch.zeros(1, dtype=torch.bool),
                   truncated=torch.zeros(1, dtype=torch.bool))
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def _step(self, tensordict):
        action = tensordict["action"].detach().cpu().numpy().astype(np.float64)
        ts = self._env.step(action)
        r = self.task.result
        obs = {k: v[None] for k, v in ts.observation.items()}
        out = self._pack(obs, r.terms, r.info, squeeze=True)
        term, trunc = bool(r.terminated[0]), bool(r.truncated[0])
        out.update(reward=torch.tensor([float(r.reward[0])], dtype=torch.float32),
                   done=torch.tensor([term or trunc]), terminated=torch.tensor([term]),
                   truncated=torch.tensor([trunc]))
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def _set_seed(self, seed: int | None):
        # composer draws every episode from its environment's random_state.
        self._env.random_state.seed(seed)

    def close(self, *, raise_if_closed: bool = True):
        if getattr(self, "_env", None) is not None:
            self._env.close()
            self._env = None
        super().close(raise_if_closed=raise_if_closed)
