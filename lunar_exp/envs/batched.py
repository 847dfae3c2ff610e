"""The fast stepper: N copies of the composer task's compiled model stepped in C threads.

`mujoco.rollout` steps all envs for one control step (the 10 substeps) with the PD targets
held, and returns every substep's sensordata, so peaks over substeps come for free. Episode
sampling, model edits and initial states are the composer task's functions; the MDP is the
same `LandingLogic`, called with a batch of N. Equivalence with the composer path is a test.
"""
from __future__ import annotations

import copy
import os

import mujoco
import mujoco.rollout
import numpy as np
import torch
from tensordict import TensorDict

from lunar_exp.config import plain
from lunar_exp.envs.torchrl_env import LandingEnvBase
from lunar_exp.sim import episode as E
from lunar_exp.task.landing import LandingLogic, StepResult

_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


class BatchedLandingEnv(LandingEnvBase):
    def __init__(self, cfg, num_envs: int, randomization=None, seed: int | None = None,
                 nthread: int | None = None, device="cpu"):
        from lunar_exp.envs.composer_env import make_composer_env

        super().__init__(device=device, batch_size=torch.Size([num_envs]))
        self.cfg = cfg
        # Plain copies of what each reset reads (see lunar_exp.config.plain).
        self.rand = plain(randomization if randomization is not None else cfg.randomization)
        self._env_cfg, self._robot_cfg = plain(cfg.env), plain(cfg.robot)
        ref = make_composer_env(cfg)                  # compile exactly the composer model
        task = ref.task
        base = ref.physics.model.ptr
        self.index, self.layout, self.calibration = task.index, task.layout, task.calibration
        self.models = [copy.deepcopy(base) for _ in range(num_envs)]
        ref.close()
        self.N = num_envs
        self.nthread = nthread or min(os.cpu_count() or 1, num_envs)
        self.datas = [mujoco.MjData(self.models[0]) for _ in range(self.nthread)]
        self._scratch = mujoco.MjData(self.models[0])
        self._runner = mujoco.rollout.Rollout(nthread=self.nthread)
        self.substeps = round(cfg.env.control_timestep / cfg.env.physics_timestep)
        self.nstate = mujoco.mj_stateSize(self.models[0], _STATE)
        self.state = np.zeros((num_envs, self.nstate))
        self.ctrl = np.zeros((num_envs, 1, self.models[0].nu))
        self._out_state = np.zeros((num_envs, self.substeps, self.nstate))
        self._out_sens = np.zeros((num_envs, self.substeps, self.models[0].nsensordata))
        self.logic = LandingLogic(cfg, self.layout, batch=num_envs)
        self.episodes = [None] * num_envs
        self._obs = None
        self._make_specs(self.logic.reward_fn.terms)
        self._set_seed(seed)

    # ---- TorchRL -------------------------------------------------------------------------
    def _set_seed(self, seed: int | None):
        # Env i draws from RandomState(seed + i): env 0 matches a composer env seeded `seed`.
        self.rngs = [np.random.RandomState(None if seed is None else seed + i) for i in range(self.N)]

    def _reset(self, tensordict=None, **kwargs):
        mask = None if tensordict is None else tensordict.get("_reset", None)
        rows = np.arange(self.N) if mask is None else \
            np.flatnonzero(mask.reshape(self.N).cpu().numpy())
        if self._obs is None:
            self.reset_all()
        else:
            self.reset_rows(rows)
        out = self._pack(self._obs)
        z = torch.zeros(self.N, 1, dtype=torch.bool)
        out.update(done=z, terminated=z.clone(), truncated=z.clone())
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    def _reset_rows(self, rows: np.ndarray) -> dict:
        d = self._scratch
        sens = np.empty((len(rows), self.models[0].nsensordata))
        tilts, rocks = [], []
        for k, i in enumerate(rows):
            m = self.models[i]
            ep = E.sample_episode(self.rand, self._env_cfg, self.rngs[i])
            E.apply_episode(m, self.index, ep, self._robot_cfg, self._env_cfg.soil.damping_ratio,
                            self.calibration)
            E.place_robot(m, d, self.index, ep, self._robot_cfg)
            mujoco.mj_getState(m, d, self.state[i], _STATE)
            sens[k] = d.sensordata
            self.ctrl[i, 0] = d.ctrl
            self.episodes[i] = ep
            tilts.append(ep.tilt)
            rocks.append(ep.rocks)
        return self.logic.reset(rows, sens, np.stack(tilts), np.stack(rocks))

    def _step(self, tensordict):
        r = self.advance(tensordict["action"].detach().cpu().numpy())
        out = self._pack(r.obs, r.terms, r.info)
        term = torch.as_tensor(r.terminated)[:, None]
        trunc = torch.as_tensor(r.truncated)[:, None]
        out.update(reward=torch.as_tensor(r.reward, dtype=torch.float32)[:, None],
                   done=term | trunc, terminated=term, truncated=trunc)
        return TensorDict(out, batch_size=self.batch_size, device=self.device)

    # ---- numpy core (the TorchRL methods above and lunar_exp.rl.collect use it) ----------
    def advance(self, action: np.ndarray) -> StepResult:
        """One control step of every env: action (N, 12) in [-1, 1] -> the MDP's StepResult.
        Finished envs are not reset here (see reset_rows)."""
        targets = self.logic.joint_targets(np.asarray(action, dtype=np.float64))
        self.ctrl[:, 0, self.index.actuators] = E.motor_targets(targets, self.index)
        control = np.repeat(self.ctrl, self.substeps, axis=1)   # targets held for the step
        state, sens = self._out_state, self._out_sens
        self._runner.rollout(self.models, self.datas, self.state, control, nstep=self.substeps,
                             skip_checks=True, state=state, sensordata=sens)
        # MuJoCo resets a diverged MjData to qpos0 and carries on: time jumping back is the
        # tell-tale. Report such envs to the MDP as non-finite readings (cause "physics").
        elapsed = state[:, -1, 0] - self.state[:, 0]
        diverged = np.abs(elapsed - self.substeps * self.models[0].opt.timestep) > 1e-9
        if diverged.any():
            sens = sens.copy()
            sens[diverged] = np.nan
        self.state[:] = state[:, -1]
        r = self.logic.step(action, sens)
        self._obs = r.obs
        return r

    def reset_all(self) -> dict:
        """Start new episodes in every env; returns their observations."""
        self._obs = self._reset_rows(np.arange(self.N))
        return self._obs

    def reset_rows(self, rows: np.ndarray) -> dict:
        """Start new episodes in `rows`; returns the whole batch's current observations."""
        if len(rows):
            obs = self._reset_rows(rows)
            # A fresh dict of fresh arrays: the last step's arrays were handed out (as tensors
            # sharing their memory) and hold the terminal observations.
            self._obs = {k: v.copy() for k, v in self._obs.items()}
            for k, v in obs.items():
                self._obs[k][rows] = v
        return self._obs

    def close(self, *, raise_if_closed: bool = True):
        if getattr(self, "_runner", None) is not None:
            self._runner.close()
            self._runner = None
        super().close(raise_if_closed=raise_if_closed)
