"""The compacting regolith (env.soil.compaction): the pad sinks only above the yield pressure,
what it gives stays, and the hardware conditions as flown pin every episode parameter."""
import math

import mujoco
import numpy as np
import pytest
from omegaconf import OmegaConf

from lunar_exp.analysis.stance import placed
from lunar_exp.config import compose
from lunar_exp.envs.factory import flown_randomization
from lunar_exp.sim.episode import TARGETS

# The candidate model the identification fits (experiments/identify.py MODEL), standing.
FLAT = ["randomization=none", "env.slope=0", "env.protrusions.count=0",
        "env.soil.compaction.enabled=true", "robot.leg.foot_shape=ellipsoid",
        "robot.leg.ankle.stiffness=200", "robot.leg.ankle.damping=20", "env.soil.impedance=0.6"]


def _sinkage(yield_kpa: float, seconds: float = 3.0, total_mass: float = 250.0,
             vertical_velocity: float = 0.0, hardening: float = 0.0):
    """Stand (or land) the robot on flat compacting soil -> (T, 4) sinkage per control step (m)
    and the per-pad load at rest (N)."""
    cfg = compose(FLAT + [f"env.soil.compaction.yield_pressure={yield_kpa}",
                          f"env.soil.compaction.hardening={hardening}"])
    c, m, d, _ = placed(cfg, total_mass=total_mass, inertia_scale=1.0,
                        vertical_velocity=vertical_velocity, horizontal_velocity=0.0, slope=0.0,
                        initial_gap=0.01, attitude_jitter=0.0, friction_angle=35.0,
                        stiffness_modulus=1500.0, protrusion_count=0)
    assert len(c.index.sinkage_qpos) == 4
    out = []
    for _ in range(int(seconds / cfg.env.control_timestep)):
        for _ in range(c.substeps):
            mujoco.mj_step(m, d)
        out.append(d.qpos[c.index.sinkage_qpos].copy())
    weight = total_mass * cfg.env.gravity / 4
    return np.array(out), weight, math.pi * cfg.robot.leg.foot_radius ** 2


def test_below_the_yield_pressure_the_pads_do_not_sink():
    sink, weight, area = _sinkage(yield_kpa=10.0)
    assert weight / area / 1e3 < 10.0 / 2          # the stance presses well below the yield
    assert np.abs(sink).max() < 1e-4                # 0.1 mm: the elastic contact alone


def test_above_it_they_sink_and_what_they_gave_stays():
    sink, weight, area = _sinkage(yield_kpa=0.5, vertical_velocity=0.8)
    assert weight / area / 1e3 > 0.5                # the stance alone presses above the yield
    assert (sink[-1] > 1e-3).all()                  # millimetres of compaction under each pad
    # plastic: the sinkage never comes back (no rebound), to the solver's slack
    assert (np.diff(sink, axis=0) > -1e-5).all()


def test_a_hardening_soil_stops_the_pads_where_the_yield_has_grown_to_their_load():
    """p_y + h z = W / A: a perfectly plastic soil (h = 0) lets a stance above the yield creep
    towards the slide's stop; hardening stops it between z = (W / A - p_y) / h and 2 z (the
    overshoot of a load that comes at once, held where the dry friction catches the return),
    and the spring that carries the hardening does not push the pad back."""
    h, p_y = 200.0, 0.3
    sink, weight, area = _sinkage(yield_kpa=p_y, hardening=h, seconds=4.0)
    z = (weight / area / 1e3 - p_y) / h
    assert z > 1e-3                                  # millimetres: a test of the law, not noise
    assert ((sink[-1] > z) & (sink[-1] < 2 * z)).all()
    assert np.abs(sink[-1] - sink[-25]).max() < 1e-5        # at rest: no creep over the last 0.5 s
    creep, *_ = _sinkage(yield_kpa=p_y, hardening=0.0, seconds=4.0)
    assert (creep[-1] > 3 * z).all()                 # without hardening it keeps sinking


def test_without_compaction_there_is_no_sinkage_slide():
    cfg = compose(["randomization=none", "env.soil.compaction.enabled=false"])
    c, *_ = placed(cfg, total_mass=250.0, vertical_velocity=0.0, slope=0.0, protrusion_count=0)
    assert len(c.index.sinkage_qpos) == 0


@pytest.mark.parametrize("scenario", ["tc1", "tc2", "tc3"])
def test_the_conditions_as_flown_pin_every_target(scenario):
    cfg = compose([f"scenario={scenario}", "randomization=none", "env.soil.stiffness_modulus=1000"])
    r = flown_randomization(cfg)
    assert set(r) == set(TARGETS)
    unpinned = [k for k in TARGETS if r[k].distribution != "fixed"]
    # tc3 lands level on its slope: no jitter, so its axis's draw has no effect
    assert unpinned == (["jitter_axis"] if scenario == "tc3" else [])
    assert scenario != "tc3" or r.attitude_jitter.value == 0.0
    assert r.stiffness_modulus.value == 1000.0      # the run's own nominal soil
    assert r.com_offset.value == -0.05              # the rig's CoM, rear and right
    if scenario == "tc3":
        assert r.slope_azimuth.value == 90.0 and r.horizontal_direction.value == 90.0
    else:
        assert r.jitter_axis.value == 0.0 and r.attitude_jitter.value > 0.5


