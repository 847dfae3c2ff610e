"""The classical baseline (lunar_exp/task/control.py, policy=impedance: lunar_exp/rl/impedance.py):
its law, its kinematics, and that the conf carries the gains its tuning found."""
import json
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest
import torch

from lunar_exp.config import compose
from lunar_exp.rl.impedance import ImpedancePolicy
from lunar_exp.task.control import GAINS
from lunar_exp.sim import names as N
from lunar_exp.task import observations as O
from impedance_inputs import IDENTITY, observations, pitch_slots

ROOT = Path(__file__).resolve().parent.parent
@pytest.fixture(scope="module")
def cfg():
    return compose(["policy=impedance"], config_name="evaluate")


def test_the_pd_s_own_gains_are_the_nominal_posture(cfg):
    pol = ImpedancePolicy(cfg, IDENTITY)
    assert torch.equal(pol.act(observations(np.random.default_rng(0))), torch.zeros(5, N.N_JOINTS))


def test_the_residual_shapes_the_pd_into_the_impedance(cfg):
    """tau = Kp (Delta - dev) - Kd qd must equal rho Kp (-dev) - eta Kd qd (no extension)."""
    rho, eta = 0.6, 1.8
    pol = ImpedancePolicy(cfg, {**IDENTITY, "stiffness_scale": rho, "damping_scale": eta})
    obs = observations(np.random.default_rng(1))
    delta = pol.act(obs) * math.radians(cfg.task.action.scale_deg)
    o = O.split(obs)
    kp, kd = cfg.robot.pd.kp, cfg.robot.pd.kd
    s = pitch_slots()
    dev, qd = o["joint_pos"][:, s], o["joint_vel"][:, s]
    torch.testing.assert_close(kp * (delta[:, s] - dev) - kd * qd, -rho * kp * dev - eta * kd * qd,
                               rtol=1e-5, atol=1e-4)
    assert torch.all(pol.act(obs)[:, [N.JOINTS.index(f"{leg}_hip_roll") for leg in N.LEGS]] == 0)


def test_extension_lowers_each_foot_by_that_much(cfg):
    """The pseudo-inverse of the measured Jacobian: 1 cm of extension moves every foot 1 cm
    down in the body frame (first order), on the compiled robot."""
    from lunar_exp.sim.model import build_model
    from lunar_exp.sim.robot_params import nominal_posture

    pol = ImpedancePolicy(cfg, {**IDENTITY, "extension": 0.01, "stiffness_scale": 1.0})
    delta = pol.act(torch.zeros(1, O.SIZE))[0].numpy() * math.radians(cfg.task.action.scale_deg)
    c = build_model(cfg)
    data = mujoco.MjData(c.model)

    def feet_z(q):
        data.qpos[c.index.joint_qpos] = q
        mujoco.mj_kinematics(c.model, data)
        rot = data.xmat[c.index.torso].reshape(3, 3)
        return ((data.site_xpos[c.index.foot_sites] - data.xpos[c.index.torso]) @ rot)[:, 2]

    q = nominal_posture(cfg.robot)
    np.testing.assert_allclose(feet_z(q + delta) - feet_z(q), -0.01, rtol=0.05)


def test_leveling_extends_the_low_legs(cfg):
    """Rolled left side up (roll > 0 lifts +y corners), pitched nose down (pitch > 0 lowers
    +x corners): the low legs lengthen, the high ones shorten."""
    pol = ImpedancePolicy(cfg, {**IDENTITY, "attitude_gain": 1.0})
    hips = pol.hips.numpy()
    for axis, index in (("roll", 0), ("pitch", 1)):
        obs = torch.zeros(1, O.SIZE)
        obs[0, O.LAYOUT["foot_contact"]] = 1.0
        obs[0, O.LAYOUT["roll_pitch"].start + index] = 0.05
        delta = pol.act(obs)[0].numpy()
        for leg, (x, y) in zip(N.LEGS, hips):
            hip = delta[N.JOINTS.index(f"{leg}_hip_pitch")]
            low = y < 0 if axis == "roll" else x > 0
            # a negative hip-pitch change lowers the foot (jac > 0): the leg lengthens
            assert (hip < 0) == low, (axis, leg, hip)
        obs[0, O.LAYOUT["foot_contact"]] = 0.0          # in the air it does not level
        assert torch.all(pol.act(obs) == 0)


