"""The task step's parts on hand-built inputs, without a simulator: the termination table and
its priority, the stability window, buffering sufficiency, the observation table, the episode
metrics accumulator and the sensor layout."""
from types import SimpleNamespace

import numpy as np
import pytest

from lunar_exp.task import observations as O
from lunar_exp.task import success as S
from lunar_exp.task import terminations as T
from lunar_exp.task.metrics import EpisodeMetrics, READS, peak_summary, summarize
from lunar_exp.sim.sensors import SensorLayout

LIM = T.Limits(lin_abort=10.2, ang_abort=30.0, tilt=np.radians(20.0), divergence_velocity=100.0)


def ctx(B=1, **over):
    """A step where nothing is wrong; `over` sets fields of sig, geo or the step peaks."""
    sig = SimpleNamespace(finite=np.ones(B, bool), lin_vel=np.zeros((B, 3)),
                          ang_vel=np.zeros((B, 3)), joint_vel=np.zeros((B, 12)),
                          torso_touch=np.zeros((B, 10)))
    geo = SimpleNamespace(tilt=np.zeros(B))
    c = T.TerminationContext(sig=sig, geo=geo, step_lin_acc=np.zeros(B), step_ang_acc=np.zeros(B))
    for k, v in over.items():
        obj = sig if hasattr(sig, k) else geo if hasattr(geo, k) else c
        setattr(obj, k, np.asarray(v))
    return c


@pytest.mark.parametrize("field, value, cause", [
    ("finite", [False], "physics"),
    ("lin_vel", [[0.0, 0.0, 150.0]], "physics"),
    ("joint_vel", [[101.0] + [0.0] * 11], "physics"),
    ("torso_touch", [[0.0] * 9 + [5.0]], "body_contact"),
    ("step_lin_acc", [10.3], "lin_acc"),
    ("step_ang_acc", [30.1], "ang_acc"),
    ("tilt", [np.radians(21.0)], "tilt"),
])
def test_each_termination_alone(field, value, cause):
    assert T.failure_cause(ctx(**{field: value}), LIM)[0] == T.CAUSE[cause]


def test_below_every_threshold_nothing_terminates():
    c = ctx(step_lin_acc=[10.2], step_ang_acc=[30.0], tilt=[np.radians(19.9)],
            lin_vel=[[0.0, 0.0, 99.0]])
    assert T.failure_cause(c, LIM)[0] == T.CAUSE["none"] == 0


def test_table_order_is_the_priority():
    # Everything at once: physics first; without it, body contact; then the acceleration aborts.
    every = dict(finite=[False], torso_touch=[[1.0] * 10], step_lin_acc=[11.0],
                 step_ang_acc=[31.0], tilt=[1.0])
    assert T.failure_cause(ctx(**every), LIM)[0] == T.CAUSE["physics"]
    every.pop("finite")
    assert T.failure_cause(ctx(**every), LIM)[0] == T.CAUSE["body_contact"]
    every.pop("torso_touch")
    assert T.failure_cause(ctx(**every), LIM)[0] == T.CAUSE["lin_acc"]
    assert T.CAUSES[:len(T.TERMINATIONS) + 1] == ("none", *(n for n, _ in T.TERMINATIONS))
    assert T.CAUSES[-2:] == ("success", "time_limit")


SUCCESS = SimpleNamespace(roll_pitch_deg=2.0, normal_velocity=0.04, tangential_velocity=0.05,
                          angular_velocity=0.125, min_clearance=0.15, contact_ratio=0.75)


def calm(**over):
    g = dict(roll_pitch=np.zeros((1, 2)), v_n=np.zeros(1), v_t=np.zeros((1, 2)),
             clearance=np.full(1, 0.3))
    g.update({k: np.asarray(v, float) for k, v in over.items()})
    return SimpleNamespace(**g)


@pytest.mark.parametrize("over, ang, contact, ok", [
    ({}, 0.0, 1.0, True),
    ({"roll_pitch": [[0.0, np.radians(2.1)]]}, 0.0, 1.0, False),
    ({"v_n": [-0.05]}, 0.0, 1.0, False),
    ({"v_t": [[0.04, 0.04]]}, 0.0, 1.0, False),       # |v_t| = 0.057 > 0.05
    ({}, 0.2, 1.0, False),
    ({"clearance": [0.1]}, 0.0, 1.0, False),
    ({}, 0.0, 0.5, False),                            # 2 of 4 feet
    ({}, 0.0, 0.75, True),                            # 3 of 4 feet is enough
])
def test_stability_conditions(over, ang, contact, ok):
    w = np.array([[ang, 0.0, 0.0]])
    assert S.stable(calm(**over), w, np.array([contact]), SUCCESS)[0] == ok