def test_physics_draws_reach_the_model_and_leave_the_landings_draws_alone():
    """The physics targets are drawn after everything else: randomizing them leaves every
    other parameter of the episode as it was, and each drawn value is what the model gets."""
    from lunar_exp.config import plain
    from lunar_exp.sim.episode import PHYSICS, PHYSICS_KEYS, apply_episode, sample_episode
    from lunar_exp.sim.model import build_model

    drawn = {"motor_armature": [0.5, 3.0], "ankle_stiffness": [30.0, 400.0],
             "soil_damping_ratio": [0.2, 0.9], "yield_pressure": [2.0, 15.0],
             "interface_friction": [0.5, 0.9]}
    cfg = compose([])
    fixed = {**plain(cfg.randomization),          # every physics target at its nominal value
             **{k: {"distribution": "fixed", "value": OmegaConf.select(cfg, PHYSICS_KEYS[k])}
                for k in PHYSICS}}
    rand = {**fixed, **{k: {"distribution": "uniform", "range": r} for k, r in drawn.items()}}
    a = sample_episode(rand, plain(cfg.env), np.random.RandomState(3))
    b = sample_episode(fixed, plain(cfg.env), np.random.RandomState(3))
    for name in TARGETS:
        if name not in PHYSICS:
            assert np.array_equal(getattr(a, name), getattr(b, name)), name
    np.testing.assert_array_equal(a.rocks, b.rocks)
    for name in PHYSICS:
        nominal = OmegaConf.select(cfg, PHYSICS_KEYS[name])
        lo, hi = drawn.get(name, (nominal, nominal))
        assert getattr(b, name) == pytest.approx(nominal), name
        assert lo <= getattr(a, name) <= hi and (name not in drawn or getattr(a, name) != nominal)
    c = build_model(cfg)
    apply_episode(c.model, c.index, a, cfg.robot, c.calibration)
    assert (c.model.dof_armature[c.index.motor_dofs] == a.motor_armature).all()
    assert (c.model.tendon_armature[c.index.knee_drives] == a.motor_armature).all()
    assert (c.model.jnt_stiffness[c.index.ankles] == a.ankle_stiffness).all()
    r = cfg.robot.leg.foot_radius
    assert c.model.dof_frictionloss[c.index.sinkage_dof] == pytest.approx(
        [a.yield_pressure * 1000 * math.pi * r * r] * 4)
    # the pad slides at tan(delta), delta its interface friction angle
    assert c.model.geom_friction[c.index.terrain, 0] == pytest.approx(
        math.tan(math.radians(a.friction_angle * a.interface_friction)))
    # the soil's damping: B = 2 zeta sqrt(K) of the direct solref
    k = -c.model.geom_solref[c.index.plane, 0]
    assert -c.model.geom_solref[c.index.plane, 1] == pytest.approx(
        2 * a.soil_damping_ratio * math.sqrt(k))


@pytest.mark.parametrize("offset", [(0.1, 0.0), (0.0, -0.1)])
def test_the_com_offset_shifts_the_load_between_the_legs(offset):
    """randomization.com_offset moves the body's CoM: standing, the legs on its side carry
    the share the lever rule gives (MuJoCo ignores body_ipos on a body compiled as sameframe)."""
    from lunar_exp.sim import names as N
    from lunar_exp.sim.robot_params import body_mass

    cfg = compose(["randomization=none", "env.slope=0", "env.protrusions.count=0"])
    mass = 250.0
    c, m, d, _ = placed(cfg, total_mass=mass, vertical_velocity=0.0, horizontal_velocity=0.0,
                        slope=0.0, initial_gap=0.002, attitude_jitter=0.0, protrusion_count=0,
                        com_offset=offset)
    for _ in range(int(3.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    load = np.array([c.layout.get(d.sensordata, N.s_foot_touch(leg))[0] for leg in N.LEGS])
    feet = np.array([c.layout.get(d.sensordata, N.s_foot_pos(leg))[:2] for leg in N.LEGS])
    axis = 0 if offset[0] else 1
    shift = offset[axis] * body_mass(cfg.robot, mass) / mass        # the whole robot's CoM
    side = np.sign(feet[:, axis]) == np.sign(offset[axis])
    lever = np.abs(feet[:, axis]).mean()
    share = load[side].sum() / load.sum()
    # lever rule: the legs on the offset's side carry (L + s) / 2L
    assert share == pytest.approx((lever + abs(shift)) / (2 * lever), abs=0.15 * abs(shift) / lever)
