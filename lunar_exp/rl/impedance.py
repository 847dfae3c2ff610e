"""policy=impedance: the classical law of lunar_exp.task.control as a deterministic policy,
observation -> action. The law lives in the task (the residual policy's base runs the same
one inside the stepper); this module only feeds it a terrain-frame observation.
"""
from __future__ import annotations

import torch
from tensordict.nn import TensorDictModule

from lunar_exp.rl.models import OBS_KEY
from lunar_exp.task import control as C
from lunar_exp.task.observations import layout_of


class ImpedancePolicy(TensorDictModule):
    """observation -> action of the impedance law; `gains` maps GAINS to numbers (or (B,)
    sequences: env b of a batch of B gets its own). `legs`: a built model's LegGeometry (else
    the model is built once here)."""

    def __init__(self, cfg, gains, legs=None):
        if cfg.task.observation.frame != "terrain":
            raise ValueError(f"policy=impedance reads the terrain-frame observation; "
                             f"task.observation.frame={cfg.task.observation.frame}")
        if legs is None:
            from lunar_exp.sim.model import build_model
            legs = build_model(cfg).legs
        self.control = C.ImpedanceLaw(legs, cfg.robot, cfg.task.action.scale_deg)
        self.layout = layout_of(cfg.task.observation)
        self.set_gains(gains)
        c = self.control
        self.pitch = torch.as_tensor(C.PITCH)
        self.ext = torch.from_numpy(c.ext)                # (8,) rad per m, per pitch slot
        self.hips = torch.from_numpy(c.hips)              # (4, 2) x, y
        self.kd_over_kp, self.authority = c.kd_over_kp, c.authority
        super().__init__(self.act, in_keys=[OBS_KEY], out_keys=["action"])

    def set_gains(self, gains) -> None:
        """New gains for the same robot (a tuning search re-uses the kinematics)."""
        self.gains = C.check_gains(gains)

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        return self.law(obs, self.gains)

    def law(self, obs: torch.Tensor, g: dict) -> torch.Tensor:
        """The action of gains `g` (task.control.check_gains' form) on observations (..., D)."""
        flat = obs.detach().cpu().numpy().reshape(-1, obs.shape[-1])
        view = C.ControllerView.from_observation(self.layout.split(flat))
        action = self.control(view, g)
        return torch.from_numpy(action).reshape(*obs.shape[:-1], -1).to(obs.dtype)
