"""The ablation study (experiments/ablation.py, lunar_exp/study.py, docs/ablation.md): its runs
continue where they stopped, every policy is scored on the same hashed test episodes, the
paired comparison and its verdicts, the refusals; at the end a tiny two-arm study run for real,
killed, continued, run again, and read back from its files and its wandb runs."""
import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from lunar_exp import study
from lunar_exp.analysis.paired import VERDICTS, paired_bootstrap, verdict
from lunar_exp.config import ConfigError, compose
from wandb_files import logged_table, offline_runs, records, run_record

ROOT = Path(__file__).resolve().parent.parent


# ------------------------------------------------------------------ a run's attempts

def attempt(folder: Path, name: str, rows: list[tuple[int, float]], checkpoints: dict,
            resume: Path | None = None) -> Path:
    """A fake attempt: metrics rows (frames, wall time), checkpoints {file: (frames, eval
    return)}, the checkpoint it resumed from."""
    d = folder / name
    (d / "checkpoints").mkdir(parents=True)
    (d / "metrics.jsonl").write_text("".join(
        json.dumps({"frames": f, "wall_time_s": w, "eval/return": -f / 1000}) + "\n"
        for f, w in rows))
    (d / "config.yaml").write_text(f"resume: {resume or 'null'}\n")
    for file, (frames, ret) in checkpoints.items():
        torch.save({"frames": frames, "extra": {"eval_return": ret}}, d / "checkpoints" / file)
    return d


def test_a_run_is_new_killed_running_or_finished(tmp_path):
    folder = tmp_path / "full-s0"
    assert study.inspect(folder).state == "new"
    a1 = attempt(folder, "20260101-000000-000000", [(512, 2.0), (1024, 4.0), (1536, 6.0)],
                 {"iter_000002.pt": (1024, None), "best.pt": (1536, 5.0)})
    (folder / "20260101-000100-000000").mkdir()          # a job that died before training
    run = study.inspect(folder)
    # killed by SIGKILL: no last.pt; the newest checkpoint by frames is best.pt
    assert run.state == "killed" and run.resume == a1 / "checkpoints" / "best.pt"
    assert run.attempts == [a1]
    from lunar_exp.rundir import RunDirLock

    with RunDirLock(a1):                                   # a live process trains it
        assert study.inspect(folder).state == "running"
    a2 = attempt(folder, "20260101-000200-000000", [(2048, 3.0), (2560, 5.0)],
                 {"best.pt": (2560, 7.0), "last.pt": (2560, None), "final.pt": (2560, None)},
                 resume=run.resume)
    run = study.inspect(folder)
    assert run.state == "finished" and run.final == a2
    assert [(link.attempt, link.until) for link in run.chain()] == [(a1, 1536), (a2, None)]
    rows = run.rows()
    assert [r["frames"] for r in rows] == [512, 1024, 1536, 2048, 2560]
    assert [r["study_wall_s"] for r in rows] == [2.0, 4.0, 6.0, 9.0, 11.0]
    assert run.wall_time_s() == 11.0
    assert run.best() == a2 / "checkpoints" / "best.pt"          # 7.0 beats 5.0


def test_a_diverged_run_is_not_retried(tmp_path, capsys):
    """A run whose newest attempt stopped on non-finite training is `diverged`: a study job
    finds nothing to train (resumed with the same seed it would diverge again)."""
    from omegaconf import OmegaConf

    from lunar_exp.train import _continue_study, _mark_diverged
    from lunar_exp.rl.algorithms import TrainingDiverged

    folder = tmp_path / "full-s0"
    a1 = attempt(folder, "20260101-000000-000000", [(512, 2.0)], {"last.pt": (512, None)})
    assert study.inspect(folder).state == "killed"
    _mark_diverged(a1, TrainingDiverged("loss is nan at 512 frames"))
    assert study.inspect(folder).state == "diverged"
    job = folder / "20260101-000100-000000"
    job.mkdir()
    cfg = OmegaConf.create({"study": {"arm": "full", "resume": True}, "seed": 0, "resume": None})
    assert _continue_study(cfg, job) is False
    assert "diverged in 20260101-000000-000000; not retried" in capsys.readouterr().out
    assert not job.exists()                       # the job's empty run dir is gone


