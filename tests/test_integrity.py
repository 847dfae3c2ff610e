"""No bad input, fault or crafted file corrupts a run, a result or the machine.

Each malformed input is given to the entry point as a user would (sys.argv, in process for
speed): exit 2, one line on stderr naming the key or file, no traceback, no run dir created."""
import json
import shutil
import socket
import subprocess
import sys
import tempfile
import textwrap
import threading
from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from lunar_exp.config import compose
from lunar_exp.rl import checkpoint as ckpt_io
from lunar_exp.train import run

SMOKE = ["+experiment=smoke", "wandb.mode=disabled", "eval.every=0", "algo.total_frames=1024"]

# (overrides, what the one-line message must name)
BAD_TRAIN = [
    (["seed=-1"], "seed"), (["seed=4294967296"], "seed"), (["seed=1.5"], "seed"),
    (["seed=abc"], "seed"), (["threads=0"], "threads"), (["device=banana"], "device"),
    (["device=cuda:99"], "device=cuda:99: this machine has"),
    (["task.observation.extra=[gyro]"], "task.observation.extra: unknown terms ['gyro']"),
    (["task.observation.extra=[accelerometer,accelerometer]"], "task.observation.extra"),
    (["task.observation.extra=accelerometer"], "task.observation.extra"),
    (["algo.activation=swish"], "algo.activation"), (["algo.critic_inputs=oracle"], "algo.critic_inputs"), (["algo.hidden=[0]"], "algo.hidden"),
    (["algo.hidden=[]"], "algo.hidden"), (["algo.lr=-1"], "algo.lr"), (["algo.lr=nan"], "algo.lr"),
    (["algo.gamma=1.5"], "algo.gamma"), (["algo.epochs=0"], "algo.epochs"),
    (["algo.kl_stop=batch"], "algo.kl_stop"),
    (["algo.num_envs=0"], "algo.num_envs"), (["algo.num_envs=100000"], "algo.num_envs"),
    (["algo.rollout_length=0"], "algo.rollout_length"),
    (["algo.frames_per_batch=2048"], "use algo.rollout_length"),
    (["+algo.frames_per_batch=2048"], "use algo.rollout_length"),
    (["algo.minibatch_size=65536"], "algo.minibatch_size"),
    (["algo.total_frames=100"], "algo.total_frames"), (["algo.collector=fast"], "algo.collector"),
    (["algo.matmul_dtype=fp8"], "algo.matmul_dtype"), (["algo.name=sac"], "algo.name"),
    (["robot.body.size=[1,2]"], "robot.body.size"), (["robot.body.size=[1,2,-3]"], "robot.body.size"),
    (["robot.total_mass=10"], "robot.total_mass"), (["robot.pd.kp=0"], "robot.pd.kp"),
    (["robot.nominal_posture_deg.knee_pitch=500"], "robot.nominal_posture_deg.knee_pitch"),
    (["env.slope=120"], "env.slope"), (["env.physics_timestep=0.003"], "env.control_timestep"),
    (["env.episode_steps=0"], "env.episode_steps"), (["env.gravity=-1.62"], "env.gravity"),
    (["env.solver.cone=round"], "env.solver.cone"), (["env.solver.integrator=RK4"], "env.solver.integrator"),
    (["env.solver.iterations=-1"], "env.solver.iterations"),
    (["env.divergence_velocity=-1"], "env.divergence_velocity"),
    (["env.protrusions.max_count=1000000"], "env.protrusions.max_count"),
    (["env.protrusions.count=20"], "env.protrusions.count"),
    (["env.protrusions.radius=[0.2,0.1]"], "env.protrusions.radius"),
    (["env.soil.impedance=1.5"], "env.soil.impedance"), (["env.backend=gpu"], "env.backend"),
    (["+env.foo=1"], "env.foo"), (["env.nokey=1"], "env.nokey"),
    (["task.limits.lin_acc.limit=20"], "task.limits.lin_acc.limit"),
    (["task.success.window=100"], "task.success.window"),
    (["task.success.contact_ratio=2"], "task.success.contact_ratio"),
    (["task.observation.frame=body"], "task.observation.frame"),
    (["task.action.space=torques"], "task.action.space"),
    (["task.action.space=gains", "task.action.base=nominal"], "task.action.space"),
    (["task.action.space=gains", "task.action.gains.stiffness_factor=0.5"],
     "task.action.gains.stiffness_factor"),
    (["reward.terms.alive.weight=nan"], "reward.terms.alive.weight"),
    (["reward.terms.alive.weight=-inf"], "reward.terms.alive.weight"),
    (["reward.terms.alive.weight=banana"], "reward.terms.alive.weight"),
    (["reward.terms.success.weight=-250"], "reward.terms.success.weight"),
    (["+reward.terms.jump.weight=1"], "reward.terms.jump"),
    (["reward.terms.height_barrier.params.floor=abc"], "reward.terms.height_barrier.params.floor"),
    (["reward.terms.attitude.params.gated=3"], "reward.terms.attitude.params.gated"),
    (["+reward.foo=1"], "reward.foo"), (["reward.dt_scaled=banana"], "reward.dt_scaled"),
    (["reward=nope"], "reward/nope"), (["~reward"], "reward"),
    (["randomization.slope.range=[0,nan]"], "randomization.slope.range"),
    (["randomization.total_mass.range=[400,300]"], "randomization.total_mass.range"),
    (["randomization.total_mass.distribution=normal"], "randomization.total_mass.distribution"),
    (["randomization.protrusion_count.range=[0,50]"], "randomization.protrusion_count"),
    (["+randomization.gravity.distribution=fixed"], "randomization.gravity"),
    (["scenario=tc9"], "scenario/tc9"), (["eval.episodes=0"], "eval.episodes"),
    (["eval.every=-1"], "eval.every"), (["checkpoint.every=-1"], "checkpoint.every"),
    (["wandb.mode=cloud"], "wandb.mode"), (["env.slope=[1"], "[1"),
    (["resume=/no/such/file.pt"], "resume"),
    # a sweep is checked job by job; --cfg composes too
    (["-m", "seed=0,1", "env.slope=0,95"], "env.slope=95"), (["-m", "env.slop=0,8"], "env.slop"),
    (["--cfg", "job", "rewrd=paper"], "+rewrd=paper"),
    (["+experiment=smoke", "algo.hidden=[8,8]", "resume=__CHECKPOINT__"], "algo.hidden"),
    (["+experiment=smoke", "algo.total_frames=1024", "resume=__CHECKPOINT__"],
     "algo.total_frames=1024: at or below the 1024 frames"),
    (["reward=world_frame"], "no longer a reward option; use variant=world_frame"),
    (["env.protrusions.radius=[-0.2,-0.1]"], "env.protrusions.radius"),
    (["env.protrusions.radius=[0,0]"], "env.protrusions.radius"),
    (["env.protrusions.height_fraction=[-1,2]"], "env.protrusions.height_fraction"),
    (["robot.total_mass=1e300"], "robot.total_mass"),
    (["+experiment=smoke", "algo.minibatch_size=300"], "algo.minibatch_size=300: does not divide"),
    (["train_boundary.share=0.25", "train_boundary.targets=[]"], "train_boundary.targets (empty)"),
    (["train_boundary.targets=[slope,slope]"], "train_boundary.targets"),
    # a sweep is checked whole: every job Hydra's basic sweeper would run, glob() expanded
    (["-m", "reward=glob(no_peak*)", "env.slope=95"], "env.slope=95: allowed range"),
    (["-m", "env.episode_steps=400,10", "task.success.window=0.1,1.0"],   # the last job only
     "task.success.window=1.0: longer than the episode"),
    pytest.param(["-m", "env.slope=range(0,91)"], "env.slope=90: allowed range",  # job 91
                 marks=pytest.mark.slow),
    (["-m", "env.slope=interval(0,8)"], "cannot expand an interval()"),
    (["-m", "reward=glob(zz*)"], "reward=glob(zz*): expands to no value"),
    (["-m", "seed=range(0,100000)", "env.slope=0,8"], "200000 jobs; at most 10000"),
    (["seed=0,1"], "seed=0,1: a sweep; add -m"),
    # sizes: bounded, or by the memory the run would need
    (["env.episode_steps=1000000000"], "env.episode_steps=1000000000: the run would need about"),
    (["algo.rollout_length=100000000"], "algo.rollout_length=100000000: the run would need about"),
    (["algo.collect_threads=100000"], "algo.collect_threads=100000: allowed range [1, 256]"),
    (["threads=1000"], "threads=1000: allowed range [1, 256]"),
    (["algo.hidden=[100000]"], "algo.hidden"),
    (["env.gravity=1e300"], "env.gravity=1e+300: allowed range (0, 30.0]"),
    (["env.physics_timestep=1e-7"], "env.physics_timestep=1e-07: 200000 physics steps per control"),
    # accepted nonsense
    (["reward.terms.height_barrier.params.floor=0"], "reward.terms.height_barrier.params.floor=0: must be > 0"),
    (["reward.terms.height_barrier.params.floor=-0.15"], "reward.terms.height_barrier.params.floor"),
    (["env.episode_steps=1", "task.success.window=0.01"],
     "task.success.window=0.01: shorter than one control step"),
]


