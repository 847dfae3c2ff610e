"""The reference stepper: a dm_control composer Task over the lunar arena and robot.

The task calls the shared MDP (lunar_exp.task.landing) with a batch of one. PD targets are set
once per control step: MuJoCo's position actuators apply the PD at every physics substep."""
from __future__ import annotations

import numpy as np
from dm_control import composer
from dm_control.composer.observation import observable
from dm_env import specs

from lunar_exp.config import plain
from lunar_exp.sim import episode as E
from lunar_exp.sim import names as N
from lunar_exp.sim.robot import LunarQuadruped
from lunar_exp.sim.terrain import LunarTerrain
from lunar_exp.task.landing import OBSERVATIONS, LandingLogic
from lunar_exp.task.signals import SensorLayout


class LandingTask(composer.Task):
    def __init__(self, cfg, randomization=None):
        self._cfg = cfg
        # Plain copies of what each episode start reads (see lunar_exp.config.plain).
        self._rand = plain(randomization if randomization is not None else cfg.randomization)
        self._env_cfg, self._robot_cfg = plain(cfg.env), plain(cfg.robot)
        self._arena = LunarTerrain(cfg.env)
        self._robot = LunarQuadruped(cfg.robot)
        self._arena.add_free_entity(self._robot)
        self.set_timesteps(control_timestep=cfg.env.control_timestep,
                           physics_timestep=cfg.env.physics_timestep)
        self._substeps = round(cfg.env.control_timestep / cfg.env.physics_timestep)
        self.logic = None
        self.result = None
        self.episode = None
        # Zeros until the first episode: composer probes observables for their shapes.
        self._obs = {k: np.zeros((1, n), np.float32) for k, n in OBSERVATIONS.items()}
        self._task_observables = {
            name: observable.Generic(lambda physics, name=name: self._obs[name][0],
                                     update_interval=self._substeps)
            for name in OBSERVATIONS}
        for obs in self._task_observables.values():
            obs.enabled = True

    @property
    def root_entity(self):
        return self._arena

    @property
    def task_observables(self):
        return self._task_observables

    def action_spec(self, physics):
        return specs.BoundedArray((N.N_JOINTS,), np.float64, -1.0, 1.0, name="residual")

    def after_compile(self, physics, random_state):
        model = physics.model.ptr
        self.index = E.ModelIndex(model)
        self.layout = SensorLayout(model, self.index.prefix)
        self.calibration = E.calibrate_contact(model, self._cfg.robot)
        self.logic = LandingLogic(self._cfg, self.layout, batch=1)

    def initialize_episode(self, physics, random_state):
        model, data = physics.model.ptr, physics.data.ptr
        ep = E.sample_episode(self._rand, self._env_cfg, random_state)
        E.apply_episode(model, self.index, ep, self._robot_cfg, self._env_cfg.soil.damping_ratio,
                        self.calibration)
        E.place_robot(model, data, self.index, ep, self._robot_cfg)
        self.episode = ep
        self._obs = self.logic.reset(np.array([0]), np.array(data.sensordata)[None],
                                     ep.tilt[None], ep.rocks[None])
        self.result = None

    def before_step(self, physics, action, random_state):
        self._action = np.asarray(action, dtype=float)[None]
        targets = self.logic.joint_targets(self._action)[0]
        physics.data.ctrl[self.index.actuators] = E.motor_targets(targets, self.index)
        self._substep_sensors = []

    def after_substep(self, physics, random_state):
        self._substep_sensors.append(np.array(physics.data.sensordata))

    def after_step(self, physics, random_state):
        # A PhysicsError may cut the step short (even before its first substep): the missing
        # substeps read NaN, which the MDP reports as cause "physics".
        sd = np.full((self._substeps, physics.model.nsensordata), np.nan)
        if self._substep_sensors:
            sd[:len(self._substep_sensors)] = self._substep_sensors
        self.last_substep_sensors = sd          # (substeps, nsensordata), for analysis
        self.result = self.logic.step(self._action, sd[None])
        self._obs = self.result.obs

    def get_reward(self, physics):
        return float(self.result.reward[0])

    def should_terminate_episode(self, physics):
        return bool(self.result.terminated[0] or self.result.truncated[0])

    def get_discount(self, physics):
        return 0.0 if self.result.terminated[0] else 1.0


def make_composer_env(cfg, randomization=None, seed=None) -> composer.Environment:
    task = LandingTask(cfg, randomization)
    # The task counts control steps itself (400 exactly); a float time limit could give 401.
    return composer.Environment(task, time_limit=float("inf"), random_state=seed,
                                recompile_mjcf_every_episode=False, legacy_step=False,
                                strip_singleton_obs_buffer_dim=True,
                                raise_exception_on_physics_error=False)
