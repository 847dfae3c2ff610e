"""A second algorithm through the registry: one module (rl/algorithms/a2c.py), one YAML that is
also its schema (conf/algo/a2c.yaml) and one ALGORITHMS entry. It validates by its own keys,
trains through the runner, checkpoints, resumes and evaluates like PPO."""
import json

import pytest
import torch

from lunar_exp.config import compose
from lunar_exp.rl import checkpoint as ckpt_io
from lunar_exp.rl.algorithms import ALGORITHMS, algorithm_class, register
from lunar_exp.validate import ConfigError, validate

TINY = ["algo=a2c", "algo.hidden=[32,32]", "algo.num_envs=4", "algo.rollout_length=32",
        "algo.total_frames=256", "env.episode_steps=40", "task.success.window=0.3",
        "eval.every=0", "eval.episodes=2", "eval.video_every=0", "wandb.mode=disabled"]


def test_each_algorithm_is_checked_by_its_own_schema():
    validate(compose(["algo=a2c"]))
    validate(compose(["algo=ppo"]))
    with pytest.raises(ConfigError, match="algo.minibatch_size: unknown key"):
        validate(compose(["algo=a2c", "+algo.minibatch_size=256"]))
    with pytest.raises(ConfigError, match=r"algo.(clip_epsilon|epochs|kl_stop|\w+): unknown key"):
        validate(compose(["algo.name=a2c"]))           # PPO's keys under A2C's name
    with pytest.raises(ConfigError, match="algo.lr=-1"):
        validate(compose(["algo=a2c", "algo.lr=-1"]))    # A2C's own check
    with pytest.raises(ConfigError, match="algo.name='sgd'"):
        validate(compose(["algo.name=sgd"]))


def test_register_adds_an_algorithm_by_name():
    class Mine(algorithm_class("a2c")):
        name = "mine"
    try:
        register("mine", Mine)
        assert algorithm_class("mine") is Mine
    finally:
        ALGORITHMS.pop("mine")
    with pytest.raises(ConfigError, match="allowed"):
        algorithm_class("mine")


@pytest.mark.slow
def test_a2c_trains_checkpoints_resumes_and_evaluates(tmp_path):
    from lunar_exp.evaluate import evaluate
    from lunar_exp.train import run

    cfg = compose(TINY)
    summary = run(cfg, tmp_path / "run", progress=False)
    assert summary["frames"] == 256 and summary["iteration"] == 2
    final = tmp_path / "run" / "checkpoints" / "final.pt"
    ck = ckpt_io.load(final, cfg)
    assert ck["algorithm"] == "a2c" and ck["config"]["algo"]["name"] == "a2c"
    assert "optimizer" in ck["state"]
    rows = [json.loads(l) for l in open(tmp_path / "run" / "metrics.jsonl")]
    assert "loss/objective" not in rows[0] and "loss/objective" in rows[1]   # batch 1 seeds
    # the update moved the actor away from its initialization
    torch.manual_seed(cfg.seed)
    from lunar_exp.rl.algorithms import make_algorithm
    from lunar_exp.rl.models import obs_size
    fresh = make_algorithm(cfg.algo, obs_size(), torch.device("cpu")).state_dict()["actor"]
    assert any(not torch.equal(fresh[k], ck["state"]["actor"][k]) for k in fresh
               if "normalizer" not in k)

    resumed = run(compose([*TINY, "algo.total_frames=384", f"resume={final}"]),
                  tmp_path / "resumed", progress=False)
    assert resumed["frames"] == 384

    ecfg = compose(["algo=a2c", "env.episode_steps=40", "task.success.window=0.3",
                    "policy=checkpoint", f"checkpoint={final}", "episodes=2", "media=false",
                    "scenario=tc1"], config_name="evaluate")
    result = evaluate(ecfg, tmp_path / "eval")
    saved = json.loads((tmp_path / "eval" / "eval.json").read_text())
    assert saved["summary"]["episodes"] == 2 == result["summary"]["episodes"]
    assert str(final) in json.dumps(saved)                  # scored that checkpoint
