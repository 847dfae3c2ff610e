"""Fixed-length rollouts of the batched env written straight into preallocated arrays.

torchrl's `Collector` builds, copies and reshapes a TensorDict of ~110 entries on every control
step; with the paper's 16 envs that plumbing costs more than the physics. `BatchedCollector`
steps the env's numpy core (`BatchedLandingEnv.advance` / `reset_rows`) and calls the policy's
module on plain tensors, and yields batches with the entries and layout the `Collector` yields
(root observations and policy outputs, ("next", ...) observations, reward, done flags, reward
terms and diagnostics, ("collector", "traj_ids"); shape [num_envs, T]), so PPO, GAE and the
episode tracker take either. tests/test_collect.py checks the two give the same batches.
"""
from __future__ import annotations

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.envs.utils import ExplorationType, set_exploration_type

from lunar_exp.envs.batched import BatchedLandingEnv
from lunar_exp.envs.torchrl_env import DIAGNOSTIC_NAMES, diagnostics_array, terms_array
from lunar_exp.task.landing import CRITIC_STATE


def buffer_shapes(obs_size: int, n_terms: int) -> dict:
    """What a rollout stores per env and step: name -> (shape, dtype); "next/..." are the
    step's outcomes."""
    f4 = np.float32
    return {"observation": ((obs_size,), f4), "critic_state": ((len(CRITIC_STATE),), f4),
            "next/observation": ((obs_size,), f4), "next/reward": ((1,), f4),
            "next/terminated": ((1,), bool), "next/truncated": ((1,), bool),
            "next/reward_terms": ((n_terms,), f4),
            "next/diagnostics": ((len(DIAGNOSTIC_NAMES),), f4),
            "next/critic_state": ((len(CRITIC_STATE),), f4)}


def step_bytes(obs_size: int, n_terms: int, action_size: int) -> int:
    """Bytes a rollout holds per env and step: its buffers, the policy's outputs (loc, scale,
    action, log-prob) and the trajectory id. A batch of N envs x T steps holds N x T x this
    before the update copies any of it."""
    buffers = sum(int(np.prod(shape)) * np.dtype(dtype).itemsize
                  for shape, dtype in buffer_shapes(obs_size, n_terms).values())
    return buffers + 4 * (3 * action_size + 1) + 8


class CollectionInterrupted(Exception):
    """The collector's `interrupt` fired within a batch; the partial batch is dropped."""


