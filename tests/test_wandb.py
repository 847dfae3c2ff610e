"""What wandb receives: read back from the offline run's own record file (no server), so the
dashboard's grouping is checked where it is made."""
from lunar_exp.config import compose
from lunar_exp.rl.logger import RunLogger, condition
from wandb_files import run_record


def test_a_run_is_named_grouped_and_tagged_by_its_condition(tmp_path, monkeypatch):
    monkeypatch.setenv("WANDB_SILENT", "true")
    overrides = ["variant=world_frame", "env.slope=4", "seed=2"]
    cfg = compose(["wandb.mode=offline", *overrides])
    log = RunLogger(cfg, tmp_path, choices={"variant": "world_frame", "reward": "peak_led"},
                    group="study", overrides=overrides)
    log.log({"eval/return": 1.0}, step=1)
    log.close()
    run = run_record(tmp_path)
    assert run.run_group == "study"
    assert run.job_type == "env.slope=4 variant=world_frame" == condition(overrides)
    assert run.display_name == "env.slope=4 variant=world_frame-s2"
    assert {"variant=world_frame", "env.slope=4", "seed=2", "reward=peak_led"} <= set(run.tags)


def test_the_condition_leaves_out_the_seed_and_bookkeeping():
    assert condition([]) == "default"
    assert condition(["seed=1", "threads=1", "hydra.run.dir=x", "wandb.mode=offline"]) == "default"
    assert condition(["reward=no_peak", "seed=0"]) == condition(["seed=1", "reward=no_peak"])


def test_a_study_run_is_grouped_by_its_study_and_named_by_its_arm(tmp_path, monkeypatch):
    """In a study the group is the study (not the sweep's timestamp), job_type the arm, the
    name <arm>-s<seed>; the tags are the choices, what the arm's preset sets and the seed,
    never the bookkeeping (threads, the study's own switches, where it resumes from)."""
    monkeypatch.setenv("WANDB_SILENT", "true")
    overrides = ["+ablation=paper_formulation", "seed=1", "study.name=abl", "study.resume=true",
                 "threads=1", "resume=/some/where/last.pt"]
    cfg = compose(["wandb.mode=offline", *overrides[:4], "threads=1"])
    log = RunLogger(cfg, tmp_path, choices={"ablation": "paper_formulation", "reward": "paper"},
                    group="2026-12-20", overrides=overrides,
                    tags=["ablation=paper_formulation", "task.action.base=nominal"])
    log.log({"eval/return": 1.0}, step=1)
    log.close()
    run = run_record(tmp_path)
    assert run.run_group == "abl" and run.job_type == "paper_formulation"
    assert run.display_name == "paper_formulation-s1"
    tags = set(run.tags)
    assert {"ablation=paper_formulation", "reward=paper", "task.action.base=nominal",
            "+ablation=paper_formulation", "seed=1"} <= tags
    assert not {t for t in tags if t.startswith(("threads=", "study.", "resume="))}
    # an explicit wandb.group still wins
    cfg = compose(["wandb.mode=offline", "wandb.group=mine", "+ablation=full"])
    log = RunLogger(cfg, tmp_path / "other", overrides=["+ablation=full"])
    log.close()
    assert run_record(tmp_path / "other").run_group == "mine"