def test_a_run_continues_only_from_its_own_kept_history(tmp_path):
    """An attempt resumed from an earlier checkpoint cuts the attempt it came from there: its
    later rows and a best.pt saved after the cut are not the run's."""
    folder = tmp_path / "no_dr-s1"
    a1 = attempt(folder, "a1", [(512, 1.0), (1024, 2.0), (1536, 3.0)],
                 {"iter_000002.pt": (1024, None), "best.pt": (1536, 9.0)})
    attempt(folder, "a2", [(1536, 1.0), (2048, 2.0)],
            {"final.pt": (2048, None)}, resume=a1 / "checkpoints" / "iter_000002.pt")
    run = study.inspect(folder)
    assert [r["frames"] for r in run.rows()] == [512, 1024, 1536, 2048]
    assert run.best() is None           # a1's best.pt came after the cut; a2 beat nothing


def test_a_study_job_finds_its_run_by_arm_and_seed(tmp_path):
    cfg = compose(["+ablation=no_peak", "seed=2", "study.resume=true"])
    with pytest.raises(ConfigError, match="no_peak-s2"):
        study.attempt(tmp_path / "elsewhere" / "x", cfg)
    assert study.attempt(tmp_path / "no_peak-s2" / "x", cfg).state == "new"
    cfg.resume = "some.pt"
    with pytest.raises(ConfigError, match="resume=some.pt"):
        study.attempt(tmp_path / "no_peak-s2" / "x", cfg)


def test_a_recorded_run_trains_nothing_without_its_folder(tmp_path):
    """study.records: a run recorded there has ended, whether or not this checkout has its
    folder (the record says finished or diverged)."""
    records = tmp_path / "records"
    records.mkdir()
    cfg = compose(["+ablation=no_peak", "seed=2", "study.resume=true",
                   f"study.records={records}"])
    assert study.attempt(tmp_path / "no_peak-s2" / "x", cfg).state == "new"
    (records / "no_peak-s2.json").write_text(json.dumps({"run": {"state": "diverged"}}))
    found = study.attempt(tmp_path / "no_peak-s2" / "x", cfg)
    assert found.state == "diverged" and found.record == records / "no_peak-s2.json"
    (records / "no_peak-s2.json").write_text(json.dumps({"run": {"state": "finished"}}))
    assert study.attempt(tmp_path / "no_peak-s2" / "x", cfg).state == "finished"


def test_a_record_made_under_another_config_is_refused(tmp_path, capsys):
    """A record whose train config hash is not today's (conf changed since it trained) stops
    the study in one line naming the record, before anything trains."""
    from experiments import ablation

    args = _args(tmp_path)
    path = ablation.record_path(args, "no_peak-s0")
    path.parent.mkdir(parents=True)
    good = ablation._train_config_hash(args, "no_peak", 0)
    path.write_text(json.dumps({"run": {"state": "finished"}, "train_config_hash": good,
                                "revision": "abc", "curve": [], "scorings": {}}))
    assert isinstance(ablation.runs_of(args)["no_peak-s0"], ablation.Recorded)
    path.write_text(json.dumps({"run": {"state": "finished"}, "train_config_hash": "0" * 12}))
    with pytest.raises(SystemExit) as e:
        ablation.runs_of(args)
    err = capsys.readouterr().err
    assert e.value.code == 2 and str(path) in err and "conf changed since" in err


# ------------------------------------------------------------------ the paired comparison

