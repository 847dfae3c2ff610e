"""The TC1 identification (experiments/identify_tc1.py): its objective, and that conf/ carries
the values it fitted."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from experiments import identify_tc1 as ident
from lunar_exp.config import compose

ROOT = Path(__file__).resolve().parent.parent
RESULT = ROOT / "experiments" / "results" / "identification_tc1.json"


def test_conf_carries_the_identified_values():
    """conf/ is the model the committed identification fitted: its fixed model choices and
    every value it fitted."""
    result = json.loads(RESULT.read_text())
    cfg = compose([])
    for override in result.get("model", []):
        key, value = override.split("=", 1)
        assert str(OmegaConf.select(cfg, key)).lower() == value.lower(), key
    for key, value in result["fitted"].items():
        assert OmegaConf.select(cfg, key) == pytest.approx(value, abs=1e-3), key


def test_the_paper_s_values_are_not_among_the_unknowns():
    given = {"robot.pd.kp", "robot.pd.kd", "robot.pd.torque_limit", "robot.spring.stiffness",
             "robot.spring.free_length", "robot.leg.thigh_length", "robot.leg.shank_length",
             "robot.leg.foot_mass", "robot.total_mass"}
    assert not given & set(ident.UNKNOWNS)
    lo, hi, _ = ident.UNKNOWNS["env.soil.stiffness_modulus"]
    assert (lo, hi) == (840.0, 2800.0)                       # the soil table's range


def test_gear_ratio_and_loss():
    hw = ident.targets()
    exact = {"speed": hw["speed"] / 120.0, "torque": hw["torque"], "wrench": hw["wrench"],
             "lever": hw["lever"], "touchdowns": hw["touchdowns"], "rest_speed": 0.001}
    g = ident.gear_ratio(exact, hw)
    assert g == pytest.approx(120.0)
    assert ident.loss(ident.scaled(exact, g), hw) == pytest.approx(0.0, abs=1e-12)
    # 20 % too little torque everywhere: joint-torque targets (leg means) of weight 1, 1, 0.25
    weak = {**ident.scaled(exact, g), "torque": hw["torque"] * 0.8}
    assert ident.loss(weak, hw) == pytest.approx(2.25 * math.log(0.8) ** 2)
    # the gear ratio comes from the pitch joints alone: a hip roll twice as fast leaves it
    roll = exact["speed"].copy()
    roll[:, 0] *= 2.0
    assert ident.gear_ratio({**exact, "speed": roll}, hw) == pytest.approx(120.0)
    # feet hopping twice as often as the hardware's most pay log(2)^2; fewer pay nothing
    hops = {**ident.scaled(exact, g), "touchdowns": 2 * hw["touchdowns"]}
    assert ident.loss(hops, hw) == pytest.approx(math.log(2) ** 2)
    settled = {**ident.scaled(exact, g), "touchdowns": 1}
    assert ident.loss(settled, hw) == pytest.approx(0.0, abs=1e-12)
    # a stance whose feet never touch (the body lands first) is scored, not a math error
    assert np.isfinite(ident.loss({**settled, "touchdowns": 0}, hw))
    # a stance still moving at 5 cm/s pays log(10)^2 on top
    moving = {**ident.scaled(exact, g), "rest_speed": 0.05}
    assert ident.loss(moving, hw) == pytest.approx(math.log(10) ** 2)
    assert np.isfinite(ident.loss(weak, hw))


@pytest.mark.slow
def test_the_identification_runs_end_to_end(tmp_path):
    """A smoke run: the table's start only, no hypercube and no refinement; the JSON carries
    the fit, the model it was fitted on and its provenance."""
    ident.main(["--evals", "1", "--starts", "0", "--refine", "0", "--out", str(tmp_path)])
    result = json.loads((tmp_path / "identification_tc1.json").read_text())
    assert set(result["fitted"]) == set(ident.UNKNOWNS) | {"robot.gear_ratio"}
    assert result["search"]["evaluations"] == 1
    assert result["model"] == ident.MODEL
    assert result["provenance"]["status"] == "current"