def test_retraction_starts_below_its_clearance(cfg):
    pol = ImpedancePolicy(cfg, {**IDENTITY, "retraction": 0.5, "retraction_start": 0.6})
    obs = torch.zeros(1, O.SIZE)
    obs[0, O.LAYOUT["clearance"]] = 0.7
    assert torch.all(pol.act(obs) == 0)
    obs[0, O.LAYOUT["clearance"]] = 0.5                  # 0.1 m below the start: 5 cm shorter
    short = pol.act(obs)
    assert short[0, N.JOINTS.index("fl_hip_pitch")] > 0  # shortening raises the foot
    torch.testing.assert_close(short, ImpedancePolicy(cfg, {**IDENTITY, "extension": -0.05}).act(
        torch.zeros(1, O.SIZE)))


def test_per_env_gains_act_as_each_env_s_own_controller(cfg):
    """A batch of candidate gains (a search) gives env b exactly what gains b alone give."""
    rng = np.random.default_rng(4)
    rows = [{k: float(v) + 0.1 * i * (k != "retraction_start") for k, v in cfg.controller.items()
             if k in GAINS} for i in range(3)]
    obs = observations(rng, n=3, contact=1.0, clearance=0.55)
    batch = ImpedancePolicy(cfg, {k: [r[k] for r in rows] for k in GAINS}).act(obs)
    for i, r in enumerate(rows):
        torch.testing.assert_close(batch[i], ImpedancePolicy(cfg, r).act(obs[i:i + 1])[0])
    assert not torch.allclose(batch[0], batch[2])


def test_missing_gain_is_named(cfg):
    with pytest.raises(ValueError, match="retraction"):
        ImpedancePolicy(cfg, {k: v for k, v in IDENTITY.items() if k != "retraction"})


def test_conf_carries_the_tuned_gains(cfg):
    result = json.loads((ROOT / "experiments" / "results" / "impedance_tuning.json").read_text())
    assert set(result["best"]["gains"]) == set(GAINS)
    for k, v in result["best"]["gains"].items():
        assert cfg.controller[k] == pytest.approx(v), k


@pytest.mark.slow
def test_the_tuned_controller_stands_still_on_the_steepest_slope():
    """The default base alone (zero residual) on 8 deg: at rest by the last 4 s of the episode
    (tune_impedance picks only gains that do, STANDING)."""
    from experiments.tune_impedance import STAND_MOTION_MM, STAND_SPEED_MM_S, STANDING
    from lunar_exp.analysis.stance import standing

    st = standing(compose(STANDING))
    assert st["seconds"] == 8.0
    assert st["motion_mm"] < STAND_MOTION_MM and st["speed_mm_s"] < STAND_SPEED_MM_S, st


def test_a_zero_residual_about_the_controller_lands_as_the_controller(cfg):
    """task.action.base=impedance: the env adds the controller's action to the policy's, so a
    zero policy lands exactly as policy=impedance does on the nominal base."""
    from lunar_exp.envs.factory import make_env, scenario_randomization
    from lunar_exp.rl.policies import NominalPolicy, evaluate_policy

    based = compose(["policy=nominal", "task.action.base=impedance"], config_name="evaluate")
    runs = []
    on_nominal = compose(["policy=impedance", "task.action.base=nominal"], config_name="evaluate")
    for c, policy in ((on_nominal, ImpedancePolicy(cfg, cfg.controller)), (based, NominalPolicy())):
        env = make_env(c, 2, seed=3, randomization=scenario_randomization(c), purpose="tune")
        try:
            runs.append(evaluate_policy(env, policy, 2, 400))
        finally:
            env.close()
    imp, zero = runs
    assert [e["peak_lin_acc"] for e in imp] == [e["peak_lin_acc"] for e in zero]
    assert [e["return"] for e in imp] == [e["return"] for e in zero]
    nominal = compose(["policy=nominal", "task.action.base=nominal"], config_name="evaluate")
    env = make_env(nominal, 2, seed=3, randomization=scenario_randomization(nominal), purpose="tune")
    try:
        assert [e["peak_lin_acc"] for e in evaluate_policy(env, NominalPolicy(), 2, 400)] != \
            [e["peak_lin_acc"] for e in imp]
    finally:
        env.close()


def test_an_unknown_base_or_space_is_named(cfg):
    from lunar_exp.task.action import check

    for bad, key in ((["task.action.base=pid"], "task.action.base"),
                     (["task.action.space=torques"], "task.action.space"),
                     (["task.action.base=nominal", "task.action.space=gains"], "task.action.space")):
        with pytest.raises(ValueError, match=key):
            check(compose(bad, config_name="evaluate").task.action)