def test_stability_window_counts_after_touchdown_and_restarts_on_a_break():
    steps, touched = np.zeros(2, dtype=int), np.array([True, False])
    for stable_now in ([True, True], [True, True], [False, True], [True, True]):
        steps = S.hold_window(steps, np.array(stable_now), touched)
    assert steps.tolist() == [1, 0]          # env 0 broke at step 3; env 1 never touched down
    assert S.succeeded(np.array([45, 44]), 45, np.array([True, True]), np.array([False, False])).tolist() == [True, False]
    assert not S.succeeded(np.array([45]), 45, np.array([True]), np.array([True]))[0]   # failed


def test_buffering_needs_the_stroke_that_stops_the_touchdown_speed_at_the_limit():
    # v_td = 0.8 m/s at a 2 m/s^2 limit needs 0.16 m; stroke_fraction 0.5 -> 0.08 m.
    args = dict(lin_limit=2.0, stroke_fraction=0.5, min_stroke=0.01)
    td = np.array([0.8, 0.8, 0.05, 0.8])
    stroke = np.array([0.081, 0.079, 0.011, 0.5])
    touched = np.array([True, True, True, False])
    assert S.buffering_sufficient(touched, stroke, td, **args).tolist() == [True, False, True, False]
    # a very slow touchdown still needs min_stroke
    assert not S.buffering_sufficient(np.array([True]), np.array([0.009]), np.array([0.05]), **args)[0]


def test_observation_table_layout_and_nan_guard():
    assert list(O.LAYOUT) == [t.name for t in O.TERMS]
    assert O.SIZE == sum(t.size for t in O.TERMS) == 46
    stops = [s.stop for s in O.LAYOUT.values()]
    assert stops == sorted(stops) and stops[-1] == O.SIZE
    B = 2
    rot = np.tile(np.eye(3), (B, 1, 1))
    geo = SimpleNamespace(rot=rot, n=np.tile([0.0, 0.0, 1.0], (B, 1)), clearance=np.array([0.3, 0.2]),
                          v_n=np.array([-0.5, 0.0]), v_t=np.zeros((B, 2)), roll_pitch=np.zeros((B, 2)))
    sig = SimpleNamespace(ang_vel=np.zeros((B, 3)), joint_vel=np.zeros((B, 12)))
    c = O.ObservationContext(geo=geo, sig=sig, joint_dev=np.zeros((B, 12)),
                             contact=np.array([[True, False, True, False]] * B),
                             step_force=np.full((B, 4), 50.0), peak_lin_acc=np.array([1.7, 2.5]),
                             peak_ang_acc=np.zeros(B),
                             specific_force=np.array([[1.0, 0.0, 1.62], [0.0, 0.0, 0.0]]))
    obs = O.observe(c)
    named = O.split(obs)
    assert obs.dtype == np.float32 and obs.shape == (B, O.SIZE)
    assert named["clearance"][:, 0].tolist() == pytest.approx([0.3, 0.2])
    assert named["foot_force"][0].tolist() == [50.0, 0.0, 50.0, 0.0]    # gated by contact
    assert named["velocity_nt"][0, 0] == pytest.approx(-0.5)
    assert named["peak_acc"][1].tolist() == pytest.approx([2.5, 0.0])
    geo.clearance = np.array([0.3, np.nan])
    with pytest.raises(FloatingPointError, match="non-finite observation 'clearance'"):
        O.observe(c)
    # extras come after the paper's terms; the accelerometer reads the world specific force in
    # the body frame (R^T f: a body turned 90 deg about z sees world x as its -y)
    imu = O.ObservationLayout(("accelerometer",))
    assert imu.size == O.SIZE + 3 and {k: imu.slices[k] for k in O.LAYOUT} == O.LAYOUT
    geo.clearance = np.array([0.3, 0.2])
    geo.rot = np.tile([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]], (B, 1, 1))
    obs = imu.observe(c)
    assert obs[0, imu.slices["accelerometer"]].tolist() == pytest.approx([0.0, -1.0, 1.62])
    assert np.array_equal(obs[:, :O.SIZE], O.observe(c))
    with pytest.raises(ValueError, match=r"task.observation.extra: unknown terms \['gyro'\]"):
        O.ObservationLayout(("gyro",))


