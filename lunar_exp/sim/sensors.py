"""The sensordata layout of a compiled model: sensor name -> slice (the model's fact; the task
reads its signals through it, lunar_exp.task.signals)."""
from __future__ import annotations

import numpy as np

from lunar_exp.sim import names as N


class SensorLayout:
    """Sensor name (without the robot prefix) -> slice of sensordata.

    `from_model` reads it off a compiled model; `from_table` builds the same layout from
    `names.sensors()` without MuJoCo (tests of the task use it; a test checks both agree)."""

    def __init__(self, slices: dict[str, slice]):
        self.slices = dict(slices)
        self.size = max((s.stop for s in self.slices.values()), default=0)
        self._index = {}          # names -> flat sensordata indices, built on first use

    @classmethod
    def from_model(cls, model, prefix: str = "") -> "SensorLayout":
        import mujoco

        slices = {}
        for i in range(model.nsensor):
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SENSOR, i) or ""
            if name.startswith(prefix):
                name = name[len(prefix):]
            adr, dim = int(model.sensor_adr[i]), int(model.sensor_dim[i])
            slices[name] = slice(adr, adr + dim)
        return cls(slices)

    @classmethod
    def from_table(cls, table=None) -> "SensorLayout":
        slices, adr = {}, 0
        for name, _kind, dim, _attrs in (table or N.sensors()):
            slices[name] = slice(adr, adr + dim)
            adr += dim
        return cls(slices)

    def __eq__(self, other):
        return isinstance(other, SensorLayout) and self.slices == other.slices

    def get(self, data: np.ndarray, name: str) -> np.ndarray:
        return data[..., self.slices[name]]

    def stack(self, data: np.ndarray, names) -> np.ndarray:
        """(..., len(names), dim) for sensors of equal dim; scalars come out (..., len(names)).
        One gather with cached indices: this runs for every group on every step."""
        names = tuple(names)
        idx = self._index.get(names)
        if idx is None:
            idx = np.stack([np.arange(self.slices[n].start, self.slices[n].stop) for n in names])
            idx = self._index[names] = idx[:, 0] if idx.shape[1] == 1 else idx
        return data[..., idx]