def test_the_paired_bootstrap_separates_a_shift_and_not_noise():
    rng = np.random.default_rng(0)
    base = rng.gamma(4.0, 0.7, (3, 200))            # 3 seeds x 200 episodes of peaks
    same = paired_bootstrap(base, base, "median", 500)
    assert same["diff"] == 0.0 and same["low"] < 0 < same["high"]      # the seeds' spread
    assert verdict(same["low"], same["high"], higher_is_better=False) == "not separable"
    one = paired_bootstrap(base[:1], base[:1], "median", 500)            # one seed: none
    assert one == {"diff": 0.0, "low": 0.0, "high": 0.0}
    harder = paired_bootstrap(base + 0.3, base, "median", 500)
    assert harder["diff"] == pytest.approx(0.3) and 0 < harder["low"] < 0.3 < harder["high"]
    assert verdict(harder["low"], harder["high"], higher_is_better=False) == "worse"
    assert verdict(harder["low"], harder["high"], higher_is_better=True) == "better"
    # deterministic for a seed
    assert paired_bootstrap(base + 0.3, base, "p95", 300, seed=4) == \
        paired_bootstrap(base + 0.3, base, "p95", 300, seed=4)
    with pytest.raises(ValueError, match="same episodes"):
        paired_bootstrap(base[:, :10], base, "mean")


def test_the_pairing_removes_the_episodes_spread_and_the_seeds_add_theirs():
    rng = np.random.default_rng(1)
    base = rng.gamma(4.0, 0.7, (1, 300))
    shifted = paired_bootstrap(base + 0.05, base, "mean", 1000)
    # unpaired, the episodes' own spread (std ~1.4 / sqrt(300) ~ 0.08) would hide 0.05
    assert shifted["low"] > 0
    spread = paired_bootstrap(np.concatenate([base + 0.05 + 1.0, base + 0.05 - 1.0]), base,
                              "mean", 1000)
    assert spread["low"] < 0 < spread["high"]        # two seeds 2.0 apart: not separable


# ------------------------------------------------------------------ the test episodes

def test_the_episode_hash_is_of_what_the_env_draws():
    """episodes_hash redraws each stream's first episode: the one the env starts there."""
    import dataclasses

    from lunar_exp.envs.factory import episodes_hash, make_env, scenario_randomization
    from lunar_exp.sim.episode import Episode

    cfg = compose(["scenario=tc2"])
    rand = scenario_randomization(cfg)
    env = make_env(cfg, 3, seed=0, randomization=rand, purpose="eval")
    env.reset()
    drawn = list(env.episodes)
    env.close()
    import hashlib

    h = hashlib.sha256()
    for ep in drawn:
        assert isinstance(ep, Episode)
        h.update(json.dumps({k: np.asarray(v).tolist() for k, v in dataclasses.asdict(ep).items()},
                            sort_keys=True).encode())
    assert episodes_hash(cfg, rand, 0, 3) == h.hexdigest()[:16]
    # every arm's training randomization leaves them; another scenario, seed or count does not
    no_dr = compose(["+ablation=no_dr", "scenario=tc2"])
    assert episodes_hash(no_dr, scenario_randomization(no_dr), 0, 3) == h.hexdigest()[:16]
    other = compose(["scenario=tc3"])
    assert len({episodes_hash(cfg, rand, 0, 3), episodes_hash(cfg, rand, 1, 3),
                episodes_hash(cfg, rand, 0, 4),
                episodes_hash(other, scenario_randomization(other), 0, 3)}) == 4


def _args(tmp_path, *extra):
    from experiments import ablation

    return ablation.parse(["--arms", "full,no_peak", "--seeds", "0", "--runs",
                           str(tmp_path / "runs"), "--out", str(tmp_path / "out"), *extra])


