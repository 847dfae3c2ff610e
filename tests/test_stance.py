"""The regolith contact as the soil table gives it, measured on the standing robot, and a
landing on the steepest slope that does not creep."""
import numpy as np
import pytest

from lunar_exp.analysis.stance import landing, placed, standing_stiffness
from lunar_exp.config import compose

FLAT = ["randomization=none", "env.slope=0", "env.protrusions.count=0"]


@pytest.mark.parametrize("friction_angle", [30.0, 37.5, 45.0])
@pytest.mark.parametrize("stiffness_modulus", [840.0, 2800.0])
def test_soil_stiffness_is_the_tables_at_every_friction(friction_angle, stiffness_modulus):
    ratio = standing_stiffness(compose(FLAT), friction_angle, stiffness_modulus)
    assert ratio == pytest.approx(1.0, abs=0.05)


# A splayed stance whose feet hold a tangential load at rest (up to ~1.1 x the normal one where
# the soil's friction lets them).
TRACTION = ["robot.leg.foot_shape=ellipsoid", "robot.leg.ankle.stiffness=20",
            "robot.nominal_posture_deg.hip_pitch=-33", "robot.nominal_posture_deg.knee_pitch=-11",
            "robot.spring.thigh_anchor=taut_at_stance"]


@pytest.mark.parametrize("friction_angle", [30.0, 55.0])
def test_feet_under_traction_stand_at_the_tables_stiffness_with_stiff_friction_rows(friction_angle):
    cfg = compose(FLAT + TRACTION + ["env.solver.impratio=100"])
    assert standing_stiffness(cfg, friction_angle, 1500.0) == pytest.approx(1.0, abs=0.05)


def test_soft_friction_rows_let_the_traction_move_the_normal_stiffness():
    # Why env.solver.impratio is high: with MuJoCo's default 1 the noslip pass's friction
    # forces shift the normal ones (on the TRACTION stance 1.2 x the table's at 30 deg, 1.46 x
    # at 45, 0.65 x at 55).
    cfg = compose(FLAT + TRACTION + ["env.solver.impratio=1"])
    assert abs(standing_stiffness(cfg, 30.0, 1500.0) - 1.0) > 0.1


def test_the_pyramidal_cone_would_miss_the_tables_stiffness():
    # Why env.solver.cone is elliptic: the same calibration on the pyramidal cone reads the
    # table's stiffness at no friction of the soil's range (impratio 100: 1.7 x at 30 and 45
    # deg) or only at the one it is calibrated at (impratio 1: 4.5 x at 30 deg, 1.0 x at 45).
    cfg = compose(FLAT + ["env.solver.cone=pyramidal"])
    assert standing_stiffness(cfg, 30.0, 1500.0) > 1.5