def _gains_cfg(*over):
    return compose(["task.action.base=impedance", "task.action.space=gains", *over],
                   config_name="evaluate")


def test_a_gain_action_is_the_law_with_those_gains(cfg):
    """space=gains: a = 0 is the controller; a = +-1 in one gain on every leg is the law with
    that gain times its factor (or plus its range); one leg's action moves only that leg."""
    from lunar_exp.task.control import LEG_GAINS, ControllerView, GainModulation

    gcfg = _gains_cfg("task.action.gains.stiffness_factor=1.5")
    tuned = dict(gcfg.controller)
    pol = ImpedancePolicy(gcfg, tuned)
    modulation = GainModulation(pol.control, tuned, gcfg.task.action.gains)

    def mod(obs, a):
        view = ControllerView.from_observation(O.split(obs.numpy()))
        return torch.from_numpy(modulation(view, a.numpy()))

    obs = observations(np.random.default_rng(5), n=4, clearance=0.5)
    law = pol.act(obs)
    a = torch.zeros(4, len(N.LEGS), len(LEG_GAINS))
    # (float32 gains against the law's float ones: equal to rounding)
    torch.testing.assert_close(mod(obs, a.reshape(4, -1)), law, rtol=0, atol=1e-6)
    r = gcfg.task.action.gains
    for g, (key, value) in enumerate((("stiffness_scale", tuned["stiffness_scale"] * 1.5),
                                      ("damping_scale", tuned["damping_scale"] / r.damping_factor),
                                      ("extension", tuned["extension"] + r.extension_range))):
        sign = -1.0 if key == "damping_scale" else 1.0
        b = a.clone()
        b[..., g] = sign
        torch.testing.assert_close(mod(obs, b.reshape(4, -1)),
                                   ImpedancePolicy(gcfg, {**tuned, key: value}).act(obs))
    one = a.clone()
    one[:, 2, 2] = 0.5                                  # the third leg's extension only
    moved = ((mod(obs, one.reshape(4, -1)) - law).abs() > 1e-4).any(0)
    leg = N.LEGS[2]
    assert moved.tolist() == [j.startswith(leg) and not j.endswith("hip_roll") for j in N.JOINTS]


@pytest.mark.slow
def test_the_env_applies_the_gain_action(cfg):
    """An env on space=gains lands a zero action as the controller (to rounding, see above) and
    a doubled stiffness on every leg otherwise."""
    from tensordict.nn import TensorDictModule

    from lunar_exp.envs.factory import make_env, scenario_randomization
    from lunar_exp.rl.models import OBS_KEY
    from lunar_exp.rl.policies import NominalPolicy, evaluate_policy

    stiff = torch.tensor([1.0, 0.0, 0.0] * len(N.LEGS))
    stiffer = TensorDictModule(lambda x: stiff.expand(*x.shape[:-1], -1), in_keys=[OBS_KEY],
                               out_keys=["action"])
    out = []
    for space, policy in (("joints", NominalPolicy()), ("gains", NominalPolicy()), ("gains", stiffer)):
        c = _gains_cfg("policy=nominal", f"task.action.space={space}")
        env = make_env(c, 2, seed=3, randomization=scenario_randomization(c), purpose="tune")
        try:
            assert env.action_spec.shape[-1] == 12
            out.append(np.array([e["return"] for e in evaluate_policy(env, policy, 2, 400)]))
        finally:
            env.close()
    controller, zero, doubled = out
    np.testing.assert_allclose(zero, controller, rtol=1e-3)
    assert np.abs(doubled - controller).min() > 1.0


def test_the_baselines_run_about_the_nominal_posture_whatever_the_base():
    from lunar_exp.evaluate import policy_config

    based = compose(["policy=impedance", "task.action.base=impedance"], config_name="evaluate")
    assert policy_config(based).task.action.base == "nominal"
    assert policy_config(based, "nominal").task.action.base == "nominal"
    assert based.task.action.base == "impedance"                 # the caller's config untouched
    assert policy_config(based, "policies/x.pt").task.action.base == "impedance"
    gains = compose(["policy=impedance", "task.action.base=impedance", "task.action.space=gains"],
                    config_name="evaluate")
    assert policy_config(gains).task.action.space == "joints"
