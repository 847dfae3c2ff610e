"""The studies (studies/) and the paper's experiments (experiments/): the study tooling
(studies/schedule.py) and a smoke run of every script, end to end on a tiny budget, writing
into a temporary folder (never into the committed results)."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from lunar_exp.config import compose
from lunar_exp.rl.impedance import ImpedancePolicy
from lunar_exp.sim import names as N
from lunar_exp.task import observations as O

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = "policies/residual_rollout32k.pt"        # the shipped default policy
IDENTITY = {"stiffness_scale": 1.0, "damping_scale": 1.0, "extension": 0.0, "retraction": 0.0,
            "retraction_start": 0.6, "attitude_gain": 0.0, "attitude_rate_gain": 0.0}


@pytest.fixture(scope="module")
def cfg():
    return compose(["policy=impedance"], config_name="evaluate")


def _obs(rng, n=5, contact=1.0, clearance=0.4):
    obs = torch.tensor(rng.normal(0.0, 0.05, (n, O.SIZE)), dtype=torch.float32)
    obs[:, O.LAYOUT["foot_contact"]] = contact
    obs[:, O.LAYOUT["clearance"]] = clearance
    return obs


def _pitch_slots():
    return [N.JOINTS.index(f"{leg}_{k}") for leg in N.LEGS for k in ("hip_pitch", "knee_pitch")]


def _provenance(path: Path) -> dict:
    from lunar_exp.results import read_provenance

    prov = read_provenance(path)
    assert prov is not None, f"{path}: no provenance"
    assert prov["status"] == "current"
    assert prov["date"] and prov["command"]
    return prov


def _result(out: Path, name: str) -> dict:
    """OUT/NAME.json, after checking that it and NAME.md carry their provenance."""
    _provenance(out / f"{name}.md")
    _provenance(out / f"{name}.json")
    return json.loads((out / f"{name}.json").read_text())


# ------------------------------------------------------------------ the study tooling

def test_the_contact_clock_counts_from_each_env_s_first_contact():
    from studies.schedule import ContactClock

    clock = ContactClock()
    seen = [clock(torch.tensor(t)) for t in ([False, False], [True, False], [False, False],
                                              [False, True], [True, True])]
    assert torch.stack(seen).tolist() == [[-1, -1], [0, -1], [1, -1], [2, 0], [3, 1]]
    clock.restart()
    assert clock(torch.tensor([False, True])).tolist() == [-1, 0]


def test_a_schedule_offsets_each_leg_from_its_first_contact(cfg):
    """ScheduledOffsets: no offset is the law itself; an offset follows its knots in the time
    since that env's first contact (the first knot's value before it, zero from `end` on) and
    lengthens only its leg, as the law's extension would."""
    from studies.schedule import ScheduledOffsets

    dt, knots, end = 0.02, (0.0, 0.04, 0.1), 0.2
    base = ImpedancePolicy(cfg, IDENTITY)                    # acts 0: the offset alone shows
    sched = ScheduledOffsets(base, knots, end, dt)
    rng = np.random.default_rng(3)
    obs = [_obs(rng, n=2, contact=0.0) for _ in range(3)] + [_obs(rng, n=2) for _ in range(10)]
    for o in obs:
        assert torch.equal(sched.act(o), base.act(o))
    e = np.zeros((2, 4, 3))
    e[0, 1] = [0.01, 0.02, -0.01]                   # env 0, leg 1
    e[1, 3] = [0.0, 0.03, 0.0]                      # env 1, leg 3
    sched.set_offsets(e)
    obs[1][1, O.LAYOUT["foot_contact"]] = 1.0         # env 1 touches at step 1, env 0 at step 3
    ext = base.ext.reshape(4, 2) / base.authority
    s = torch.tensor(_pitch_slots()).reshape(4, 2)
    for k, o in enumerate(obs):
        a = sched.act(o)
        for env, leg, touch in ((0, 1, 3), (1, 3, 1)):
            tau = max(k - touch, 0) * dt
            want = np.interp(tau, [*knots, end], [*e[env, leg], 0.0])
            torch.testing.assert_close(a[env, s[leg]], ext[leg] * want, rtol=1e-5, atol=1e-6)
            others = [i for i in range(4) if i != leg]
            assert torch.all(a[env, s[others]] == 0)
    with pytest.raises(ValueError, match="offsets"):
        sched.set_offsets(np.zeros((2, 4, 4)))
    with pytest.raises(ValueError, match="increase"):
        ScheduledOffsets(base, (0.0, 0.1), 0.05, dt)


def test_the_study_tooling_left_the_package():
    import lunar_exp.rl.impedance as impedance

    assert not hasattr(impedance, "ScheduledOffsets")
    assert not hasattr(impedance, "ContactClock")
