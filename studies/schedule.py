"""Study tooling on top of the classical controller (not part of the platform): a clock of
control steps since each env's first foot contact, and the controller plus a time-varying
leg-length offset per leg, whose knots studies/oracle.py searches for one episode at a time
(studies/late_oracle.py and studies/touchdown_lengths.py build on both)."""
from __future__ import annotations

import numpy as np
import torch
from tensordict.nn import TensorDictModule

from lunar_exp.rl.models import OBS_KEY
from lunar_exp.sim import names as N
from lunar_exp.task import observations as O


class ContactClock:
    """Control steps since each env's first foot contact of the current episodes: call once per
    control step with that step's contact (B,) bool -> (B,) long, -1 before the first contact.
    restart() before each batch of episodes."""

    def __init__(self):
        self.restart()

    def restart(self) -> None:
        self.step, self.touchdown = 0, None

    def __call__(self, touched: torch.Tensor) -> torch.Tensor:
        if self.touchdown is None:
            self.touchdown = torch.full(touched.shape, -1, dtype=torch.long)
        first = (self.touchdown < 0) & touched
        self.touchdown = torch.where(first, torch.full_like(self.touchdown, self.step),
                                     self.touchdown)
        since = torch.where(self.touchdown < 0, -1, self.step - self.touchdown)
        self.step += 1
        return since


class ScheduledOffsets(TensorDictModule):
    """`base` (an ImpedancePolicy) plus a time-varying leg-length offset per leg and env: each
    leg's target lengthened by e(tau) m, piecewise linear over `knots` (s after that env's first
    foot contact; before it, the first knot's value) and zero from `end` on. Open-loop in the
    time since touchdown: studies/oracle.py searches its knots for one episode at a time.
    The offset is added to the law's (saturated) action and the sum saturated again. Call
    set_offsets before each batch of episodes (it restarts the clock)."""

    def __init__(self, base, knots, end: float, control_dt: float):
        if not all(a < b for a, b in zip([*knots, end], [*knots, end][1:])):
            raise ValueError(f"schedule knots {list(knots)} and end {end} must increase")
        super().__init__(self.act, in_keys=[OBS_KEY], out_keys=["action"])
        self.base = base
        self.times = torch.tensor([*knots, end], dtype=torch.float32)
        self.dt = control_dt
        self.clock = ContactClock()
        self.set_offsets(np.zeros((1, len(N.LEGS), len(knots))))

    def set_offsets(self, offsets) -> None:
        """offsets (B, 4, K) m, env b's legs' values at the K knots (B = 1: every env's);
        restarts the clock."""
        e = torch.as_tensor(np.asarray(offsets, dtype=np.float32))
        if e.ndim != 3 or e.shape[1:] != (len(N.LEGS), len(self.times) - 1):
            raise ValueError(f"offsets: shape {tuple(e.shape)}, expected "
                             f"(envs, {len(N.LEGS)}, {len(self.times) - 1})")
        self.values = torch.cat([e, torch.zeros_like(e[..., :1])], -1)     # (B, 4, K + 1)
        self.clock.restart()

    def offset(self, touched: torch.Tensor) -> torch.Tensor:
        """touched (B,) bool, this step's contact -> each leg's offset (B, 4), m."""
        since = self.clock(touched).clamp(min=0)          # steps; the first knot before contact
        tau = (since * self.dt).float()
        t = self.times
        j = (torch.searchsorted(t, tau, right=True) - 1).clamp(0, len(t) - 2)       # (B,)
        w = ((tau - t[j]) / (t[j + 1] - t[j])).clamp(0.0, 1.0)[:, None]
        values = self.values
        if values.shape[0] == 1:
            values = values.expand(len(tau), -1, -1)
        elif values.shape[0] != len(tau):
            raise ValueError(f"offsets for {values.shape[0]} envs, observations of {len(tau)}")
        rows = torch.arange(len(tau))
        v0, v1 = values[rows, :, j], values[rows, :, j + 1]                      # (B, 4)
        return v0 + w * (v1 - v0)

    def act(self, obs: torch.Tensor) -> torch.Tensor:
        b = self.base
        touched = O.split(obs)["foot_contact"].amax(-1) > 0
        e = self.offset(touched)
        action = b.act(obs)
        action[..., b.pitch] += b.ext * e.repeat_interleave(2, -1) / b.authority
        return action.clamp(-1.0, 1.0)
