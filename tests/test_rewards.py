import math

import numpy as np
import pytest
from omegaconf import OmegaConf

from lunar_exp.task import rewards as RW
from lunar_exp.task.rewards import RewardFunction, StepContext


@pytest.fixture
def cfg():
    """The paper's table as the tests below read it (the default reward is peak_led)."""
    from lunar_exp.config import compose

    return compose(["reward=paper"])


def ctx(**over):
    """A quiet, fully supported robot at rest; override fields to excite one term."""
    B = 1
    base = dict(
        step_lin_acc=np.array([1.0]), step_ang_acc=np.array([1.0]),
        peak_lin_growth=np.zeros(B), peak_ang_growth=np.zeros(B),
        peak_lin_acc=np.array([1.0]), peak_ang_acc=np.array([1.0]),
        lin_limit=2.0, lin_abort=10.2, ang_limit=12.0, ang_abort=30.0,
        v_n=np.zeros(B), v_t=np.zeros((B, 2)), roll_pitch=np.zeros((B, 2)),
        ang_vel=np.zeros((B, 3)), clearance=np.array([0.6]), joint_dev=np.zeros((B, 12)),
        joint_vel=np.zeros((B, 12)), torque=np.zeros((B, 12)), action=np.zeros((B, 12)),
        prev_action=np.zeros((B, 12)), contact=np.ones((B, 4), bool),
        foot_force=np.full((B, 4), 100.0), done=np.zeros(B, bool), failed=np.zeros(B, bool),
        succeeded=np.zeros(B, bool))
    base.update(over)
    return StepContext(**base)


def paper_terms(cfg):
    return RewardFunction(cfg.reward, cfg.env.control_timestep)


def test_quiet_state_pays_only_alive_and_contact(cfg):
    total, parts = paper_terms(cfg)(ctx())
    nonzero = {k for k, v in parts.items() if abs(v[0]) > 1e-12}
    assert nonzero == {"alive", "contact_ratio", "step_peak_lin_acc", "step_peak_ang_acc"}
    assert parts["alive"][0] == pytest.approx(-0.01)
    assert parts["contact_ratio"][0] == pytest.approx(0.15)


@pytest.mark.parametrize("field,value,term,expected", [
    # log barrier: -log(1 - (a - limit) / (abort - limit)) times the weight; halfway: log 2
    ("step_lin_acc", np.array([6.1]), "lin_acc_barrier", -50.0 * math.log(2.0)),
    ("step_ang_acc", np.array([21.0]), "ang_acc_barrier", -5.0 * math.log(2.0)),
    ("step_lin_acc", np.array([3.0]), "step_peak_lin_acc", -0.002 * 9.0),
    ("step_ang_acc", np.array([4.0]), "step_peak_ang_acc", -0.001 * 16.0),
    ("peak_lin_growth", np.array([0.5]), "peak_growth_lin", -0.05 * 0.5),
    ("peak_ang_growth", np.array([2.0]), "peak_growth_ang", -0.02 * 2.0),
    ("v_n", np.array([-0.5]), "normal_velocity", -1.2 * 0.25),
    ("v_t", np.array([[0.3, 0.4]]), "tangential_velocity", -2.0 * 0.25),
    ("roll_pitch", np.array([[0.1, 0.2]]), "attitude", -30.0 * 0.05),
    ("ang_vel", np.array([[1.0, 2.0, 2.0]]), "angular_velocity", -0.10 * 9.0),
    ("clearance", np.array([0.075]), "height_barrier", -350.0 * 0.25),
    ("joint_dev", np.full((1, 12), 0.1), "joint_deviation", -0.5 * 0.12),
    ("joint_vel", np.full((1, 12), 1.0), "joint_velocity", -0.03 * 12),
    ("torque", np.full((1, 12), 10.0), "torque_effort", -1e-4 * 1200),
    ("action", np.full((1, 12), 0.5), "action_smoothness", -1e-3 * 3.0),
    ("foot_force", np.array([[0.0, 100.0, 100.0, 200.0]]), "normal_force_variance", -1e-4 * 5000.0),
    ("failed", np.array([True]), "failure", -300.0),
    ("succeeded", np.array([True]), "success", 250.0),
])
def test_each_term_sign_and_size(cfg, field, value, term, expected):
    _, parts = paper_terms(cfg)(ctx(**{field: value}))
    assert parts[term][0] == pytest.approx(expected, rel=1e-9)


