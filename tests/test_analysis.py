"""Table builders, phase splitter and report on small or synthetic data."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from lunar_exp.analysis import tables as T
from lunar_exp.analysis.phases import phase_stats
from lunar_exp.analysis.record import Recording, record_episode
from lunar_exp.analysis.touchdowns import contact_intervals
from lunar_exp.config import compose
from lunar_exp.envs.composer_env import make_composer_env
from lunar_exp.envs.factory import scenario_randomization
from lunar_exp.rl.policies import NominalPolicy
from lunar_exp.sim import names as N
from lunar_exp.task.landing import split_phases


def test_phase_splitter_on_synthetic_signals():
    touched = np.array([0, 0, 1, 1, 1, 1, 1, 1], bool)
    v_n = np.array([-0.5, -0.5, -0.4, -0.1, 0.02, -0.05, 0.0, 0.01])
    np.testing.assert_array_equal(split_phases(touched, v_n), [0, 0, 1, 1, 2, 2, 2, 2])
    # a body still descending at the end never reaches stabilization
    np.testing.assert_array_equal(split_phases(touched, -np.ones(8)), [0, 0, 1, 1, 1, 1, 1, 1])


def test_contact_intervals():
    f = np.zeros((10, 2))
    f[2:4, 0] = 50
    f[6:, 0] = 80
    iv = contact_intervals(f, 1.0, 0.002)
    assert [(round(s, 3), round(d, 3)) for s, d in iv[0]] == [(0.004, 0.004), (0.012, 0.008)]
    assert iv[1] == []


@pytest.fixture(scope="module")
def synthetic():
    """A 3-control-step Recording of zeros with hand-placed readings."""
    cfg = compose(["scenario=tc1"])
    env = make_composer_env(cfg, seed=0)
    env.reset()
    layout = env.task.compiled.layout
    S = 10
    sd = np.zeros((3 * S, env.physics.model.nsensordata))
    sd[:, layout.slices[N.S_QUAT]] = [1, 0, 0, 0]
    sd[5, layout.slices[N.s_jointvel("fl_hip_pitch")]] = 1.0
    sd[5, layout.slices[N.s_jointvel("fl_knee_pitch")]] = 0.5
    sd[7, layout.slices[N.s_torque("rr_knee_pitch")]] = -120.0
    sd[4:9, layout.slices[N.s_foot_touch("fr")]] = 200.0
    sd[20:, layout.slices[N.s_foot_touch("fr")]] = 150.0
    sd[6, layout.slices[N.s_leg_force("rl")]] = [10.0, -300.0, 40.0]   # body on leg (MuJoCo)
    info = {"phase": np.array([0, 1, 2]), "compression": np.array([0.0, 0.05, 0.06]),
            "roll": np.array([0.5, -3.0, 1.0]), "pitch": np.array([0.2, 1.0, -0.4]),
            "clearance": np.zeros(3), "v_n": np.zeros(3), "contact_count": np.zeros(3)}
    return Recording(layout=layout, sensordata=sd, info=info, dt=0.002, substeps=S,
                     body_mass=200.0, gravity=1.62, gear_ratio=100.0, contact_threshold=1.0)


def test_motor_speed_maps_the_pfbm_knee(synthetic):
    rpm = T.motor_speed_rpm(synthetic)
    per_rad_s = 100 * 60 / (2 * math.pi)
    assert rpm[0, 1] == pytest.approx(1.0 * per_rad_s)           # hip pitch motor
    assert rpm[0, 2] == pytest.approx(1.5 * per_rad_s)           # knee motor: q_hip + q_knee
    assert rpm[1:].max() == 0
    tq = T.joint_torque(synthetic)
    assert tq[3, 2] == 120.0 and tq.sum() == 120.0


def test_the_output_torque_reading_takes_the_drive_train_off_the_command(synthetic):
    """`output`: tau - J qdd - b qd on each motor coordinate (the PFBM knee's is q_hip + q_knee),
    qdd by central differences over the substeps."""
    import dataclasses
    from types import SimpleNamespace

    with pytest.raises(ValueError, match="episode"):
        T.joint_torque(synthetic, "output")
    with pytest.raises(ValueError, match="torque reading 'strain'"):
        T.joint_torque(synthetic, "strain")
    rec = dataclasses.replace(synthetic, episode=SimpleNamespace(motor_armature=2.0,
                                                                  motor_damping=3.0))
    tq = T.joint_torque(rec, "output")
    # fl's hip pitch turns at 1 rad/s for substep 5 only: qdd = +-1 / (2 dt) on substeps 4, 6
    # and damping 3 N m on 5; its knee motor turns at 1.5 rad/s
    assert tq[0, 1] == pytest.approx(2.0 / (2 * 0.002))
    assert tq[0, 2] == pytest.approx(1.5 * 2.0 / (2 * 0.002))
    assert tq[3, 2] == 120.0                         # no motion: the command itself
    np.testing.assert_array_equal(T.joint_torque(rec, "motor"), T.joint_torque(synthetic))


def test_touchdowns_wrench_and_attitude(synthetic):
    td = T.touchdowns_ms(synthetic)
    assert td == [[], [10.0, "rest"], [], []]
    w = T.leg_wrench_peaks(synthetic)
    # the leg's wrench on the body: MuJoCo's reading negated, signed value of largest size
    np.testing.assert_allclose(w[2, :3], [-10.0, 300.0, -40.0])
    att = T.attitude(synthetic)
    np.testing.assert_allclose(att["max_deviation"], 0.0)
    md = T.tables_markdown(synthetic, "tc1", "synthetic")
    # fl's hip pitch motor ran at 954.93 rpm: tc1 leg 1 measured 911, max 911 (+4.8 %)
    assert "| hip pitch | motor speed (rpm) | 911.00 | 954.93 | +4.8 | 911.00 | 954.93 | +4.8 |" in md
    cmp = T.comparison(synthetic, "tc1")
    assert cmp["deviation_pct"]["knee_pitch"]["torque"]["leg1"] == -100.0   # fl knee read 0
    assert cmp["deviation_pct"]["knee_pitch"]["torque"]["max"] == pytest.approx(100 * (120 / 35.87 - 1))


def test_phase_stats_on_synthetic(synthetic):
    st = {s["phase"]: s for s in phase_stats(synthetic)}
    assert st["contact_preparation"]["duration_s"] == pytest.approx(0.02)
    assert st["energy_dissipation"]["compression_m"] == pytest.approx(0.05)
    assert st["energy_dissipation"]["max_attitude_deg"] == 3.0              # |roll| in that step
    assert st["contact_preparation"]["touchdowns"] == 1 and st["stabilization"]["touchdowns"] == 1


def test_tables_on_a_recorded_short_episode():
    cfg = compose(["scenario=tc1"])
    rec = record_episode(cfg, NominalPolicy(), scenario_randomization(cfg), seed=0, max_steps=40)
    assert rec.sensordata.shape[0] == 400
    rpm, tq = T.motor_speed_rpm(rec), T.joint_torque(rec)
    assert rpm.shape == tq.shape == (4, 3) and (rpm[:, 1] > 0).all()
    assert (tq <= cfg.robot.pd.torque_limit + 1e-9).all()
    assert all(len(t) >= 1 for t in T.touchdowns_ms(rec))       # every foot touched down
    peaks = T.leg_wrench_peaks(rec)
    # a landed leg pushes the body up (FZ > 0) with its foot outboard of the mount (MY < 0)
    assert (peaks[:, 2] > 0).all() and (peaks[:, 4] < 0).all()


@pytest.mark.slow
def test_report_on_two_tiny_runs(tmp_path):
    from lunar_exp.report import main as report
    from lunar_exp.train import run

    tiny = ["+experiment=smoke", "wandb.mode=disabled", "algo.total_frames=1024", "eval.every=1"]
    for variant, seed in (("paper", 0), ("paper", 1), ("no_peak", 0)):
        run(compose(tiny + [f"reward={variant}", f"seed={seed}"]), tmp_path / f"{variant}{seed}",
            choices={"reward": variant}, progress=False)
    out = report([str(tmp_path), "--out", str(tmp_path / "rep")])
    md = (out / "report.md").read_text()
    assert "| paper | 0,1 | 1024 |" in md and "| no_peak | 0 | 1024 |" in md and "+-" in md
    assert (out / "learning_curves.png").stat().st_size > 1000
    data = json.loads((out / "report.json").read_text())
    assert data["paper"]["eval/return"]["n"] == 2


@pytest.mark.slow
def test_submitit_local_sweep_runs_jobs_as_subprocesses(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "lunar_exp.train", "-m", "seed=0,1", "+experiment=smoke",
         "algo.total_frames=1024", "wandb.mode=disabled", "hydra/launcher=submitit_local",
         f"hydra.sweep.dir={tmp_path}"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    runs = sorted(p.parent for p in tmp_path.rglob("metrics.jsonl"))
    assert len(runs) == 2 and list(tmp_path.glob(".submitit/*"))
    infos = [json.loads((r / "run_info.json").read_text()) for r in runs]
    assert {i["seed"] for i in infos} == {0, 1}
    assert {i["group"] for i in infos} == {tmp_path.name}          # one wandb group per sweep


@pytest.mark.slow
def test_report_scores_the_baselines_on_the_runs_episodes(tmp_path):
    from lunar_exp.evaluate import load_policy, policy_config
    from lunar_exp.envs.factory import make_env, periodic_stream, scenario_randomization
    from lunar_exp.report import main as report
    from lunar_exp.rl.policies import evaluate_policy
    from lunar_exp.task.metrics import summarize
    from lunar_exp.train import run

    cfg = compose(["+experiment=smoke", "wandb.mode=disabled", "algo.total_frames=512"])
    run(cfg, tmp_path / "run", choices={"reward": "paper"}, progress=False)
    out = report([str(tmp_path / "run"), "--out", str(tmp_path / "rep"),
                  "--baselines", "nominal,impedance"])
    data = json.loads((out / "report.json").read_text())
    assert {"baseline: nominal", "baseline: impedance"} <= set(data)
    # the nominal row is the nominal posture on the run's own periodic evaluation episodes
    # (validation ones; about the nominal posture, whatever the run's base)
    ev = policy_config(compose(["policy=nominal", "+experiment=smoke"], config_name="evaluate"))
    assert periodic_stream(ev) == "tune"
    env = make_env(ev, ev.eval.episodes, seed=ev.eval.seed, randomization=scenario_randomization(ev),
                   purpose=periodic_stream(ev))
    direct = summarize(evaluate_policy(env, load_policy(ev)[0], ev.eval.episodes, ev.env.episode_steps))
    assert data["baseline: nominal"]["eval/return"]["mean"] == pytest.approx(direct["return"])
    assert "| baseline: impedance | - | - |" in (out / "report.md").read_text()


def test_knee_spring_length_is_the_leg_plane_s_triangle():
    """The knee spring's length from a pose is MuJoCo's tendon between its anchors:
    l^2 = (T - a)^2 + b^2 - 2 (T - a) b cos(knee) (docs/formulation.md, "Tension spring"), and
    its stretch counts only what exceeds the free length."""
    from types import SimpleNamespace

    from lunar_exp.sim.model import build_model

    cfg = compose(["randomization=none"])
    c = build_model(cfg)
    knees = c.index.joint_qpos[c.index.knee_slots]
    qpos = np.tile(c.model.qpos0, (3, 1))
    angles = np.radians([0.0, -30.0, -90.0])
    qpos[:, knees] = angles[:, None]
    rec = SimpleNamespace(model=c.model, qpos=qpos)
    from lunar_exp.sim.robot_params import spring_thigh_anchor

    d, b = cfg.robot.leg.thigh_length - spring_thigh_anchor(cfg.robot), cfg.robot.spring.shank_anchor
    expect = np.sqrt(d * d + b * b - 2 * d * b * np.cos(angles))
    np.testing.assert_allclose(T.spring_length(rec), np.tile(expect[:, None], (1, 4)), atol=1e-9)
    stretch = T.spring_stretch_mm(rec)
    free = cfg.robot.spring.free_length
    assert stretch["free_length_mm"] == pytest.approx(1000 * free)
    assert stretch["max_stretch_mm"] == pytest.approx([round(1000 * (expect[2] - free), 1)] * 4)
