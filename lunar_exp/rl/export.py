"""Export the trained actor as TorchScript: the flat observation -> action.

The file runs with plain torch (no lunar_exp, no torchrl): normalizer, MLP and the bounded
deterministic action (tanh of the mean) are all inside it; the observation layout is stored
in the file's extra files as JSON. The hidden layers keep the precision they were trained and
evaluated in (algo.matmul_dtype), so the file computes the evaluated policy."""
from __future__ import annotations

import json
from pathlib import Path

import torch
from torch import nn

from lunar_exp.task import observations as O


class DeterministicActor(nn.Module):
    def __init__(self, actor):
        super().__init__()
        seq = actor.module[0]                 # TensorDictSequential(encode, loc_scale)
        encoder = seq[0].module               # ObsEncoder
        mean_net = seq[1].module[0]           # MLP producing the pre-tanh mean
        self.register_buffer("mean", encoder.normalizer.mean.float().clone())
        self.register_buffer("std", encoder.normalizer.std.float().clone())
        self.normalized = bool(encoder.normalizer.count > 0)
        self.clip = float(encoder.normalizer.clip)
        self.net = mean_net

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = obs
        if self.normalized:
            x = ((obs - self.mean) / self.std).clamp(-self.clip, self.clip)
        return torch.tanh(self.net(x))


def export_actor(actor, path: Path, env_overrides=(), layout: O.ObservationLayout = O.PAPER) -> Path:
    """env_overrides (rl.checkpoint.meaning_overrides): what the actions mean, stored in the
    layout; on task.action.base=impedance the file is the residual alone, to be added to the
    controller's action with those gains, and on task.action.space=gains its output is the
    per-leg gain modulation (lunar_exp.rl.impedance.GainModulation). layout: the observation
    the actor reads (its config's task.observation: observations.layout_of), recorded too."""
    # Traced, not scripted: torchrl's MLP takes *inputs, which TorchScript cannot compile.
    # Every op is batch-agnostic, so the trace serves any batch size.
    example = torch.zeros(2, layout.size)
    module = torch.jit.trace(DeterministicActor(actor).eval(), example)
    action_size = int(module(example).shape[-1])
    meta = {"observations": [[k, n] for k, n in layout.sizes.items()], "action_size": action_size,
            "action_bounds": [-1.0, 1.0], "env_overrides": list(env_overrides)}
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    torch.jit.save(module, str(tmp), _extra_files={"layout.json": json.dumps(meta)})
    tmp.replace(path)
    return path