def _ids(cases):
    return [" ".join((c.values if hasattr(c, "values") else c)[0]) for c in cases]


def _cli(monkeypatch, capsys, module, argv, run_dir):
    monkeypatch.setattr(sys, "argv", [module, *argv, f"hydra.run.dir={run_dir}",
                                      f"hydra.sweep.dir={run_dir}"])
    mod = __import__(module, fromlist=["main"])
    with pytest.raises(SystemExit) as exit_:
        mod.main()
    err = capsys.readouterr().err.strip()
    return exit_.value.code, err


def _refused(code, err, needle, run_dir):
    assert code == 2, err
    assert len(err.splitlines()) == 1, err
    assert "Traceback" not in err and needle in err, err
    assert not run_dir.exists()             # nothing created: the dir can be used as is


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    d = tmp_path_factory.mktemp("trained")
    run(compose(SMOKE), d, progress=False)
    return d / "checkpoints" / "final.pt"


@pytest.mark.parametrize("argv, needle", BAD_TRAIN, ids=_ids(BAD_TRAIN))
def test_train_refuses_in_one_line(monkeypatch, capsys, tmp_path, checkpoint, argv, needle):
    argv = [a.replace("__CHECKPOINT__", str(checkpoint)) for a in argv]
    code, err = _cli(monkeypatch, capsys, "lunar_exp.train", argv, tmp_path / "run")
    _refused(code, err, needle, tmp_path / "run")


def test_a_sweep_is_every_job_hydra_would_run():
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    from lunar_exp.cli import _config_loader, _jobs

    over = ["seed=range(0,100)", "reward=glob(*)", "env.slope=0"]
    jobs = _jobs(over, multirun=True)
    rewards = sorted(p.stem for p in (Path(__file__).parent.parent / "conf" / "reward").glob("*.yaml"))
    assert len(jobs) == 100 * len(rewards) and len({tuple(j) for j in jobs}) == len(jobs)
    assert {j[1] for j in jobs} == {f"reward={r}" for r in rewards}
    parsed = OverridesParser.create(config_loader=_config_loader()).parse_overrides(over)
    assert jobs == BasicSweeper.split_arguments(parsed, None)[0]     # Hydra's own jobs, in order
    assert _jobs(["seed=1", "env.slope=0"], multirun=False) == [["seed=1", "env.slope=0"]]


def test_a_refused_run_dir_keeps_its_hydra_notes(monkeypatch, capsys, checkpoint):
    run_dir = checkpoint.parent.parent
    (run_dir / ".hydra").mkdir(exist_ok=True)
    (run_dir / ".hydra" / "overrides.yaml").write_text("ORIGINAL")
    monkeypatch.setattr(sys, "argv", ["lunar-train", *SMOKE, f"hydra.run.dir={run_dir}"])
    from lunar_exp.train import main
    with pytest.raises(SystemExit) as e:
        main()
    assert e.value.code == 2 and "already holds a run" in capsys.readouterr().err
    assert (run_dir / ".hydra" / "overrides.yaml").read_text() == "ORIGINAL"