def test_episode_metrics_accumulate_across_calls_and_reset_per_env():
    acc = EpisodeMetrics(2, ["alive"])
    diag = {k: np.zeros((2, 3)) for k in READS}
    diag["step_lin_acc"][:] = [[1.0, 3.0, 2.0], [1.0, 1.0, 1.0]]
    diag["peak_lin_acc"][:] = [[1.0, 3.0, 3.0], [1.0, 1.0, 1.0]]
    diag["base_height"][:] = [[0.5, 0.4, 0.45], [0.6, 0.6, 0.6]]
    diag["cause"][:, 2] = [T.CAUSE["success"], 0]
    diag["success"][:, 2] = [1, 0]
    done = np.array([[False, False, True], [False, False, False]])
    reward = np.ones((2, 3))
    eps = acc.update(reward, done, diag, {"alive": -reward})
    assert [i for i, _ in eps] == [0]
    ep = eps[0][1]
    assert ep["return"] == 3.0 and ep["length"] == 3 and ep["success"] and ep["cause"] == "success"
    assert ep["mean_step_lin_acc"] == pytest.approx(2.0) and ep["peak_lin_acc"] == 3.0
    assert ep["min_base_height"] == pytest.approx(0.4) and ep["terms/alive"] == -3.0
    # env 1's episode goes on into the next batch; env 0 starts from zero
    diag2 = {k: v[:, :1].copy() for k, v in diag.items()}
    diag2["cause"][:] = T.CAUSE["time_limit"]
    eps = acc.update(np.ones((2, 1)), np.array([[True], [True]]), diag2, {"alive": -np.ones((2, 1))})
    assert [(i, e["length"]) for i, e in eps] == [(0, 1), (1, 4)]
    s = summarize([e for _, e in eps])
    assert s["episodes"] == 2 and s["cause/time_limit"] == 1.0 and s["success_rate"] == 0.0


def test_the_peak_summary_reads_the_targets(cfg):
    """Median peaks and the shares within the limits (at the limit counts as within)."""
    lim = cfg.task.limits.lin_acc.limit, cfg.task.limits.ang_acc.limit
    eps = [{"success": ok, "peak_lin_acc": lin, "peak_ang_acc": ang} for ok, lin, ang in
           ((True, lim[0], 1.0), (True, 1.0, lim[1] + 1), (False, 5.0, 3.0), (True, 3.0, 2.0))]
    s = peak_summary(eps, cfg.task.limits)
    assert s == {"success": 0.75, "median_peak_lin": (lim[0] + 3.0) / 2, "median_peak_ang": 2.5,
                 "lin_within": 0.5, "ang_within": 0.75}


def test_sensor_layout_from_the_table_is_the_compiled_one(cfg):
    from lunar_exp.sim.model import build_model

    compiled = build_model(cfg)
    assert SensorLayout.from_table() == compiled.layout
    assert SensorLayout.from_table().size == compiled.model.nsensordata
    assert compiled.substeps == 10 and compiled.calibration > 0


# ---- impact measure ---------------------------------------------------------------------
def test_braking_measure_reads_zero_in_free_fall_and_the_deceleration_in_braking():
    from lunar_exp.task.impact import braking, kinematic

    g, th = 1.62, np.radians(8.0)
    n = np.array([[np.sin(th), 0.0, np.cos(th)], [0.0, 0.0, 1.0]])          # 8 deg, flat
    fall = np.tile([0.0, 0.0, -g], (2, 3, 1))                                  # (B=2, S=3, 3)
    before, after = np.zeros((2, 3), bool), np.ones((2, 3), bool)
    np.testing.assert_allclose(kinematic(fall, n, before), g)                 # the old floor
    np.testing.assert_allclose(braking(fall, n, before), 0.0)                 # no floor
    # a bounce after touchdown on 8 deg: gravity's slope component, g sin(8 deg)
    np.testing.assert_allclose(braking(fall, n, after), [[g * np.sin(th)] * 3, [0.0] * 3], atol=1e-12)
    # braking 3 m/s^2 along the support direction, plus a 1 m/s^2 shove along the slope
    shove = np.cross(n[0], [0.0, 1.0, 0.0])
    acc = np.stack([np.tile(3.0 * n[0] + shove, (3, 1)), np.tile(3.0 * n[1], (3, 1))])
    np.testing.assert_allclose(braking(acc, n, after), [[np.sqrt(10.0)] * 3, [3.0] * 3])
    np.testing.assert_allclose(braking(acc, n, before), [[3.0] * 3, [3.0] * 3])