class BatchedCollector:
    """Iterates over [num_envs, frames_per_batch / num_envs] batches until total_frames.

    policy: a TensorDictModule whose module maps its in_keys ("observation" or named slices of
    it, in order) to its out_keys, e.g. `lunar_exp.rl.models.sampling_policy(actor)`. Parameters are shared,
    so `update_policy_weights_` has nothing to do. interrupt: called before every control step;
    once it returns True the iteration raises CollectionInterrupted (a stop request then waits
    for one step, not for a whole batch)."""

    def __init__(self, env: BatchedLandingEnv, policy, frames_per_batch: int, total_frames: int,
                 exploration_type: ExplorationType = ExplorationType.RANDOM, interrupt=None):
        n = env.batch_size[0]
        if frames_per_batch % n:
            raise ValueError(f"frames_per_batch={frames_per_batch} is not a multiple of "
                             f"num_envs={n}")
        self.env, self.policy = env, policy
        self.N, self.T = n, frames_per_batch // n
        self.total_frames = total_frames
        self.exploration_type = exploration_type
        self.interrupt = interrupt
        self.in_keys, self.out_keys = list(policy.in_keys), list(policy.out_keys)
        self.layout = env.obs_layout
        unknown = [k for k in self.in_keys if k != "observation" and k not in self.layout.slices]
        if unknown:
            raise ValueError(f"policy in_keys {unknown} are not observations of the env")
        self.term_names = list(env.reward_term_names)
        self._obs = None                  # observations of the next step; None: reset first
        self._critic = None               # their critic state (task/landing.CRITIC_STATE)
        self._traj = np.arange(n)

    def update_policy_weights_(self):
        pass

    def shutdown(self):
        self.env.close(raise_if_closed=False)

    def __iter__(self):
        frames = 0
        while frames < self.total_frames:
            batch = self.rollout(self.T)
            frames += batch.numel()
            yield batch

    def _buffers(self, T: int):
        """numpy arrays [N, T, ...] (cheap per-step writes; wrapped as tensors without a copy)."""
        shapes = buffer_shapes(self.layout.size, len(self.term_names))
        arrays = {k: np.empty((self.N, T, *shape), dtype=dtype) for k, (shape, dtype) in shapes.items()}
        nxt = {k[5:]: v for k, v in arrays.items() if k.startswith("next/")}
        return arrays["observation"], arrays["critic_state"], nxt

    def rollout(self, steps: int, until_all_done: bool = False) -> TensorDict:
        """The next `steps` steps of every env, [N, steps]; with until_all_done, it stops early
        at the step by which every env has finished at least one episode."""
        if self._obs is None:
            self._obs = self.env.reset_all()
            self._critic = self.env.critic_state()
        with torch.no_grad(), set_exploration_type(self.exploration_type):
            return self._rollout(steps, until_all_done)

    def _rollout(self, T: int, until_all_done: bool) -> TensorDict:
        env, N = self.env, self.N
        obs_buf, critic_buf, nxt = self._buffers(T)
        finished = np.zeros(N, dtype=bool)
        outs, traj = None, np.empty((N, T), dtype=np.int64)
        module = self.policy.module
        for t in range(T):
            if self.interrupt is not None and self.interrupt():
                raise CollectionInterrupted(f"interrupted at step {t} of {T}")
            obs_buf[:, t] = self._obs
            critic_buf[:, t] = self._critic
            flat = torch.from_numpy(self._obs)
            named = {"observation": flat, **self.layout.split(flat)}
            result = module(*(named[k] for k in self.in_keys))
            result = result if isinstance(result, tuple) else (result,)
            if outs is None:
                outs = {k: torch.empty(N, T, *v.shape[1:], dtype=v.dtype)
                        for k, v in zip(self.out_keys, result)}
            for k, v in zip(self.out_keys, result):
                outs[k][:, t] = v
            traj[:, t] = self._traj
            r = env.advance(outs["action"][:, t].numpy())
            nxt["observation"][:, t] = r.obs
            nxt["reward"][:, t, 0] = r.reward
            nxt["terminated"][:, t, 0] = r.terminated
            nxt["truncated"][:, t, 0] = r.truncated
            nxt["reward_terms"][:, t] = terms_array(r.terms, self.term_names)
            nxt["diagnostics"][:, t] = diagnostics_array(r.info)
            after = env.critic_state()             # a fresh array
            nxt["critic_state"][:, t] = after
            done = np.flatnonzero(r.terminated | r.truncated)
            self._obs = env.reset_rows(done)
            self._critic = env.critic_state() if len(done) else after   # a reset changes it
            if len(done):                      # numbered as the Collector numbers them
                start = int(self._traj.max()) + 1
                self._traj[done] = np.arange(start, start + len(done))
            finished[done] = True
            if until_all_done and finished.all():
                T = t + 1
                break
        if T < obs_buf.shape[1]:
            obs_buf, outs = obs_buf[:, :T], {k: v[:, :T] for k, v in outs.items()}
            critic_buf = critic_buf[:, :T]
            nxt = {k: v[:, :T] for k, v in nxt.items()}
            traj = traj[:, :T]
        tensors = {k: torch.from_numpy(v) for k, v in nxt.items()}
        tensors["done"] = tensors["terminated"] | tensors["truncated"]
        tensors.update(self.layout.split(tensors["observation"]))
        root_obs = torch.from_numpy(obs_buf)
        false = torch.zeros(N, T, 1, dtype=torch.bool)
        root = {"observation": root_obs, **self.layout.split(root_obs), **outs,
                "critic_state": torch.from_numpy(critic_buf),
                "done": false, "terminated": false.clone(), "truncated": false.clone(),
                "next": tensors, "collector": {"traj_ids": torch.from_numpy(traj)}}
        if not env.with_critic_state:          # the env's outputs, as TorchRL's Collector's
            del root["critic_state"], tensors["critic_state"]
        return TensorDict(root, batch_size=[N, T])


def evaluate_rollout(env: BatchedLandingEnv, policy, max_steps: int) -> TensorDict:
    """Deterministic episodes from a fresh reset of every env, stopping once each has finished
    one (or after max_steps): what `env.rollout(max_steps, policy, auto_reset=True,
    break_when_any_done=False)` returns, up to that step."""
    col = BatchedCollector(env, policy, env.batch_size[0], env.batch_size[0],
                           exploration_type=ExplorationType.DETERMINISTIC)
    return col.rollout(max_steps, until_all_done=True)