def test_terminal_peaks_paid_only_at_episode_end(cfg):
    fn = paper_terms(cfg)
    _, mid = fn(ctx(peak_lin_acc=np.array([4.0]), peak_ang_acc=np.array([24.0])))
    _, end = fn(ctx(peak_lin_acc=np.array([4.0]), peak_ang_acc=np.array([24.0]), done=np.array([True])))
    assert mid["terminal_peak_lin"][0] == 0 and mid["terminal_peak_ang"][0] == 0
    assert end["terminal_peak_lin"][0] == pytest.approx(-1.0 * 4.0 / 2.0)
    assert end["terminal_peak_ang"][0] == pytest.approx(-0.3 * 24.0 / 12.0)


def test_barrier_zero_below_limit_and_saturates_at_abort(cfg):
    fn = paper_terms(cfg)
    assert fn(ctx(step_lin_acc=np.array([1.99])))[1]["lin_acc_barrier"][0] == 0
    just_above = fn(ctx(step_lin_acc=np.array([2.082])))[1]["lin_acc_barrier"][0]
    assert just_above == pytest.approx(-50.0 * -math.log(1 - 0.01))     # slope 1 at the limit
    at_abort = fn(ctx(step_lin_acc=np.array([50.0])))[1]["lin_acc_barrier"][0]
    assert at_abort == pytest.approx(-50.0 * -math.log(1 - 0.99))        # capped


def test_quadratic_barrier_variant(cfg):
    quad = OmegaConf.merge(cfg.reward, {"terms": {"lin_acc_barrier": {"params": {"shape": "quadratic"}}}})
    _, parts = RewardFunction(quad, 0.02)(ctx(step_lin_acc=np.array([6.1])))
    assert parts["lin_acc_barrier"][0] == pytest.approx(-50.0 * 0.25)


@pytest.mark.parametrize("span, u", [("abort", (3.0 - 2.0) / (10.2 - 2.0)), ("limit", 0.5)])
def test_barrier_span_sets_its_unit(cfg, span, u):
    """u = excess over the limit in units of the span: abort - limit, or the limit itself."""
    patched = OmegaConf.merge(cfg.reward, {"terms": {"lin_acc_barrier": {"params": {"span": span}}}})
    _, parts = RewardFunction(patched, 0.02)(ctx(step_lin_acc=np.array([3.0])))
    assert parts["lin_acc_barrier"][0] == pytest.approx(-50.0 * -math.log(1 - u))


def test_barrier_beyond_cap_linear_keeps_rising(cfg):
    """beyond_cap=linear: the log barrier up to the cap, then its tangent there; flat keeps
    the cap's value, so two peaks above the cap cost the same."""
    plain = OmegaConf.create(OmegaConf.to_container(cfg.reward))
    lin = OmegaConf.merge(plain, {"terms": {"lin_acc_barrier": {"params": {
        "span": "limit", "cap": 0.5, "beyond_cap": "linear"}}}})
    flat = OmegaConf.merge(lin, {"terms": {"lin_acc_barrier": {"params": {"beyond_cap": "flat"}}}})
    x = np.array([2.5, 3.0, 4.0, 6.0])                 # u = 0.25, 0.5, 1.0, 2.0
    _, p_lin = RewardFunction(lin, 0.02)(ctx(step_lin_acc=x))
    _, p_flat = RewardFunction(flat, 0.02)(ctx(step_lin_acc=x))
    at_cap = -math.log(0.5)
    expected = [-math.log(0.75), at_cap, at_cap + 0.5 / 0.5, at_cap + 1.5 / 0.5]
    assert p_lin["lin_acc_barrier"] == pytest.approx(-50.0 * np.array(expected))
    assert p_flat["lin_acc_barrier"] == pytest.approx(-50.0 * np.array(expected[:2] + [at_cap] * 2))