def test_every_arm_is_the_files_of_conf_ablation_with_the_reference_first(tmp_path):
    """--arms all: every arm, `full` first, so its runs train first and every arm that
    finishes after them can be compared while the study goes on."""
    from experiments import ablation
    from lunar_exp.config import CONF_DIR

    arms = ablation.parse(["--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "out")]).arms
    assert arms[0] == "full" and sorted(arms) == sorted(
        p.stem for p in (CONF_DIR / "ablation").glob("*.yaml"))
    assert ablation.train_command(_args(tmp_path))[4] == "+ablation=full,no_peak"


def test_the_report_refuses_to_compare_other_episodes(tmp_path, capsys):
    from experiments import ablation

    args = _args(tmp_path, "--episodes", "random=2,tc1=1,tc2=1,tc3=1")
    evals = {(p, sc): {"episodes_hash": "a"} for p in ("full-s0", "no_peak-s0", "nominal",
                                                       "impedance") for sc in args.episodes}
    assert ablation.check_hashes(args, evals) == {sc: "a" for sc in args.episodes}
    evals["no_peak-s0", "tc2"] = {"episodes_hash": "b"}
    with pytest.raises(SystemExit) as e:
        ablation.check_hashes(args, evals)
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and len(err.splitlines()) == 1
    assert "tc2" in err and "b: no_peak-s0" in err and "not compared" in err


# ------------------------------------------------------------------ bad input

@pytest.mark.parametrize("argv, needle", [
    (["--arms", "full,no_such"], "no conf/ablation/no_such.yaml"),
    (["--arms", "no_peak"], "needs full"),
    (["--arms", "full,full"], "an arm twice"),
    (["--seeds", "0,x"], "--seeds 0,x"),
    (["--episodes", "tc4=3"], "--episodes tc4=3"),
    (["--episodes", "random=0"], "--episodes random=0"),
    (["--launcher", "nowhere"], "--launcher nowhere"),
    (["--name", "a b"], "--name a b"),
    (["seed=3"], "seed=3: the study sets seed"),
    (["study.arm=x"], "study.arm=x"),
    (["+ablation=no_dr"], "+ablation=no_dr"),
    (["resume=x.pt"], "resume=x.pt"),
    (["hydra.sweep.dir=x"], "hydra.sweep.dir"),
    (["algo.lr=-1"], "algo.lr=-1"),
    (["+nonsense=1"], "nonsense"),
    (["--ship", "a b"], "--ship a b"),
])
def test_the_study_refuses_bad_input_in_one_line_before_anything_runs(tmp_path, capsys, argv,
                                                                       needle):
    from experiments import ablation

    with pytest.raises(SystemExit) as e:
        ablation.main(["--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "out"), *argv])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and needle in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "runs").exists() and not (tmp_path / "out").exists()


def test_the_study_never_ships_over_a_shipped_policy(tmp_path, capsys, monkeypatch):
    from experiments import ablation

    monkeypatch.setattr(ablation, "POLICIES", tmp_path / "policies")
    (tmp_path / "policies").mkdir()
    (tmp_path / "policies" / "mine.pt").write_bytes(b"shipped before")
    with pytest.raises(SystemExit) as e:
        ablation.main(["--runs", str(tmp_path / "runs"), "--out", str(tmp_path / "out"),
                       "--ship", "mine"])
    err = capsys.readouterr().err.strip()
    assert e.value.code == 2 and "policies/mine.pt exists" in err and len(err.splitlines()) == 1
    assert (tmp_path / "policies" / "mine.pt").read_bytes() == b"shipped before"
    assert not (tmp_path / "runs").exists()


def test_the_study_never_writes_over_another_study_s_results(tmp_path, capsys):
    from experiments import ablation

    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("an earlier report\n")
    base = ["--arms", "full", "--seeds", "0", "--runs", str(tmp_path / "runs"), "--out", str(out)]
    with pytest.raises(SystemExit) as e:
        ablation.main(base)
    assert e.value.code == 2 and "not this study's" in capsys.readouterr().err
    (out / "report.md").unlink()
    args = ablation.parse(base)
    other = {**ablation.identity(args), "seeds": [0, 1]}
    (out / "state.json").write_text(json.dumps({"study": other}))
    with pytest.raises(SystemExit) as e:
        ablation.main(base)
    err = capsys.readouterr().err
    assert e.value.code == 2 and "another study's results (seeds differ)" in err
    assert not (tmp_path / "runs").exists() and (out / "report.md").exists() is False
    # the same study with an arm more has grown; with other test episodes it is another one
    grown = ablation.parse(base[:1] + ["full,no_peak", "--seeds", "0,1"] + base[4:])
    ablation.check_out(grown)
    assert "grows by arms no_peak" in capsys.readouterr().err
    (out / "state.json").write_text(json.dumps({"study": {**ablation.identity(grown),
                                                          "episodes": {"tc1": 8}}}))
    with pytest.raises(SystemExit) as e:
        ablation.check_out(grown)
    assert "(episodes differ)" in capsys.readouterr().err


# ------------------------------------------------------------------ a tiny study, for real

TINY = ["--name", "tiny", "--arms", "full,no_peak", "--seeds", "0",
        "--episodes", "random=3,tc1=2,tc2=2,tc3=2", "--bootstrap", "200",
        "+experiment=smoke", "algo.total_frames=4096"]


def _wrapper(tmp, *more):
    return [sys.executable, "-m", "experiments.ablation", *TINY, "--runs", str(tmp / "runs"),
            "--out", str(tmp / "out"), *more]


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory):
    """The tiny study stopped (SIGTERM) once its first run has checkpointed, then run to its
    end, then run again: -> (tmp dir, the three calls' output)."""
    tmp = tmp_path_factory.mktemp("study")
    first = subprocess.Popen(_wrapper(tmp), cwd=ROOT, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 240
    while time.time() < deadline and \
            not list((tmp / "runs").glob("*-s0/*/checkpoints/iter_000004.pt")):
        time.sleep(0.5)
    first.send_signal(signal.SIGTERM)
    out1 = first.communicate(timeout=240)[0]
    second = subprocess.run(_wrapper(tmp), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert second.returncode == 0, second.stdout[-3000:] + second.stderr[-3000:]
    report1 = {f: (tmp / "out" / f).read_text() for f in ("report.json", "report.md")}
    attempts = sorted(p.relative_to(tmp) for p in (tmp / "runs").glob("*-s0/*"))
    third = subprocess.run(_wrapper(tmp), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert third.returncode == 0, third.stdout[-3000:] + third.stderr[-3000:]
    return {"tmp": tmp, "first": (first.returncode, out1), "second": second, "third": third,
            "report1": report1, "attempts": attempts}


def _assert_same_report(before: dict, out: Path) -> None:
    """OUT's report.json and report.md are `before`'s (file -> text) but for the date."""
    from lunar_exp.results import split_markdown

    for f, text in before.items():
        after = (out / f).read_text()
        if f.endswith(".json"):
            a, b = json.loads(text), json.loads(after)
            a["provenance"].pop("date"), b["provenance"].pop("date")
            assert a == b
        else:
            assert split_markdown(text)[1] == split_markdown(after)[1]


@pytest.mark.slow
def test_a_stopped_study_continues_and_a_finished_one_trains_nothing(tiny_study):
    tmp = tiny_study["tmp"]
    code, out = tiny_study["first"]
    assert code == 128 + signal.SIGTERM and "run the same command again" in out
    runs = {n: study.inspect(tmp / "runs" / n) for n in ("full-s0", "no_peak-s0")}
    assert all(r.state == "finished" for r in runs.values())
    resumed = [r for r in runs.values() if len(r.attempts) == 2]
    assert resumed, "the stop came after every run had finished"
    for r in resumed:          # the second attempt continued the first one's checkpoint
        chain = r.chain()
        assert chain[0].attempt == r.attempts[0] and chain[0].until > 0
        frames = [row["frames"] for row in r.rows()]
        # non-decreasing: a stop logs its evaluation at the frames of its last update
        assert frames == sorted(frames) and frames[-1] == 4096
    state = json.loads((tmp / "out" / "state.json").read_text())
    assert {n: s["state"] for n, s in state["runs"].items()} == {"full-s0": "finished",
                                                                 "no_peak-s0": "finished"}
    assert all(s["wall_time_s"] > 0 and s["scores"]["tc3"]["episodes"] == 2
               for s in state["runs"].values())
    # run again: nothing trained, no new attempt, the same report
    third = tiny_study["third"]
    assert "all 2 runs finished; nothing to train" in third.stdout
    assert "lunar_exp.train" not in third.stdout + third.stderr
    now = sorted(p.relative_to(tmp) for p in (tmp / "runs").glob("*-s0/*"))
    assert now == tiny_study["attempts"]
    _assert_same_report(tiny_study["report1"], tmp / "out")


@pytest.mark.slow
def test_a_recorded_study_needs_none_of_its_run_folders(tiny_study, tmp_path):
    """The records committed under OUT/runs are the study: from a checkout without the run
    folders (a fresh clone) the same command trains nothing, evaluates nothing and writes
    the same report."""
    tmp = tiny_study["tmp"]
    assert {p.name for p in (tmp / "out" / "runs").iterdir()} == {
        "full-s0.json", "no_peak-s0.json", "nominal.json", "impedance.json"}
    (tmp / "runs").rename(tmp_path / "runs")          # put back after: the tests below read it
    try:
        again = subprocess.run(_wrapper(tmp), cwd=ROOT, capture_output=True, text=True,
                               timeout=600)
        left = sorted(p.name for p in (tmp / "runs").iterdir())
    finally:
        shutil.rmtree(tmp / "runs", ignore_errors=True)
        (tmp_path / "runs").rename(tmp / "runs")
    assert again.returncode == 0, again.stdout[-3000:] + again.stderr[-3000:]
    assert "all 2 runs finished; nothing to train" in again.stdout
    assert "evaluations to run" not in again.stdout
    assert left == ["report"]                          # the wandb summary run, nothing else
    _assert_same_report(tiny_study["report1"], tmp / "out")


@pytest.mark.slow
def test_the_report_compares_like_with_like(tiny_study):
    from lunar_exp.results import render_ablation

    tmp = tiny_study["tmp"]
    report = json.loads((tmp / "out" / "report.json").read_text())
    assert report["provenance"]["status"] == "current"
    assert report["provenance"]["command"].startswith("python -m experiments.ablation --name tiny")
    assert report["complete"] and report["missing"] == []
    for name, run in report["runs"].items():
        for sc, h in report["episodes_hash"].items():
            assert run["scores"][sc]["episodes_hash"] == h
    for b in ("nominal", "impedance"):
        assert {sc: s["episodes_hash"] for sc, s in report["baselines"][b].items()} == \
            report["episodes_hash"]
    paired = report["paired"]["no_peak"]
    assert set(paired) == {"random", "tc1", "tc2", "tc3"}
    for sc, metrics in paired.items():
        assert len(metrics) == 8
        for m in metrics.values():
            assert m["low"] <= m["high"] and m["verdict"] in VERDICTS
    full = report["arms"]["full"]["random"]["median_peak_lin"]
    assert full["n"] == 1 and full["per_seed"] == {"full-s0": full["mean"]}
    assert set(report["phases"]) == {"nominal", "impedance", "full", "no_peak"}
    phases = report["phases"]["full"]["random"]
    assert list(phases) == ["contact_preparation", "energy_dissipation", "stabilization"]
    assert phases["energy_dissipation"]["reached"]["mean"] == 1.0
    assert phases["energy_dissipation"]["peak_lin_acc"]["mean"] > 0
    for png in ("learning_curves.png", "phases.png"):
        assert (tmp / "out" / png).stat().st_size > 10_000
    table = render_ablation(report)
    assert "| full (reference) | 1 |" in table and "| no_peak | 1 |" in table
    # the default run against the controller, seed by seed, on the same episodes
    ac = report["against_controller"]["per_seed"]
    assert set(ac) == {"full-s0"} and set(ac["full-s0"]) == {"random", "tc1", "tc2", "tc3"}
    for sc, c in ac["full-s0"].items():
        assert c["controller_median_peak_lin"] == report["baselines"]["impedance"][sc][
            "median_peak_lin"]
        assert c["met"] == (c["success"] >= 0.95 and c["median_peak_lin"]
                            < c["controller_median_peak_lin"])
    assert report["against_controller"]["met"] == all(c["met"] for c in ac["full-s0"].values())
    for sc, c in ac["full-s0"].items():         # the seed's difference to the controller
        d = c["difference"]
        assert d["diff"] == pytest.approx(c["median_peak_lin"] - c["controller_median_peak_lin"])
        assert d["verdict"] == ("softer" if d["high"] < 0 else "harder" if d["low"] > 0
                                else "not separable")
    # the baselines against full, signed like the arms: baseline - full
    base = report["paired_baselines"]
    assert set(base) == {"nominal", "impedance"}
    for b in base:
        for sc in ("random", "tc1", "tc2", "tc3"):
            assert base[b][sc]["median_peak_lin"]["diff"] == pytest.approx(
                report["baselines"][b][sc]["median_peak_lin"]
                - report["arms"]["full"][sc]["median_peak_lin"]["mean"])
    md = (tmp / "out" / "report.md").read_text()
    answer = md[md.index("## The answer"):md.index("## Per arm")]
    assert all(f"| {p} |" in answer for p in ("no_peak", "nominal", "impedance"))
    assert "2 of 2 arms scored" in md


def test_best_checkpoint_is_the_first_highest_evaluation_and_says_if_it_was_the_last():
    from experiments.ablation import best_checkpoint

    curve = [{"frames": 10, "eval/return": 1.0}, {"frames": 15, "train/x": 0.0},
             {"frames": 20, "eval/return": 3.0}, {"frames": 30, "eval/return": 3.0}]
    assert best_checkpoint(curve) == {"best_at_frames": 20, "best_is_last": False}
    curve.append({"frames": 40, "eval/return": 3.5})
    assert best_checkpoint(curve) == {"best_at_frames": 40, "best_is_last": True}
    assert best_checkpoint([{"frames": 5}]) == {}


def test_a_study_of_several_revisions_says_first_what_changed_in_code():
    from experiments.ablation import _changes_text

    text = _changes_text({"conf/a.yaml": [2, 2, "comments"], "lunar_exp/r.py": [5, 1, "code"],
                          "conf/b.yaml": [9, 0, "new"]})
    assert text == ("code in lunar_exp/r.py (+5 -1 lines); comments or docstrings only in "
                    "conf/a.yaml (+2 -2 lines); new: conf/b.yaml (+9 -0 lines)")


def test_the_answer_table_names_each_verdict_and_success_only_where_it_separates():
    from types import SimpleNamespace

    from experiments.ablation import summary_table

    def metric(diff, low, high, verdict):
        return {"diff": diff, "low": low, "high": high, "verdict": verdict}

    quiet = {"median_peak_lin": metric(0.5, 0.2, 0.8, "worse"),
             "success": metric(0.0, -0.01, 0.01, "not separable")}
    loud = {"median_peak_lin": metric(-0.1, -0.3, 0.1, "not separable"),
            "success": metric(-0.2, -0.3, -0.1, "worse")}
    report = {"arms": {"no_peak": {"tc1": {"success": {"n": 3}}}},
              "paired": {"no_peak": {"tc1": quiet}},
              "paired_baselines": {"impedance": {"tc1": loud}}}
    rows = summary_table(SimpleNamespace(episodes={"tc1": 64}), report)
    assert "| no_peak | 3 | +0.50 [+0.20, +0.80] worse |" in rows
    assert "| impedance | - | -0.10 [-0.30, +0.10] not separable; success -0.20 worse |" in rows


def test_the_shipped_seed_beats_the_controller_everywhere_if_any_does():
    """Of the seeds that land, one softer than the controller on every scenario is preferred
    to a softer one on the envelope that is not; without such a seed, the softest lands."""
    from experiments.ablation import ship_choice

    def report(success, median, met):
        per = {"success": {"per_seed": success}, "median_peak_lin": {"per_seed": median}}
        return {"arms": {"full": {"random": per}},
                "against_controller": {"per_seed": {n: {"random": {"met": True},
                                                        "tc2": {"met": m}}
                                                    for n, m in met.items()}}}

    success = {"full-s0": 1.0, "full-s1": 1.0, "full-s2": 0.9}
    median = {"full-s0": 1.5, "full-s1": 1.6, "full-s2": 1.0}
    assert ship_choice(report(success, median, {"full-s0": False, "full-s1": True,
                                                "full-s2": True}), "random") == "full-s1"
    assert ship_choice(report(success, median, {"full-s0": False, "full-s1": False,
                                                "full-s2": True}), "random") == "full-s0"


@pytest.mark.slow
def test_shipping_copies_the_reference_arm_s_best_seed_and_names_it(tiny_study, tmp_path):
    from experiments import ablation
    from lunar_exp.rl.checkpoint import CheckpointError, load

    tmp = tiny_study["tmp"]
    args = ablation.parse([*TINY, "--runs", str(tmp / "runs"), "--out", str(tmp / "out"),
                           "--ship", "tiny_policy"])
    report = json.loads((tmp / "out" / "report.json").read_text())
    runs = ablation.runs_of(args)
    dst = ablation.ship(args, report, runs, "the command", policies=tmp_path)
    assert dst == tmp_path / "tiny_policy.pt"
    ckpt = load(dst)
    assert ckpt["extra"]["policy_only"] and ckpt["extra"]["source"] == str(runs["full-s0"].best())
    assert "optimizer" not in ckpt["state"]
    text = (tmp_path / "README.md").read_text()
    assert "`full-s0`" in text and "command: the command" in text
    tc3 = report["runs"]["full-s0"]["scores"]["tc3"]
    assert f"| tc3 (2) | {tc3['success']:.2f} | {tc3['median_peak_lin']:.2f} |" in text
    with pytest.raises(CheckpointError, match="already exists"):
        ablation.ship(args, report, runs, "again", policies=tmp_path)


@pytest.mark.slow
def test_the_study_s_wandb_runs_are_one_group_named_by_arm_and_seed(tiny_study):
    """The offline files of every attempt, and of the report's summary run."""
    tmp = tiny_study["tmp"]
    for arm, changes in (("full", set()), ("no_peak", {"reward=no_peak"})):
        attempts = study.inspect(tmp / "runs" / f"{arm}-s0").attempts
        for a in attempts:
            run = run_record(a)
            assert run.run_group == "tiny" and run.job_type == arm
            assert run.display_name == f"{arm}-s0"
            assert {f"ablation={arm}", f"+ablation={arm}", "seed=0", *changes} <= set(run.tags)
    summaries = offline_runs(tmp / "runs" / "report")
    assert len(summaries) == 2                                 # one per report written
    run = records(summaries[-1], "run")[0]
    assert run.run_group == "tiny" and run.job_type == "report"
    assert run.display_name == "tiny-report"
    arms = logged_table(summaries[-1], "arms")
    assert arms["columns"][:4] == ["scenario", "policy", "seeds", "success"]
    assert {(r[0], r[1]) for r in arms["data"]} == {
        (sc, p) for sc in ("random", "tc1", "tc2", "tc3")
        for p in ("nominal", "impedance", "full", "no_peak")}
    paired = logged_table(summaries[-1], "paired")
    assert {r[1] for r in paired["data"]} == {"no_peak", "nominal", "impedance"}
    assert len(paired["data"]) == 3 * 4 * 8
    ctrl = logged_table(summaries[-1], "against_controller")
    assert {(r[0], r[1]) for r in ctrl["data"]} == {("full-s0", sc)
                                                     for sc in ("random", "tc1", "tc2", "tc3")}
    assert {r[-1] for r in paired["data"]} <= set(VERDICTS)
    assert len(logged_table(summaries[-1], "phases")["data"]) == 4 * 4 * 3
