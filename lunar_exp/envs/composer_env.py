"""The reference stepper: a dm_control composer Task over the lunar arena and robot.

The task calls the shared MDP (lunar_exp.task.landing) with a batch of one. PD targets are set
once per control step: MuJoCo's position actuators apply the PD at every physics substep. The
observables read the physics: after `physics.forward()` they show the current state (the step
statistics, the episode peaks and the step's mean foot force, are the task's own state)."""
from __future__ import annotations

import numpy as np
from dm_control import composer
from dm_control.composer.observation import observable
from dm_env import specs

from lunar_exp import seeding
from lunar_exp.config import plain
from lunar_exp.sim import episode as E
from lunar_exp.sim.model import build_arena, describe
from lunar_exp.task import observations as O
from lunar_exp.task.action import action_size, as_actions
from lunar_exp.task.landing import LandingLogic


class LandingTask(composer.Task):
    def __init__(self, cfg, randomization=None, boundary=None):
        self._cfg = cfg
        # Plain copies of what each episode start reads (see lunar_exp.config.plain).
        self._rand = plain(randomization if randomization is not None else cfg.randomization)
        self._boundary = boundary      # sim/episode.training_boundary
        self._env_cfg, self._robot_cfg = plain(cfg.env), plain(cfg.robot)
        self._arena = build_arena(cfg)
        self.set_timesteps(control_timestep=cfg.env.control_timestep,
                           physics_timestep=cfg.env.physics_timestep)
        self.compiled = self.logic = self.result = self.episode = None
        layout = O.layout_of(cfg.task.observation)
        self._obs_key, self._obs = None, np.zeros((1, layout.size), np.float32)
        self._version = 0            # bumped by every episode start and step of the task state
        self._task_observables = {
            name: observable.Generic(lambda physics, s=s: self._observe(physics)[0, s])
            for name, s in layout.slices.items()}
        for obs in self._task_observables.values():
            obs.enabled = True

    def diagnostics(self) -> dict:
        """The last step's diagnostics (task/landing.DIAGNOSTICS: cause, success, episode
        peaks, phase, ...) as plain Python values, for dm_env users: `env.task.diagnostics()`.
        Empty before the first step of an episode."""
        if self.result is None:
            return {}
        return {k: np.asarray(v)[0].item() for k, v in self.result.info.items()}

    def reward_terms(self) -> dict:
        """The last step's reward terms (conf/reward), name -> value; empty before a step."""
        if self.result is None:
            return {}
        return {k: float(np.asarray(v)[0]) for k, v in self.result.terms.items()}

    @property
    def root_entity(self):
        return self._arena

    @property
    def task_observables(self):
        return self._task_observables

    def action_spec(self, physics):
        return specs.BoundedArray((action_size(self._cfg),), np.float64, -1.0, 1.0, name="action")

    def after_compile(self, physics, random_state):
        self.compiled = describe(physics.model.ptr, self._cfg)
        self.logic = LandingLogic(self._cfg, self.compiled.layout, batch=1, legs=self.compiled.legs)

    def _observe(self, physics) -> np.ndarray:
        """(1, size) observations of the current physics state; composer probes observables
        for their shapes before the first episode, when they read zeros."""
        if self.episode is None:
            return self._obs
        sd = physics.data.sensordata
        key = (self._version, sd.tobytes())
        if key != self._obs_key:
            self._obs = self.logic.observe_now(np.array([0]), np.array(sd)[None])
            self._obs_key = key
        return self._obs

    def initialize_episode(self, physics, random_state):
        c = self.compiled
        self.episode = E.start_episode(physics.model.ptr, physics.data.ptr, c.index,
                                       c.calibration, self._rand, self._env_cfg,
                                       self._robot_cfg, random_state, self._boundary)
        self.logic.reset(np.array([0]), np.array(physics.data.sensordata)[None], [self.episode])
        self._version += 1
        self.result = None

    def before_step(self, physics, action, random_state):
        self._action = as_actions(action)[None]
        targets = self.logic.joint_targets(self._action)[0]
        physics.data.ctrl[self.compiled.index.actuators] = E.motor_targets(targets, self.compiled.index)
        physics.data.qacc_warmstart[:] = 0.0   # a cold solver start, as the batched stepper's
        self._substep_sensors, self._substep_qpos = [], []

    def after_substep(self, physics, random_state):
        self._substep_sensors.append(np.array(physics.data.sensordata))
        self._substep_qpos.append(np.array(physics.data.qpos))

    def after_step(self, physics, random_state):
        # A PhysicsError may cut the step short (even before its first substep): the missing
        # substeps read NaN, which the MDP reports as cause "physics".
        sd = np.full((self.compiled.substeps, physics.model.nsensordata), np.nan)
        if self._substep_sensors:
            sd[:len(self._substep_sensors)] = self._substep_sensors
        self.last_substep_sensors = sd          # (substeps, nsensordata), for analysis
        qpos = np.full((self.compiled.substeps, physics.model.nq), np.nan)
        if self._substep_qpos:
            qpos[:len(self._substep_qpos)] = self._substep_qpos
        self.last_substep_qpos = qpos           # (substeps, nq), for videos
        self.result = self.logic.step(self._action, sd[None])
        self._version += 1

    def get_reward(self, physics):
        return float(self.result.reward[0])

    def should_terminate_episode(self, physics):
        return bool(self.result.terminated[0] or self.result.truncated[0])

    def get_discount(self, physics):
        return 0.0 if self.result.terminated[0] else 1.0


def make_composer_env(cfg, randomization=None, seed: int | None = 0, index: int = 0,
                      purpose: str = "train") -> composer.Environment:
    """One composer environment. Its episodes come from the stream (seed, purpose, index) of
    lunar_exp.seeding: env `index` of a batched env with the same seed draws the same ones.
    seed=None: fresh entropy. A training stream draws cfg.train_boundary's boundary episodes."""
    task = LandingTask(cfg, randomization, E.training_boundary(cfg, purpose))
    rng = np.random.RandomState() if seed is None else seeding.stream(seed, index, purpose)
    # The task counts control steps itself (400 exactly); a float time limit could give 401.
    return composer.Environment(task, time_limit=float("inf"), random_state=rng,
                                recompile_mjcf_every_episode=False, legacy_step=False,
                                strip_singleton_obs_buffer_dim=True,
                                raise_exception_on_physics_error=False)