def test_peak_led_barrier_orders_every_peak(cfg):
    """conf/reward/peak_led.yaml: a larger step peak always costs more, up to the abort."""
    from lunar_exp.config import compose

    peak_led = compose(["reward=peak_led"]).reward
    u = np.linspace(0.01, 1.0, 30)                      # from just above the limit to the abort
    _, parts = RewardFunction(peak_led, 0.02)(ctx(step_lin_acc=2.0 + 8.2 * u,
                                                  step_ang_acc=12.0 + 18.0 * u))
    for term in ("lin_acc_barrier", "ang_acc_barrier"):
        assert (np.diff(parts[term]) < 0).all(), term


def test_contact_gate_scales_stabilization_terms(cfg):
    fn = paper_terms(cfg)
    half = np.array([[True, True, False, False]])
    _, gated = fn(ctx(v_n=np.array([-0.5]), contact=half))
    assert gated["normal_velocity"][0] == pytest.approx(-1.2 * 0.25 * 0.5)
    ungated = OmegaConf.merge(cfg.reward, {"terms": {"normal_velocity": {"params": {"gated": False}}}})
    _, parts = RewardFunction(ungated, 0.02)(ctx(v_n=np.array([-0.5]), contact=half))
    assert parts["normal_velocity"][0] == pytest.approx(-1.2 * 0.25)


def test_dt_scaling_applies_to_dense_terms_only(cfg):
    scaled = OmegaConf.merge(cfg.reward, {"dt_scaled": True})
    _, parts = RewardFunction(scaled, 0.02)(ctx(failed=np.array([True])))
    assert parts["alive"][0] == pytest.approx(-0.01 * 0.02)
    assert parts["failure"][0] == pytest.approx(-300.0)


@pytest.mark.parametrize("patch,needle", [
    ({"terms": {"alive_bonus": {"weight": 1.0}}}, "reward.terms.alive_bonus: unknown reward term"),
    ({"terms": {"height_barrier": {"params": {"flor": 0.1}}}}, "reward.terms.height_barrier.params.flor"),
    ({"terms": {"torque_effort": {"weight": 1e-4}}}, "reward.terms.torque_effort.weight"),
    ({"terms": {"success": {"weight": -250.0}}}, "reward.terms.success.weight"),
    ({"terms": {"torque_effort": {"params": {"scale": 0.0}}}}, "reward.terms.torque_effort.params.scale"),
    ({"terms": {"height_barrier": {"params": {"floor": True}}}}, "reward.terms.height_barrier.params.floor"),
    ({"terms": {"lin_acc_barrier": {"params": {"span": "stroke"}}}}, "reward.terms.lin_acc_barrier.params.span"),
    ({"terms": {"ang_acc_barrier": {"params": {"beyond_cap": "steep"}}}}, "reward.terms.ang_acc_barrier.params.beyond_cap"),
    ({"terms": {"lin_acc_barrier": {"params": {"cap": 1.0}}}}, "reward.terms.lin_acc_barrier.params.cap"),
])
def test_bad_reward_config_refused(cfg, patch, needle):
    bad = OmegaConf.merge(OmegaConf.to_container(cfg.reward), patch)
    with pytest.raises(ValueError, match=needle.replace(".", r"\.")):
        RewardFunction(bad, 0.02)


def test_every_paper_term_is_registered(cfg):
    assert set(cfg.reward.terms) == set(RW.TERMS)
