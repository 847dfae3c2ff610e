"""The identification (experiments/identify.py): its objective, its profiles, and that conf/
carries the values it fitted."""
import json
import math
from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf

from experiments import identify as ident
from lunar_exp.config import compose

ROOT = Path(__file__).resolve().parent.parent
RESULT = ROOT / "experiments" / "results" / "identification_tc1_tc2.json"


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
    g = ident.gear_ratio([exact], [hw])
    assert g == pytest.approx(120.0)
    assert ident.loss(ident.scaled(exact, g), hw) == pytest.approx(0.0, abs=1e-12)
    # 20 % too little torque everywhere: joint-torque targets (leg means) of weight 1, 1, 0.25
    weak = {**ident.scaled(exact, g), "torque": hw["torque"] * 0.8}
    assert ident.loss(weak, hw) == pytest.approx(2.25 * math.log(0.8) ** 2)
    # the gear ratio comes from the pitch joints alone: a hip roll twice as fast leaves it
    roll = exact["speed"].copy()
    roll[:, 0] *= 2.0
    assert ident.gear_ratio([{**exact, "speed": roll}], [hw]) == pytest.approx(120.0)
    # one ratio for every fitted condition: the log-mean of theirs
    hw2 = ident.targets("tc2")
    exact2 = {**exact, "speed": hw2["speed"] / 80.0}
    assert ident.gear_ratio([exact, exact2], [hw, hw2]) == pytest.approx(math.sqrt(120 * 80))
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


def test_profile_tells_a_pinned_unknown_from_a_free_one(monkeypatch):
    """With a landing that only the motor damping changes (its torques scale with it), the
    damping's profile is pinned at its fit and the pad radius's is flat over its bounds."""
    start = {k: s for k, (_, _, s) in ident.UNKNOWNS.items()}
    lo, hi, _ = ident.UNKNOWNS["robot.motor_damping"]

    def simulate(values, tc="tc1"):
        hw = ident.targets(tc)
        scale = math.exp(2.0 * (values["robot.motor_damping"] - start["robot.motor_damping"])
                         / (hi - lo))
        return {**hw, "speed": hw["speed"] / 100.0, "torque": hw["torque"] * scale,
                "rest_speed": 0.001}

    monkeypatch.setattr(ident, "simulate", simulate)
    fit = {"fitted": {**start, "robot.gear_ratio": 100.0}, "loss": 0.0}
    out = ident.profile(fit, ["tc1", "tc2"], points=5, refit=1,
                        keys=["robot.motor_damping", "robot.leg.foot_radius"])
    damping, radius = out["robot.motor_damping"], out["robot.leg.foot_radius"]
    assert damping["pinned"] and damping["within_10pct"] == [start["robot.motor_damping"]] * 2
    assert len(damping["profile"]) == 6                  # 5 across the bounds and the fit's
    assert not radius["pinned"]
    assert radius["within_10pct"] == list(ident.UNKNOWNS["robot.leg.foot_radius"][:2])


@pytest.mark.parametrize("flag", ["--refine-from", "--profile-of"])
def test_an_earlier_fit_of_another_model_is_refused_in_one_line(flag, tmp_path, capsys):
    """A fit made under other model choices than conf/ carries (here: without the compaction)
    would have its values read as this model's: refining or profiling it is refused before any
    simulation, and so is a file that is not a fit. conf/'s own fit is this model's."""
    result = json.loads(RESULT.read_text())
    assert ident.same_model(result["model"]) and set(ident.UNKNOWNS) <= set(result["fitted"])
    other = tmp_path / "other.json"
    other.write_text(json.dumps({**result, "model": ["env.soil.compaction.enabled=false"]}))
    for path, says in ((other, "fitted on another model"), (tmp_path / "none.json", "not a fit")):
        with pytest.raises(SystemExit) as e:
            ident.main([flag, str(path), "--out", str(tmp_path)])
        assert e.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()[-1]
        assert f"{flag} {path}: {says}" in err
    assert not list(tmp_path.glob("identification_*"))


def test_what_the_profile_leaves_open_is_drawn_over_its_search_bound():
    """conf/randomization/paper.yaml draws each physics target the committed profile does not
    pin over that unknown's search bound, and fixes each one it pins at the identified value."""
    from lunar_exp.sim.episode import PHYSICS_KEYS

    profiles = json.loads(RESULT.with_name(RESULT.stem + "_profile.json").read_text())["profiles"]
    cfg = compose([])
    drawn = set()
    for target, key in PHYSICS_KEYS.items():
        spec = cfg.randomization[target]
        if key not in profiles:
            continue
        if profiles[key]["pinned"]:
            assert spec.distribution == "fixed", target
            assert spec.value == pytest.approx(OmegaConf.select(cfg, key)), target
        else:
            assert spec.distribution == "uniform", target
            assert list(spec.range) == list(ident.UNKNOWNS[key][:2]), target
            drawn.add(target)
    assert drawn == {"yield_pressure", "soil_viscosity", "soil_hardening", "motor_damping",
                     "ankle_stiffness"}
