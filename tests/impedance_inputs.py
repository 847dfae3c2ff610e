"""Inputs of the classical law shared by its tests (test_impedance, test_studies): the PD's own
gains and random observations with chosen contact and clearance."""
import torch

from lunar_exp.sim import names as N
from lunar_exp.task import observations as O
from lunar_exp.task.control import PITCH

# The gains under which the law is the PD itself (the nominal posture).
IDENTITY = {"stiffness_scale": 1.0, "damping_scale": 1.0, "extension": 0.0, "retraction": 0.0,
            "retraction_start": 0.6, "attitude_gain": 0.0, "attitude_rate_gain": 0.0}


def observations(rng, n=5, contact=1.0, clearance=0.4):
    obs = torch.tensor(rng.normal(0.0, 0.05, (n, O.SIZE)), dtype=torch.float32)
    obs[:, O.LAYOUT["foot_contact"]] = contact
    obs[:, O.LAYOUT["clearance"]] = clearance
    return obs


def pitch_slots() -> list[int]:
    """Each leg's hip and knee pitch joint indices, leg-major (task/control.PITCH)."""
    assert list(PITCH) == [N.JOINTS.index(f"{leg}_{k}") for leg in N.LEGS
                           for k in ("hip_pitch", "knee_pitch")]
    return list(PITCH)
