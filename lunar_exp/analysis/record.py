"""Record one episode on the composer (reference) env at physics-substep resolution."""
from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type, step_mdp

from lunar_exp.envs.torchrl_env import ComposerLandingEnv
from lunar_exp.sim import names as N
from lunar_exp.sim.robot_params import body_mass
from lunar_exp.task.geometry import quat_to_mat
from lunar_exp.sim.sensors import SensorLayout


@dataclass
class Recording:
    layout: SensorLayout
    sensordata: np.ndarray        # (T * S, nsensordata), one row per physics substep
    info: dict                    # per control step: name -> (T,)
    dt: float                     # physics timestep
    substeps: int
    body_mass: float
    gravity: float
    gear_ratio: float
    contact_threshold: float
    qpos: np.ndarray | None = None            # (T * S, nq), one row per physics substep
    model: mujoco.MjModel | None = None       # as the episode edited it (terrain, rocks)
    episode: object | None = None             # the drawn sim.episode.Episode
    torso: int | None = None                  # the torso's body id in `model`
    lin_acc: np.ndarray | None = None         # (T * S,) the task's impact measure per substep

    def sensor(self, name) -> np.ndarray:
        return self.layout.get(self.sensordata, name)

    def stack(self, names) -> np.ndarray:
        return self.layout.stack(self.sensordata, names)

    @property
    def time(self) -> np.ndarray:
        return (np.arange(len(self.sensordata)) + 1) * self.dt

    def attitude_deg(self) -> np.ndarray:
        """(T*S, 3) pitch, roll, yaw (ZYX Euler angles, world frame) in degrees."""
        r = quat_to_mat(self.sensor(N.S_QUAT))
        yaw = np.arctan2(r[:, 1, 0], r[:, 0, 0])
        pitch = -np.arcsin(np.clip(r[:, 2, 0], -1, 1))
        roll = np.arctan2(r[:, 2, 1], r[:, 2, 2])
        return np.degrees(np.stack([pitch, roll, yaw], -1))


@torch.no_grad()
def record_episode(cfg, policy, randomization=None, seed: int = 0, max_steps=None,
                   purpose: str = "train", stream: int = 0) -> Recording:
    """The episode of stream (seed, purpose, stream) (lunar_exp.seeding): with purpose="eval",
    episode `stream` of an evaluation with that seed, on the reference stepper."""
    env = ComposerLandingEnv(cfg, randomization=randomization, seed=seed, purpose=purpose,
                             first_stream=stream)
    task = env.task
    td = env.reset()
    model = copy.deepcopy(env.physics.model.ptr)
    rows, qpos, infos, lin = [], [], [], []
    limit = max_steps or int(cfg.env.episode_steps)
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(limit):
            td = env.step(policy(td))
            rows.append(task.last_substep_sensors)
            qpos.append(task.last_substep_qpos)
            infos.append(task.result.info)
            lin.append(task.logic.substep_lin_acc[0].copy())
            if td["next", "done"].item():
                break
            td = step_mdp(td)
    info = {k: np.concatenate([i[k] for i in infos]) for k in infos[0]}
    rec = Recording(layout=task.compiled.layout, sensordata=np.concatenate(rows), info=info,
                    dt=cfg.env.physics_timestep, substeps=task.logic.substeps,
                    body_mass=body_mass(cfg.robot, task.episode.total_mass),
                    gravity=cfg.env.gravity, gear_ratio=cfg.robot.gear_ratio,
                    contact_threshold=cfg.task.observation.contact_force_threshold,
                    qpos=np.concatenate(qpos), model=model, episode=task.episode,
                    torso=task.compiled.index.torso, lin_acc=np.concatenate(lin))
    env.close()
    return rec
