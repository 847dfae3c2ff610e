"""TorchRL environments over the landing MDP.

Contract (both steppers, batch size [num_envs]):
  observation      (N, size) float32, the policy's input (task.observation's layout,
                   task/observations.ObservationLayout); its named slices
                   (`observation_layout`) are also entries of their own: clearance, ...
  reward           (N, 1) float32, the weighted sum of the reward terms
  reward_terms     (N, len(reward_term_names)) float32, each weighted term of the step
  diagnostics      (N, len(diagnostic_names)) float32, per-step diagnostics (phase, cause
                   code, peaks, ...); drop both with ExcludeTransform("reward_terms", "diagnostics")
  terminated       a true end (failure, or success when task.success.terminate): no bootstrap
  truncated        the episode_steps limit
A non-finite observation is an error. A closed env (torchrl's Collector closes its env when it
shuts down) reopens on its next reset.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.data import Binary, Bounded, Composite, Unbounded
from torchrl.envs import EnvBase

from lunar_exp import seeding
from lunar_exp.task import observations as O
from lunar_exp.task.action import action_size, as_actions
from lunar_exp.task.landing import CRITIC_STATE, DIAGNOSTICS

DIAGNOSTIC_NAMES = tuple(DIAGNOSTICS)


def diagnostics_array(info: dict) -> np.ndarray:
    """The diagnostics dict of a StepResult -> (B, len(DIAGNOSTIC_NAMES)) float32 (the int and
    bool diagnostics are small integers, exact in float32)."""
    return np.stack([info[k] for k in DIAGNOSTIC_NAMES], -1).astype(np.float32)


def terms_array(terms: dict, names) -> np.ndarray:
    return np.stack([terms[k] for k in names], -1).astype(np.float32)


class LandingEnvBase(EnvBase):
    """Specs and packing shared by the composer and the batched stepper."""

    diagnostic_names = DIAGNOSTIC_NAMES

    def __init__(self, cfg, num_envs: int, seed: int | None, purpose: str, first_stream: int,
                 device, critic_state: bool = False):
        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.cfg, self.N, self.purpose, self.first_stream = cfg, num_envs, purpose, first_stream
        # "critic_state" (task/landing.CRITIC_STATE: the task's state and the episode's drawn
        # parameters) is in the outputs only when asked for: a privileged critic's input, which
        # a generic "every observation" policy wrapper must not pick up.
        self.with_critic_state = bool(critic_state)
        self.rngs = None
        self._seed = seed
        self.obs_layout = O.layout_of(cfg.task.observation)

    @property
    def observation_layout(self) -> dict[str, slice]:
        """The named slices of the flat "observation" (task.observation.extra's after the
        paper's)."""
        return self.obs_layout.slices

    def _make_specs(self, term_names):
        b = self.batch_size
        layout = self.obs_layout
        obs = {k: Unbounded(shape=(*b, n), dtype=torch.float32) for k, n in layout.sizes.items()}
        obs["observation"] = Unbounded(shape=(*b, layout.size), dtype=torch.float32)
        obs["reward_terms"] = Unbounded(shape=(*b, len(term_names)), dtype=torch.float32)
        obs["diagnostics"] = Unbounded(shape=(*b, len(DIAGNOSTIC_NAMES)), dtype=torch.float32)
        if self.with_critic_state:          # the critic's extra inputs, never the policy's
            obs["critic_state"] = Unbounded(shape=(*b, len(CRITIC_STATE)), dtype=torch.float32)
        self.observation_spec = Composite(obs, shape=b)
        self.action_spec = Bounded(-1.0, 1.0, shape=(*b, action_size(self.cfg)), dtype=torch.float32)
        self.reward_spec = Unbounded(shape=(*b, 1), dtype=torch.float32)
        self.done_spec = Composite(
            done=Binary(1, shape=(*b, 1), dtype=torch.bool),
            terminated=Binary(1, shape=(*b, 1), dtype=torch.bool),
            truncated=Binary(1, shape=(*b, 1), dtype=torch.bool), shape=b)
        self.reward_term_names = tuple(term_names)

    def diagnostic(self, td, name: str) -> torch.Tensor:
        """One diagnostic out of a ("diagnostics") tensor: td[..., i] of name."""
        return td[..., DIAGNOSTIC_NAMES.index(name)]

    def _set_seed(self, seed: int | None):
        # Env i draws from the stream (seed, purpose, first_stream + i): lunar_exp.seeding.
        self._seed = seed
        self.rngs = [np.random.RandomState() for _ in range(self.N)] if seed is None else \
            seeding.streams(seed, self.N, self.purpose, start=self.first_stream)

    def share_stream(self, seed: int, index: int) -> None:
        """Every env draws its episodes from the one stream (seed, purpose, index): a search
        scores its candidates, one per env, on the same episode (reset() starts it)."""
        self._seed = seed
        self.rngs = [seeding.stream(seed, index, self.purpose) for _ in range(self.N)]

    def _pack(self, obs: np.ndarray, terms=None, info=None, reward=None, terminated=None,
              truncated=None) -> TensorDict:
        """numpy batch (N, ...) -> a TensorDict shaped like the specs."""
        n = self.N
        flat = torch.as_tensor(obs)
        out = {"observation": flat, **self.obs_layout.split(flat)}
        out["reward_terms"] = torch.as_tensor(terms_array(terms, self.reward_term_names)) \
            if terms is not None else torch.zeros(n, len(self.reward_term_names))
        out["diagnostics"] = torch.as_tensor(diagnostics_array(info)) if info is not None \
            else torch.zeros(n, len(DIAGNOSTIC_NAMES))
        if self.with_critic_state:
            out["critic_state"] = torch.as_tensor(self.critic_state())
        if reward is None:          # a reset
            term, trunc = (torch.zeros(n, 1, dtype=torch.bool) for _ in range(2))
        else:
            out["reward"] = torch.as_tensor(reward, dtype=torch.float32)[:, None]
            term = torch.as_tensor(terminated)[:, None]
            trunc = torch.as_tensor(truncated)[:, None]
        out.update(done=term | trunc, terminated=term, truncated=trunc)
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def critic_state(self) -> np.ndarray:
        """(N, len(CRITIC_STATE)) float32: the task state and episode parameters of every env
        now (task/landing.LandingLogic.critic_state)."""
        raise NotImplementedError

    @staticmethod
    def _reset_rows_of(tensordict, n) -> np.ndarray:
        mask = None if tensordict is None else tensordict.get("_reset", None)
        return np.arange(n) if mask is None else np.flatnonzero(mask.reshape(n).cpu().numpy())


class ComposerLandingEnv(LandingEnvBase):
    """num_envs composer environments (the reference path) stepped one after the other,
    batch size [num_envs]; env i draws the episodes of the batched env's env i."""

    def __init__(self, cfg, num_envs: int = 1, randomization=None, seed: int | None = 0,
                 purpose: str = "train", first_stream: int = 0, device="cpu",
                 critic_state: bool = False):
        super().__init__(cfg, num_envs, seed, purpose, first_stream, device, critic_state)
        self._randomization = randomization
        self._envs = None
        self._open()
        self._make_specs(self.tasks[0].logic.reward_fn.terms)
        self._set_seed(seed)
        self._obs = None

    def _open(self):
        from lunar_exp.envs.composer_env import make_composer_env

        self._envs = [make_composer_env(self.cfg, self._randomization, seed=None,
                                        purpose=self.purpose)
                      for _ in range(self.N)]
        self.tasks = [e.task for e in self._envs]
        self.is_closed = False

    @property
    def task(self):
        """The composer task of env 0 (analysis reads its episode and substep sensors)."""
        return self.tasks[0]

    @property
    def physics(self):
        """The physics of env 0 (a video renders its model, as this episode edited it)."""
        return self._envs[0].physics

    def _set_seed(self, seed: int | None):
        super()._set_seed(seed)
        if self._envs is not None:
            self._sync_streams()

    def _sync_streams(self):
        # composer draws every episode from its environment's random_state object.
        for env, rng in zip(self._envs, self.rngs):
            env.random_state.set_state(rng.get_state())

    def critic_state(self) -> np.ndarray:
        return np.concatenate([t.logic.critic_state() for t in self.tasks])

    def _flat(self, ts) -> np.ndarray:
        return np.concatenate([np.asarray(ts.observation[k], np.float32).reshape(-1)
                               for k in self.obs_layout.slices])

    def _reset(self, tensordict=None, **kwargs):
        if self._envs is None:       # reopened: the streams go on where they were, as batched
            self._open()
            self._sync_streams()
        rows = self._reset_rows_of(tensordict, self.N)
        size = self.obs_layout.size
        obs = np.zeros((self.N, size), np.float32) if self._obs is None else self._obs.copy()
        for i in rows:
            obs[i] = self._flat(self._envs[i].reset())
        self._obs = obs
        return self._pack(obs)

    def _step(self, tensordict):
        if self._envs is None:
            raise RuntimeError("ComposerLandingEnv: closed; call reset() to reopen it")
        action = as_actions(tensordict["action"].detach().cpu().numpy())
        obs = np.empty((self.N, self.obs_layout.size), np.float32)
        results = []
        for i, env in enumerate(self._envs):
            obs[i] = self._flat(env.step(action[i]))
            if env.task.result is None:   # dm_env began a new episode instead of a step
                raise RuntimeError(f"env row {i}: stepped after its episode ended; reset it "
                                   "first (env.reset, or rollout with auto_reset)")
            results.append(env.task.result)
        self._obs = obs

        def cat(get):
            return np.concatenate([get(r) for r in results])

        terms = {k: cat(lambda r: r.terms[k]) for k in self.reward_term_names}
        info = {k: cat(lambda r: r.info[k]) for k in DIAGNOSTIC_NAMES}
        return self._pack(obs, terms, info, cat(lambda r: r.reward),
                          cat(lambda r: r.terminated), cat(lambda r: r.truncated))

    def close(self, *, raise_if_closed: bool = True):
        if self._envs is not None:
            for env, rng in zip(self._envs, self.rngs):
                rng.set_state(env.random_state.get_state())      # kept for a reopen
                env.close()
            self._envs = None
            self._obs = None
        super().close(raise_if_closed=raise_if_closed)