@pytest.mark.slow
def test_one_bad_job_does_not_end_a_sweep(tmp_path):
    # The second job's update diverges; the third still runs.
    code = textwrap.dedent("""
        import sys
        from lunar_exp.rl.algorithms.ppo import PPO
        real = PPO._ppo_update
        def poisoned(self, data):
            if self.cfg.lr > 1e-3:
                data.set(("next", "reward"), data.get(("next", "reward")) * float("nan"))
            return real(self, data)
        PPO._ppo_update = poisoned
        from lunar_exp.train import main
        sys.argv = ["lunar-train", *sys.argv[1:]]
        main()
    """)
    p = subprocess.run([sys.executable, "-c", code, "-m", *SMOKE, "algo.lr=3e-4,1e-2,2e-4",
                        f"hydra.sweep.dir={tmp_path}"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr[-2000:]
    finals = sorted(q.parent.parent.name for q in tmp_path.rglob("final.pt"))
    assert len(finals) == 2 and "training stopped:" in p.stderr


def _bad_files(tmp, good):
    """name -> path of a checkpoint file that must be refused."""
    files = {"missing": tmp / "missing.pt", "directory": tmp}
    (tmp / "empty.pt").write_bytes(b"")
    files["empty"] = tmp / "empty.pt"
    (tmp / "random.pt").write_bytes(np.random.RandomState(0).bytes(4096))
    files["random bytes"] = tmp / "random.pt"
    blob = good.read_bytes()
    (tmp / "truncated.pt").write_bytes(blob[: len(blob) // 2])
    files["truncated"] = tmp / "truncated.pt"
    torch.save({"format": 2, "payload": _Payload(tmp / "pwned")}, tmp / "evil.pt")
    files["crafted pickle"] = tmp / "evil.pt"
    torch.save({"format": 99}, tmp / "future.pt")
    files["other format"] = tmp / "future.pt"
    ck = torch.load(good, weights_only=True)
    actor = ck["state"]["actor"]
    weight = next(k for k, v in actor.items() if v.ndim == 2)
    damaged = {"only a format": {"format": 2}, "no state": {k: v for k, v in ck.items() if k != "state"},
               "config a string": {**ck, "config": "x"}, "format true": {**ck, "format": True},
               "frames a string": {**ck, "frames": "many"},
               "no algo in config": {**ck, "config": {k: v for k, v in ck["config"].items() if k != "algo"}},
               "wrong layer sizes": {**ck, "state": {**ck["state"], "actor": {
                   **actor, weight: torch.zeros(actor[weight].shape[0] + 1, actor[weight].shape[1])}}}}
    for name, obj in damaged.items():
        torch.save(obj, tmp / f"{name.replace(' ', '_')}.pt")
        files[name] = tmp / f"{name.replace(' ', '_')}.pt"
    return files


class _Payload:
    def __init__(self, marker):
        self.marker = str(marker)

    def __reduce__(self):
        return (open, (self.marker, "w"))


BAD_FILES = ["missing", "directory", "empty", "random bytes", "truncated", "crafted pickle",
             "other format", "only a format", "no state", "config a string", "format true",
             "frames a string", "no algo in config", "wrong layer sizes"]


@pytest.mark.parametrize("kind", BAD_FILES)
def test_evaluate_and_resume_refuse_a_bad_checkpoint_file(monkeypatch, capsys, tmp_path,
                                                          checkpoint, kind):
    files = _bad_files(tmp_path, checkpoint)
    path = files[kind]
    code, err = _cli(monkeypatch, capsys, "lunar_exp.evaluate",
                     ["+experiment=smoke", f"checkpoint={path}"], tmp_path / "ev")
    _refused(code, err, str(path), tmp_path / "ev")
    code, err = _cli(monkeypatch, capsys, "lunar_exp.train", [*SMOKE, f"resume={path}"],
                     tmp_path / "tr")
    _refused(code, err, "resume", tmp_path / "tr")
    assert not (tmp_path / "pwned").exists()           # the crafted pickle never ran
    if kind not in ("missing", "directory"):            # the Python API: one line too
        import lunar_exp
        from lunar_exp.rl.checkpoint import CheckpointError
        with pytest.raises(CheckpointError, match=str(path)) as e:
            lunar_exp.load_policy(path)
        assert "\n" not in str(e.value)


MEANING = [(["robot.leg.thigh_length=0.6"], "another robot"),
           (["task.observation.frame=world"], "task.observation.frame"),
           (["task.observation.extra=[accelerometer]"], "task.observation.extra"),
           (["task.action.scale_deg=5"], "task.action.scale_deg"),
           (["task.action.residual=false"], "task.action.residual"),
           (["task.action.base=nominal"], "task.action.base"),
           (["task.action.space=gains"], "task.action.space"),
           (["env.control_timestep=0.04"], "env.control_timestep")]


@pytest.mark.parametrize("argv, needle", MEANING, ids=[a[0] for a, _ in MEANING])
def test_a_checkpoint_is_refused_under_another_meaning(monkeypatch, capsys, tmp_path,
                                                      checkpoint, argv, needle):
    code, err = _cli(monkeypatch, capsys, "lunar_exp.evaluate",
                     ["+experiment=smoke", f"checkpoint={checkpoint}", *argv], tmp_path / "ev")
    _refused(code, err, needle, tmp_path / "ev")
    code, err = _cli(monkeypatch, capsys, "lunar_exp.train",
                     [*SMOKE, "algo.total_frames=2048", f"resume={checkpoint}", *argv], tmp_path / "tr")
    _refused(code, err, needle, tmp_path / "tr")


def test_a_checkpoint_runs_on_its_own_controller_gains_unless_told_otherwise(
        monkeypatch, capsys, tmp_path, checkpoint):
    """After a retune (conf/controller changed), a residual about the controller still
    evaluates on the gains it was trained with; a gain named on the command line is honoured
    and then refused by the checkpoint's check, in one line."""
    ck = torch.load(checkpoint, weights_only=True)
    ck["config"]["task"]["action"]["base"] = "impedance"
    ck["config"]["controller"]["stiffness_scale"] = 1.234
    path = tmp_path / "retuned.pt"
    torch.save(ck, path)
    cfg = compose(ckpt_io.with_meaning(["policy=checkpoint", f"checkpoint={path}"]),
                  config_name="evaluate")
    assert cfg.controller.stiffness_scale == 1.234 and cfg.task.action.base == "impedance"
    ckpt_io.load(path, cfg)
    told = compose(ckpt_io.with_meaning(["policy=checkpoint", f"checkpoint={path}",
                                         "controller.stiffness_scale=0.5"]), config_name="evaluate")
    assert told.controller.stiffness_scale == 0.5
    with pytest.raises(ckpt_io.CheckpointError, match="controller.stiffness_scale=1.234"):
        ckpt_io.load(path, told)
    # the command line: with the gain named, it is refused (as is, it evaluates: the slow
    # test below)
    code, err = _cli(monkeypatch, capsys, "lunar_exp.evaluate",
                     ["+experiment=smoke", f"checkpoint={path}", "controller.stiffness_scale=0.5"],
                     tmp_path / "told")
    _refused(code, err, "controller.stiffness_scale=1.234", tmp_path / "told")
    # a path that is no checkpoint changes nothing here (its own check reports it)
    assert ckpt_io.with_meaning(["checkpoint=no/such.pt"]) == ["checkpoint=no/such.pt"]


@pytest.mark.slow
def test_the_evaluate_command_runs_a_checkpoint_on_its_own_gains(tmp_path, checkpoint):
    ck = torch.load(checkpoint, weights_only=True)
    ck["config"]["task"]["action"]["base"] = "impedance"
    ck["config"]["controller"]["stiffness_scale"] = 1.234
    torch.save(ck, tmp_path / "retuned.pt")
    out = subprocess.run([sys.executable, "-m", "lunar_exp.evaluate", "+experiment=smoke",
                          f"checkpoint={tmp_path / 'retuned.pt'}", "episodes=1", "media=false",
                          f"hydra.run.dir={tmp_path / 'ev'}"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "ev" / "eval.json").is_file()


@pytest.mark.slow
def test_a_residual_about_the_controller_needs_its_base_and_gains(tmp_path, checkpoint):
    based = ["task.action.base=impedance"]
    run(compose([*SMOKE, *based]), tmp_path / "based", progress=False)
    path = tmp_path / "based" / "checkpoints" / "final.pt"
    ckpt_io.load(path, compose(based))
    with pytest.raises(ckpt_io.CheckpointError, match="controller"):
        ckpt_io.load(path, compose([*based, "controller.stiffness_scale=1.0"]))
    with pytest.raises(ckpt_io.CheckpointError, match="task.action.base=impedance"):
        ckpt_io.load(path, compose(["task.action.base=nominal"]))
    # a checkpoint from before the key existed was trained about the nominal posture
    old = torch.load(checkpoint, weights_only=True)
    del old["config"]["task"]["action"]["base"]
    torch.save(old, tmp_path / "old.pt")
    ckpt_io.load(tmp_path / "old.pt", compose(["task.action.base=nominal"]))
    with pytest.raises(ckpt_io.CheckpointError, match="task.action.base=nominal"):
        ckpt_io.load(tmp_path / "old.pt", compose(based))


@pytest.mark.slow
def test_a_policy_with_the_accelerometer_trains_evaluates_and_carries_its_layout(tmp_path):
    from omegaconf import OmegaConf

    from lunar_exp.envs.factory import make_env
    from lunar_exp.rl.policies import checkpoint_policy, evaluate_policy

    extra = ["task.observation.extra=[accelerometer]"]
    run(compose([*SMOKE, *extra]), tmp_path / "imu", progress=False)
    path = tmp_path / "imu" / "checkpoints" / "final.pt"
    ck = ckpt_io.load(path, compose(extra))
    assert list(ck["observations"])[-1] == "accelerometer" and ck["observations"]["accelerometer"] == 3
    with pytest.raises(ckpt_io.CheckpointError, match=r"task.observation.extra=\['accelerometer'\]"):
        ckpt_io.load(path, compose([]))
    # what an evaluation rebuilds the env with: the overrides give the layout back
    over = ckpt_io.meaning_overrides(OmegaConf.to_container(compose([*SMOKE, *extra]), resolve=True))
    cfg = compose([*SMOKE, *over])
    assert list(cfg.task.observation.extra) == ["accelerometer"]
    _, policy, _ = checkpoint_policy(path, cfg)
    eps = evaluate_policy(make_env(cfg, 2, seed=0, purpose="eval"), policy, 2,
                          int(cfg.env.episode_steps))
    assert len(eps) == 2
    # a checkpoint whose recorded layout is not what its config selects is refused
    bad = torch.load(path, weights_only=True)
    bad["config"]["task"]["observation"]["extra"] = []
    torch.save(bad, tmp_path / "bad.pt")
    with pytest.raises(ckpt_io.CheckpointError, match="trained on observations"):
        ckpt_io.load(tmp_path / "bad.pt")


BAD_EVALUATE = [(["policy=random"], "policy"), (["policy=checkpoint"], "checkpoint"),
                (["policy=nominal", "episodes=0"], "episodes"),
                (["policy=nominal", "episodes=1.5"], "episodes"),
                (["policy=nominal", "scenario=tc9"], "scenario/tc9"),
                (["policy=nominal", "+foo=1"], "foo"),
                (["policy=impedance", "controller.damping_scale=-1"], "controller.damping_scale"),
                (["policy=nominal", "checkpoint=policies/residual_rollout32k.pt"],
                 "policy=nominal runs no checkpoint"),
                (["policy=impedance", "export=true"], "export=true"),
                (["policy=nominal", "env.episode_steps=100000000"],    # 32 episodes at once
                 "env.episode_steps=100000000: the run would need about"),
                (["policy=nominal", "-m", "scenario=glob(tc*)", "env.gravity=100"],
                 "env.gravity=100: allowed range")]


@pytest.mark.parametrize("argv, needle", BAD_EVALUATE, ids=_ids(BAD_EVALUATE))
def test_evaluate_refuses_in_one_line(monkeypatch, capsys, tmp_path, argv, needle):
    code, err = _cli(monkeypatch, capsys, "lunar_exp.evaluate", argv, tmp_path / "ev")
    _refused(code, err, needle, tmp_path / "ev")


# (argv, what the one line must name); __RUNS__: a trained run, __TMP__: a fresh folder
BAD_REPORT = [(["__TMP__/nope"], "nope"), (["__TMP__/done"], "no run dirs"),
              (["__RUNS__", "--include", "__TMP__/x.md"], "x.md"),
              (["__RUNS__", "--out", "__TMP__/done"], "already holds a report"),
              (["__RUNS__", "--bogus"], "--bogus"),
              (["__RUNS__", "--baselines", "nominal,pid"], "--baselines pid"),
              (["__RUNS__", "--out", "__TMP__/done/report.md"], "report.md: a file, not a directory"),
              (["__RUNS__", "--out", "__TMP__/done/report.md/sub"], "under __TMP__/done/report.md, a file"),
              (["__RUNS__", "--include", "__RUNS__/checkpoints/final.pt"], "final.pt: unreadable (not UTF-8)")]


def _report(argv, capsys):
    from lunar_exp.report import main as report

    with pytest.raises(SystemExit) as e:
        report(argv)
    return e.value.code, capsys.readouterr().err.strip()


@pytest.mark.parametrize("argv, needle", BAD_REPORT, ids=_ids(BAD_REPORT))
def test_report_refuses_in_one_line(capsys, tmp_path, checkpoint, argv, needle):
    (tmp_path / "done").mkdir()
    (tmp_path / "done" / "report.md").write_text("an earlier report")
    sub = {"__RUNS__": str(checkpoint.parent.parent), "__TMP__": str(tmp_path)}
    for k, v in sub.items():
        argv, needle = [a.replace(k, v) for a in argv], needle.replace(k, v)
    code, err = _report(argv, capsys)
    assert code == 2 and len(err.splitlines()) == 1 and needle in err, (argv, err)
    assert "Traceback" not in err
    assert (tmp_path / "done" / "report.md").read_text() == "an earlier report"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["done"]      # no --out made


def _run_dir(d, rows=None, info=None, config=None):
    """A run dir as training writes it: run_info.json, metrics.jsonl (rows: dicts or raw bytes
    lines), config.yaml."""
    d.mkdir(parents=True, exist_ok=True)
    info = {"seed": 0, "overrides": ["env.slope=0"], "total_frames": 1024} if info is None else info
    (d / "run_info.json").write_bytes(info if isinstance(info, bytes) else json.dumps(info).encode())
    rows = [{"frames": 512, "eval/return": 1.0}, {"frames": 1024, "eval/return": 2.0}] \
        if rows is None else rows
    (d / "metrics.jsonl").write_bytes(b"".join(
        (r if isinstance(r, bytes) else json.dumps(r).encode()) + b"\n" for r in rows))
    if config is not None:
        (d / "config.yaml").write_text(json.dumps(config))        # JSON is YAML
    return d


GOOD_ROW = {"frames": 512, "eval/return": 1.0}
# a damaged run dir: name -> (what to write, what the one line must name)
BAD_RUNS = {
    "invalid UTF-8": ({"rows": [b'{"frames": 1, "x": "\xff\xfe"}', GOOD_ROW]}, "metrics.jsonl:1: not UTF-8"),
    "not JSON": ({"rows": [b"{frames: 1}", GOOD_ROW]}, "metrics.jsonl:1: not JSON"),
    "a list": ({"rows": [[1, 2]]}, "metrics.jsonl:1: a JSON array, not an object"),
    "null": ({"rows": [GOOD_ROW, None]}, "metrics.jsonl:2: a JSON null, not an object"),
    "no frames": ({"rows": [{"iteration": 1, "eval/return": 1.0}]}, "metrics.jsonl:1: 'frames' is None"),
    "frames a string": ({"rows": [{"frames": "512"}]}, "metrics.jsonl:1: 'frames' is '512'"),
    "a string metric": ({"rows": [GOOD_ROW, {"frames": 1024, "eval/return": "high"}]},
                        "metrics.jsonl:2: 'eval/return' is 'high'"),
    "run_info a list": ({"info": [1]}, "run_info.json: a JSON array, not an object"),
    "run_info not UTF-8": ({"info": b'{"seed": "\xff"}'}, "run_info.json: not a JSON object"),
    "run_info seed a string": ({"info": {"seed": "0"}}, "run_info.json: 'seed' is '0'"),
    "overrides not strings": ({"info": {"overrides": [1]}}, "run_info.json: 'overrides'"),
    "metrics.jsonl a directory": ({}, "metrics.jsonl: unreadable (Is a directory)"),
}


@pytest.mark.parametrize("kind", BAD_RUNS)
def test_report_refuses_a_damaged_run_in_one_line(capsys, tmp_path, kind):
    spec, needle = BAD_RUNS[kind]
    _run_dir(tmp_path / "runs" / "good")
    if kind == "metrics.jsonl a directory":
        (tmp_path / "runs" / "bad" / "metrics.jsonl").mkdir(parents=True)
    else:
        _run_dir(tmp_path / "runs" / "bad", **spec)
    code, err = _report([str(tmp_path / "runs"), "--out", str(tmp_path / "rep")], capsys)
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert needle in err and str(tmp_path / "runs" / "bad") in err, err
    assert not (tmp_path / "rep").exists()


def test_report_writes_no_absolute_path_and_parts_unrecorded_runs_by_config(tmp_path, capsys):
    from lunar_exp.report import main as report

    # train.run() from Python records no overrides: the config tells the conditions apart
    for name, slope, seed in (("a", 0, 0), ("b", 0, 1), ("c", 8, 0)):
        _run_dir(tmp_path / "runs" / name, info={"seed": seed, "choices": {}, "total_frames": 1024},
                 config={"env": {"slope": slope, "gravity": 1.62}, "seed": seed,
                         "wandb": {"mode": "disabled"}})
    out = report([str((tmp_path / "runs").resolve()), "--out", str(tmp_path / "rep")])
    data = json.loads((out / "report.json").read_text())
    assert set(data) == {"unknown (env.slope=0)", "unknown (env.slope=8)"}
    assert data["unknown (env.slope=0)"]["eval/return"]["n"] == 2     # seeds 0 and 1, not 8
    md = (out / "report.md").read_text()
    assert str(tmp_path) not in md and "3 runs from ../runs;" in md
    assert str(tmp_path) not in (out / "report.json").read_text()


def test_report_console_script_exits_0(monkeypatch, tmp_path, checkpoint):
    from lunar_exp.report import console

    monkeypatch.setattr(sys, "argv", ["lunar-report", str(checkpoint.parent.parent),
                                      "--out", str(tmp_path / "rep")])
    assert console() is None and (tmp_path / "rep" / "report.md").is_file()


def test_report_reads_a_truncated_run_and_keeps_unlike_runs_apart(capsys, tmp_path):
    from lunar_exp.report import main as report

    for name, frames, seed, overrides in (("a", 1024, 0, ["env.slope=0", "seed=0"]),
                                          ("b", 1024, 1, ["env.slope=0", "seed=1"]),
                                          ("c", 1024, 0, ["env.slope=8", "seed=0"]),
                                          ("c2", 1024, 0, ["env.slope=8", "seed=0"]),
                                          ("d", 2048, 2, ["env.slope=0", "seed=2"])):
        d = tmp_path / "sweep" / name
        d.mkdir(parents=True)
        (d / "run_info.json").write_text(json.dumps(
            {"seed": seed, "overrides": overrides, "total_frames": frames}))
        rows = [{"frames": 512, "eval/return": 1.0}, {"frames": frames, "eval/return": 2.0}]
        text = "".join(json.dumps(r) + "\n" for r in rows)
        if name == "b":
            text += '{"frames": 2048, "eval/ret'            # killed mid-write
        (d / "metrics.jsonl").write_text(text)
    out = report([str(tmp_path / "sweep"), "--out", str(tmp_path / "rep")])
    err = capsys.readouterr().err
    assert "metrics.jsonl:3: unreadable line" in err and err.count("warning") == 2
    assert "env.slope=8: runs share a seed (0,0)" in err     # a repeat is not a second seed
    data = json.loads((out / "report.json").read_text())
    # slope 0 and 8 are two conditions; 1024 and 2048 frames are never averaged together
    assert set(data) == {"env.slope=0 @ 1024 frames", "env.slope=0 @ 2048 frames", "env.slope=8"}
    assert data["env.slope=0 @ 1024 frames"]["eval/return"]["n"] == 2


# ---- faults --------------------------------------------------------------------------------

# Run dirs Hydra could not make: (entry point, argv, what the one line must name)
UNWRITABLE = [("lunar_exp.train", ["hydra.run.dir=/proc/lunar_run"], "cannot make a run dir in /proc"),
              ("lunar_exp.train", ["hydra.run.dir=__FILE__/run"], "__FILE__ is a file, not a directory"),
              ("lunar_exp.train", ["-m", "seed=0,1", "hydra.sweep.dir=/sys/lunar_sweep"],
               "hydra.sweep.dir=/sys/lunar_sweep: cannot make a run dir in /sys"),
              ("lunar_exp.evaluate", ["policy=nominal", "hydra.run.dir=/proc/lunar_eval"],
               "cannot make a run dir in /proc"),
              ("lunar_exp.evaluate", ["policy=nominal", "hydra.run.dir=__FILE__/eval"],
               "__FILE__ is a file, not a directory")]


@pytest.mark.parametrize("module, argv, needle", UNWRITABLE, ids=[" ".join(a) for _, a, _ in UNWRITABLE])
def test_an_unwritable_run_dir_is_refused_before_the_run(monkeypatch, capsys, tmp_path, module,
                                                         argv, needle):
    (tmp_path / "file").write_text("not a dir")
    argv = [a.replace("__FILE__", str(tmp_path / "file")) for a in argv]
    monkeypatch.chdir(tmp_path)                  # a default dir (multirun/...) would land here
    monkeypatch.setattr(sys, "argv", [module, "+experiment=smoke", *argv])
    with pytest.raises(SystemExit) as e:
        __import__(module, fromlist=["main"]).main()
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert needle.replace("__FILE__", str(tmp_path / "file")) in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]     # nothing made, no probe left


def test_train_run_into_an_unwritable_dir_names_it(tmp_path):
    from lunar_exp.rundir import WriteError

    (tmp_path / "file").write_text("")
    for bad in ("/proc/lunar_run", tmp_path / "file" / "run"):
        with pytest.raises(WriteError, match=f"^{bad}: "):
            run(compose(SMOKE), bad, progress=False)


def _without_permission_override():
    """For a subprocess: file modes apply to it even when the tests run as root (root's
    CAP_DAC_OVERRIDE dropped from the bounding set before exec, so the new program never has
    it); skips where the kernel refuses."""
    import ctypes
    import os

    if os.geteuid() != 0:
        return None
    libc = ctypes.CDLL(None, use_errno=True)

    def drop():
        for cap in (1, 2):                       # CAP_DAC_OVERRIDE, CAP_DAC_READ_SEARCH
            if libc.prctl(24, cap, 0, 0, 0) != 0:   # PR_CAPBSET_DROP
                raise OSError(ctypes.get_errno(), "prctl(PR_CAPBSET_DROP)")
    ro = Path(tempfile.mkdtemp())
    ro.chmod(0o555)
    try:
        probe = subprocess.run([sys.executable, "-c", f"import os; os.mkdir({str(ro / 'x')!r})"],
                               preexec_fn=drop, capture_output=True)
    except subprocess.SubprocessError:
        probe = None
    finally:
        ro.chmod(0o755)
        shutil.rmtree(ro)
    if probe is None or probe.returncode == 0:
        pytest.skip("cannot drop CAP_DAC_OVERRIDE here")
    return drop


@pytest.mark.slow
def test_a_run_dir_under_a_read_only_dir_is_refused_before_the_run(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    p = subprocess.run([sys.executable, "-m", "lunar_exp.train", *SMOKE, f"hydra.run.dir={ro / 'run'}"],
                       preexec_fn=_without_permission_override(), capture_output=True, text=True,
                       timeout=300)
    ro.chmod(0o755)
    assert p.returncode == 2, p.stderr[-2000:]
    assert p.stderr.strip().splitlines() == [
        f"config error: hydra.run.dir={ro / 'run'}: cannot make a run dir in {ro} (Permission denied)"]
    assert list(ro.iterdir()) == []


# A training run in a subprocess whose writes start failing once its first checkpoint is
# written (the run's writes before it are copied to SNAPSHOT first).
_FAULTY_RUN = textwrap.dedent("""
    import os, resource, shutil, sys
    from lunar_exp.rl import checkpoint as ck
    fault, snap = sys.argv[1], sys.argv[2]
    real = ck.save
    def save(path, **kw):
        real(path, **kw)
        if path.name == "iter_000001.pt":
            metrics = path.parent.parent / "metrics.jsonl"
            shutil.copy(path, snap), shutil.copy(metrics, snap)
            if fault == "read-only checkpoints":
                os.chmod(path.parent, 0o555)
            elif fault == "disk full":     # the next row of metrics.jsonl fills it
                resource.setrlimit(resource.RLIMIT_FSIZE, (os.path.getsize(metrics) + 100,
                                                           resource.RLIM_INFINITY))
    ck.save = save
    from lunar_exp.train import main
    sys.argv = ["lunar-train", *sys.argv[3:]]
    main()
""")
# fault -> the file whose write fails (iter_000001.pt is 83 kB, later checkpoints 220 kB)
WRITE_FAULTS = {"file-size limit": "checkpoints/iter_000002.pt", "disk full": "metrics.jsonl",
                "read-only checkpoints": "checkpoints/iter_000002.pt"}


@pytest.mark.slow
@pytest.mark.parametrize("fault", WRITE_FAULTS)
def test_a_write_failing_mid_run_stops_it_in_one_line_and_keeps_what_was_written(tmp_path, fault):
    import resource
    import signal

    def limit_file_size():                     # ulimit -f, SIGXFSZ ignored as a shell would
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (100_000, resource.RLIM_INFINITY))

    preexec = {"file-size limit": limit_file_size,
               "read-only checkpoints": _without_permission_override()}.get(fault)
    run_dir, snap = tmp_path / "run", tmp_path / "snapshot"
    snap.mkdir()
    p = subprocess.run([sys.executable, "-c", _FAULTY_RUN, fault, str(snap), *SMOKE,
                        "algo.total_frames=2048", "checkpoint.every=1", f"hydra.run.dir={run_dir}"],
                       preexec_fn=preexec, capture_output=True, text=True, timeout=300)
    (run_dir / "checkpoints").chmod(0o755)
    assert p.returncode == 3, p.stderr[-3000:]
    assert "Traceback" not in p.stderr
    assert p.stderr.strip().splitlines()[-1].startswith(
        f"training stopped: cannot write {run_dir / WRITE_FAULTS[fault]}: "), p.stderr[-1000:]
    # what was written before the fault is as it was; no partial checkpoint is left
    first = run_dir / "checkpoints" / "iter_000001.pt"
    assert first.read_bytes() == (snap / "iter_000001.pt").read_bytes()
    assert ckpt_io.load(first)["iteration"] == 1
    metrics = (run_dir / "metrics.jsonl").read_bytes()
    assert metrics.startswith((snap / "metrics.jsonl").read_bytes())
    assert all(json.loads(line) for line in metrics.split(b"\n")[:-1])   # whole rows parse
    assert not list((run_dir / "checkpoints").glob("*.tmp"))

@pytest.mark.slow
def test_a_non_finite_update_stops_training_and_keeps_finite_checkpoints(tmp_path, monkeypatch):
    from lunar_exp.rl.algorithms import TrainingDiverged
    from lunar_exp.rl.algorithms.ppo import PPO

    real = PPO._ppo_update

    def poisoned(self, data):
        data.set(("next", "reward"), data.get(("next", "reward")) * float("nan"))
        return real(self, data)

    monkeypatch.setattr(PPO, "_ppo_update", poisoned)
    cfg = compose(SMOKE + ["algo.total_frames=2048", "checkpoint.every=1"])
    with pytest.raises(TrainingDiverged, match="non-finite loss"):
        run(cfg, tmp_path, progress=False)
    ck_dir = tmp_path / "checkpoints"
    assert not (ck_dir / "final.pt").exists() and not (ck_dir / "best.pt").exists()
    for p in ck_dir.glob("*.pt"):                     # iter_000001.pt and last.pt: finite
        ck = ckpt_io.load(p)
        assert all(torch.isfinite(v).all() for v in ck["state"]["actor"].values()
                   if v.is_floating_point())
    assert not list(ck_dir.glob("*.tmp"))
    assert all(json.loads(line) for line in open(tmp_path / "metrics.jsonl"))


@pytest.mark.slow
def test_diverged_training_exits_3_in_one_line(tmp_path):
    code = textwrap.dedent("""
        import sys
        from lunar_exp.rl.algorithms.ppo import PPO
        real = PPO._ppo_update
        def poisoned(self, data):
            data.set(("next", "reward"), data.get(("next", "reward")) * float("nan"))
            return real(self, data)
        PPO._ppo_update = poisoned
        from lunar_exp.train import main
        sys.argv = ["lunar-train", *sys.argv[1:]]
        main()
    """)
    p = subprocess.run([sys.executable, "-c", code, *SMOKE, f"hydra.run.dir={tmp_path}"],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 3, p.stderr[-2000:]
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith("training stopped:") and "non-finite loss" in last


@pytest.mark.slow
def test_a_second_writer_is_refused(tmp_path):
    from lunar_exp.rundir import RunDirLock
    from lunar_exp.validate import ConfigError

    with RunDirLock(tmp_path):                         # another live run holds the dir
        with pytest.raises(ConfigError, match="another process .* is writing this run dir"):
            run(compose(SMOKE), tmp_path, progress=False)
    assert not (tmp_path / "metrics.jsonl").exists()
    run(compose(SMOKE), tmp_path, progress=False)      # released: the dir is usable
    assert (tmp_path / "checkpoints" / "final.pt").is_file()


@pytest.mark.slow
def test_two_concurrent_trainings_into_one_dir(tmp_path):
    cmd = [sys.executable, "-m", "lunar_exp.train", *SMOKE, "algo.total_frames=4096",
           f"hydra.run.dir={tmp_path}"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    codes = sorted(p.returncode for p in procs)
    assert codes == [0, 2], outs
    refused = next(err for (_, err), p in zip(outs, procs) if p.returncode == 2)
    assert "run dir" in refused.strip().splitlines()[-1]
    frames = [json.loads(l)["frames"] for l in open(tmp_path / "metrics.jsonl")]
    assert frames == sorted(frames) and frames[-1] == 4096        # one writer's rows only


@pytest.mark.slow
def test_partial_checkpoint_writes_are_cleaned_on_resume(tmp_path, checkpoint):
    import shutil

    src = tmp_path / "killed"
    shutil.copytree(checkpoint.parent.parent, src)
    (src / "checkpoints" / "last.pt.x1y2.tmp").write_bytes(b"half a checkpoint")
    (src / "checkpoints" / "notes.tmp").write_text("not ours")             # kept: not a checkpoint's
    run(compose(SMOKE + ["algo.total_frames=1536", f"resume={src / 'checkpoints' / 'final.pt'}"]),
        tmp_path / "resumed", progress=False)
    assert [p.name for p in (src / "checkpoints").glob("*.tmp")] == ["notes.tmp"]
    assert ckpt_io.load(src / "checkpoints" / "last.pt")["frames"] == 1024


def test_env_refuses_bad_actions(cfg):
    from lunar_exp.envs.batched import BatchedLandingEnv

    env = BatchedLandingEnv(cfg, 2, seed=0)
    env.reset()
    with pytest.raises(ValueError, match=r"action of shape \(2, 11\): expected \(2, 12\)"):
        env.advance(np.zeros((2, 11)))
    bad = np.zeros((2, 12))
    bad[1, 3] = np.nan
    with pytest.raises(ValueError, match=r"non-finite values in env rows \[1\]"):
        env.advance(bad)
    r = env.advance(np.full((2, 12), 5.0))            # out of range: clipped, reward finite
    assert np.isfinite(r.reward).all()


def test_complex_actions_are_refused_not_cast():
    import lunar_exp

    env = lunar_exp.make_env(["+experiment=smoke"], num_envs=2)
    td = env.reset()
    td["action"] = torch.full((2, 12), 0.1 + 0.5j)
    with pytest.raises(ValueError, match=r"action: complex values \(dtype complex64\)"):
        env.step(td)
    with pytest.raises(ValueError, match="action: complex values"):
        env.advance(np.full((2, 12), 0.1 + 0.5j))
    dm = lunar_exp.make_composer_env(["+experiment=smoke"])
    dm.reset()
    with pytest.raises(ValueError, match="action: complex values"):
        dm.step(np.full(12, 0.1 + 0.5j))
    td["action"] = torch.zeros(2, 12)              # a real action still steps
    assert torch.isfinite(env.step(td)["next", "reward"]).all()


def test_strict_json_everywhere():
    from lunar_exp import jsonio

    text = jsonio.dumps({"a": float("nan"), "b": [1.0, float("inf")], "c": {"d": -float("inf")}})
    assert json.loads(text) == {"a": None, "b": [1.0, None], "c": {"d": None}}
    assert "NaN" not in text and "Infinity" not in text


@pytest.mark.slow
def test_offline_run_makes_no_network_connection(tmp_path):
    """An offline smoke run in a subprocess whose every HTTP(S) request goes to a recording
    proxy, and whose Python sockets record every non-local connect: neither sees one."""
    seen = []
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    port = server.getsockname()[1]

    def accept():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            seen.append(conn.recv(200))
            conn.close()

    threading.Thread(target=accept, daemon=True).start()
    hook = tmp_path / "hook"
    hook.mkdir()
    log = tmp_path / "connects.log"
    (hook / "sitecustomize.py").write_text(textwrap.dedent(f"""
        import socket
        _real = socket.socket.connect
        def connect(self, address):
            host = address[0] if isinstance(address, tuple) else str(address)
            if self.family in (socket.AF_INET, socket.AF_INET6) and host not in ("127.0.0.1", "::1", "localhost"):
                with open({str(log)!r}, "a") as f:
                    f.write(repr(address) + "\\n")
            return _real(self, address)
        socket.socket.connect = connect
    """))
    proxy = f"http://127.0.0.1:{port}"
    env = {**__import__("os").environ, "PYTHONPATH": str(hook), "HTTP_PROXY": proxy,
           "HTTPS_PROXY": proxy, "ALL_PROXY": proxy, "NO_PROXY": "", "WANDB_BASE_URL": proxy}
    env.pop("WANDB_MODE", None)
    # The detectors work: a plain HTTP request from the same setup is seen by both.
    subprocess.run([sys.executable, "-c", "import urllib.request\ntry:\n"
                    "    urllib.request.urlopen('http://example.com', timeout=5)\nexcept Exception:\n"
                    "    pass"], env=env, timeout=60)
    assert len(seen) == 1 and b"example.com" in seen[0]
    seen.clear()
    p = subprocess.run([sys.executable, "-m", "lunar_exp.train", "+experiment=smoke",
                        "wandb.mode=offline", "algo.total_frames=1024", "eval.every=0",
                        f"hydra.run.dir={tmp_path / 'run'}"],
                       env=env, capture_output=True, text=True, timeout=300)
    server.close()
    assert p.returncode == 0, p.stderr[-2000:]
    assert list((tmp_path / "run" / "wandb").glob("offline-run-*"))
    assert seen == [], seen
    assert not log.exists(), log.read_text()


def test_a_policy_checkpoint_evaluates_the_same_and_refuses_resume(monkeypatch, capsys, tmp_path,
                                                                   checkpoint):
    """policy_only drops the optimizer: the same actions from a smaller file; resume refused;
    an existing file is never replaced."""
    from lunar_exp.rl.checkpoint import CheckpointError, policy_only
    from lunar_exp.rl.policies import checkpoint_policy
    from lunar_exp.task import observations as O

    shipped = policy_only(checkpoint, tmp_path / "policies" / "p.pt")
    assert shipped.stat().st_size < 0.5 * checkpoint.stat().st_size
    obs = torch.randn(7, O.SIZE)
    acts = [checkpoint_policy(p)[1](TensorDict({"observation": obs}, [7]))["action"]
            for p in (checkpoint, shipped)]
    assert torch.equal(acts[0], acts[1])
    with pytest.raises(CheckpointError, match="already exists"):
        policy_only(checkpoint, shipped)
    code, err = _cli(monkeypatch, capsys, "lunar_exp.train",
                     [*SMOKE, f"resume={shipped}"], tmp_path / "run")
    _refused(code, err, "policy checkpoint", tmp_path / "run")


def test_the_reliability_doc_counts_the_tests():
    """docs/reliability.md's counts are these lists' lengths, each named beside its number."""
    import re

    text = " ".join((Path(__file__).parent.parent / "docs" / "reliability.md").read_text().split())
    sentence = text[text.index("`tests/test_integrity.py` gives the entry points"):]
    sentence = sentence[:sentence.index("`test_the_reliability_doc_counts_the_tests`")]
    counts = {name: int(n) for n, name in re.findall(r"(\d+) [^`(\d]*\(`([A-Z_]+)`", sentence)}
    lists = {name: globals()[name] for name in ("BAD_TRAIN", "BAD_FILES", "MEANING", "BAD_EVALUATE",
                                                "BAD_REPORT", "BAD_RUNS", "UNWRITABLE",
                                                "WRITE_FAULTS")}
    assert counts == {name: len(v) for name, v in lists.items()}
    total = int(re.search(r"gives the entry points (\d+) ", sentence).group(1))
    assert total == sum(counts.values())


def test_the_reliability_doc_states_the_caps_validate_enforces():
    from lunar_exp import validate as V

    text = " ".join((Path(__file__).parent.parent / "docs" / "reliability.md").read_text().split())
    for phrase in (f"{V.MAX_PROTRUSIONS} protrusion geoms", f"{V.MAX_ENVS} envs",
                   f"{V.MAX_HIDDEN} units per layer", f"{V.MAX_THREADS} threads",
                   f"gravity up to {V.MAX_GRAVITY:g} m/s^2",
                   f"at most {V.MAX_SUBSTEPS} physics steps per control step",
                   f"refused above {V.MAX_MEMORY // 2**30} GiB",
                   f"more than {V.MAX_SWEEP_JOBS:,} jobs"):
        assert phrase in text, phrase