def _settling(cfg):
    """8 s landing of the nominal posture on 8 deg at friction angle 30 deg (the soil table's low
    end): -> (slip per foot over the last 4 s in mm, max base speed from 6 s in mm/s)."""
    r = landing(cfg, friction_angle=30.0, vertical_velocity=0.5)
    dt, n = r["dt"], len(r["slip_speed"])
    return 1000 * (r["slip_speed"][n // 2:] * dt).sum(0), 1000 * r["base_speed"][int(6 / dt):].max()


SLOPE = ["randomization=none", "env.slope=8", "env.protrusions.count=0"]


def test_the_nominal_stance_lands_and_comes_to_rest_without_creeping():
    slip, speed = _settling(compose(SLOPE))
    assert (slip < 1.0).all()
    assert speed < 5.0


def test_without_noslip_the_feet_creep_down_the_slope():
    slip, _ = _settling(compose(SLOPE + ["env.solver.noslip_iterations=0"]))
    assert slip.max() > 5.0


@pytest.mark.parametrize("hip_link", [0.0, 0.2])
def test_leg_sensor_reads_the_legs_wrench_on_the_body_compression_positive(hip_link):
    """Standing at rest, each leg's wrench on the body (its six-axis sensor, negated MuJoCo
    reading) equals the ground's force on its foot plus the leg's weight, moments about the
    mount, in the mount's frame: FZ > 0 under load (and MY = -FZ x the foot's outboard distance,
    as the paper's negative MY of every leg shows), with the pitch axis on the mount or a hip
    link out from it."""
    import mujoco

    from lunar_exp.analysis.record import Recording
    from lunar_exp.analysis.tables import leg_wrench
    from lunar_exp.sim import names as N

    cfg = compose(FLAT + [f"robot.leg.hip_pitch_offset={hip_link}"])
    c, m, d, _ = placed(cfg, vertical_velocity=0.0, slope=0.0)
    for _ in range(2000):
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    mujoco.mj_rnePostConstraint(m, d)
    rec = Recording(layout=c.layout, sensordata=d.sensordata[None].copy(), info={}, dt=0.002,
                    substeps=1, body_mass=0.0, gravity=1.62, gear_ratio=1.0, contact_threshold=1.0)
    sensed = leg_wrench(rec)[0]                                   # (4, 6)
    f6 = np.zeros(6)
    for j, leg in enumerate(N.LEGS):
        site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, c.index.prefix + N.leg_ft_site(leg))
        p0, rot = d.site_xpos[site], d.site_xmat[site].reshape(3, 3)
        hip = m.site_bodyid[site]
        force = m.body_subtreemass[hip] * m.opt.gravity
        moment = np.cross(d.subtree_com[hip] - p0, force)
        for k in range(d.ncon):
            g1, g2 = d.contact.geom1[k], d.contact.geom2[k]
            if c.index.feet[j] not in (g1, g2):
                continue
            mujoco.mj_contactForce(m, d, k, f6)
            f = d.contact.frame[k].reshape(3, 3).T @ f6[:3]     # on geom2, world frame
            f = f if g2 == c.index.feet[j] else -f
            force, moment = force + f, moment + np.cross(d.contact.pos[k] - p0, f)
        expect = np.concatenate([rot.T @ force, rot.T @ moment])
        np.testing.assert_allclose(sensed[j], expect, atol=0.5)
        assert sensed[j, 2] > 50.0                                 # compression reads +FZ


# a knee spring preloaded at the nominal posture on a heavy drive train: its legs ring in flight
# for over a second (the placement waits until they are still)
PRELOADED = ["robot.spring.thigh_anchor=0.05", "robot.spring.shank_anchor=0.185",
             "robot.nominal_posture_deg.knee_pitch=-46"]


@pytest.mark.parametrize("legs", [[], PRELOADED], ids=["conf", "preloaded_spring"])
def test_the_landing_speed_is_the_touchdown_speed(legs):
    """The paper's landing velocities are at touchdown: the release speed and gap make the
    free fall end at exactly the episode's vertical speed (0.3 m/s: from a lowered gap)."""
    import mujoco

    cfg = compose(["randomization=none", "env.protrusions.count=0", *legs])
    for v, slope in ((0.3, 0.0), (0.8, 8.0)):
        c, m, d, _ = placed(cfg, vertical_velocity=v, slope=slope, initial_gap=0.06)
        while d.ncon == 0:
            vz = -d.qvel[c.index.free_dof + 2]
            mujoco.mj_step(m, d)
        assert vz == pytest.approx(v, rel=0.01)


def test_a_spring_taut_at_the_stance_is_at_its_free_length_there_and_holds_no_preload():
    """robot.spring.thigh_anchor=taut_at_stance: the anchor where the spring is exactly its free
    length at the nominal knee angle, so the legs hang in flight at the nominal posture (the
    PD holds nothing against it) and the spring pulls as soon as the knee folds further."""
    import copy

    import mujoco

    from lunar_exp.config import plain
    from lunar_exp.sim.episode import flight_posture
    from lunar_exp.sim.model import build_model
    from lunar_exp.sim.robot_params import nominal_posture

    for knee in (-46.0, -20.0):
        cfg = compose(["randomization=none", "robot.spring.thigh_anchor=taut_at_stance",
                       f"robot.nominal_posture_deg.knee_pitch={knee}"])
        c = build_model(cfg)
        m = copy.deepcopy(c.model)
        d = mujoco.MjData(m)
        q = nominal_posture(plain(cfg.robot))
        d.qpos[c.index.joint_qpos] = q
        mujoco.mj_fwdPosition(m, d)
        free = cfg.robot.spring.free_length                   # Table 1
        assert d.ten_length[c.index.springs] == pytest.approx([free] * 4, abs=1e-9)
        hang = flight_posture(m, d, c.index, q)[c.index.joint_qpos]
        np.testing.assert_allclose(hang[c.index.knee_slots], q[c.index.knee_slots], atol=1e-3)


def test_a_spring_no_anchor_can_make_taut_is_refused_in_one_line():
    from lunar_exp.validate import ConfigError, validate

    cfg = compose(["robot.spring.thigh_anchor=taut_at_stance", "robot.spring.shank_anchor=0.3",
                   "robot.nominal_posture_deg.knee_pitch=-90"])
    with pytest.raises(ConfigError, match="robot.spring.thigh_anchor=taut_at_stance"):
        validate(cfg)
