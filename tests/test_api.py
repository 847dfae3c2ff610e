"""The public API as a TorchRL or dm_control user meets it: conformance suites, specs on both
backends, seeds, observables that read physics, and an env that outlives its collector."""

import numpy as np
import pytest
import torch
from absl.testing import absltest
from dm_env import test_utils
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.envs import ExcludeTransform, ParallelEnv, TransformedEnv
from torchrl.envs.utils import check_env_specs

import lunar_exp
from lunar_exp.task import observations as O

SHORT = ["env.episode_steps=50"]


class ComposerEnvConformance(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """dm_env's own conformance suite on make_composer_env()."""

    def make_object_under_test(self):
        return lunar_exp.make_composer_env(SHORT)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["batched", "composer"])
@pytest.mark.parametrize("n", [1, 4])
def test_check_env_specs_on_both_backends(backend, n):
    env = lunar_exp.make_env(SHORT, num_envs=n, seed=0, backend=backend)
    assert env.batch_size == torch.Size([n])
    check_env_specs(env)
    td = env.rollout(5)
    assert td.shape == (n, 5) and td["observation"].shape == (n, 5, O.SIZE)
    for name, s in env.observation_layout.items():       # named slices of the flat vector
        torch.testing.assert_close(td[name], td["observation"][..., s], rtol=0, atol=0)
    env.close()


def _batched_env():
    return lunar_exp.make_env(SHORT, num_envs=1, seed=0, backend="batched")


@pytest.mark.slow
def test_check_env_specs_inside_parallel_env():
    env = ParallelEnv(2, _batched_env)
    try:
        check_env_specs(env)
    finally:
        env.close()


def test_reward_terms_and_diagnostics_can_be_dropped():
    env = TransformedEnv(lunar_exp.make_env(SHORT, num_envs=2),
                         ExcludeTransform("reward_terms", "diagnostics"))
    check_env_specs(env)
    keys = set(env.rollout(3).keys(True, True))
    assert "observation" in keys and not {"reward_terms", "diagnostics"} & {k[-1] if isinstance(k, tuple) else k for k in keys}


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["batched", "composer"])
def test_env_stays_usable_after_a_collector_finished(backend):
    env = lunar_exp.make_env(SHORT, num_envs=2, backend=backend)
    zero = TensorDictModule(lambda x: torch.zeros(x.shape[0], 12), in_keys=["observation"],
                            out_keys=["action"])
    for _ in Collector(env, zero, frames_per_batch=10, total_frames=10,
                       auto_register_policy_transforms=False):
        pass                                    # the Collector closes its env at the end
    td = env.rollout(3, zero)
    assert td.shape == (2, 3)


def test_bad_overrides_fail_before_anything_is_built():
    from lunar_exp.validate import ConfigError

    with pytest.raises(ConfigError, match="env.slope"):
        lunar_exp.make_env(["env.slope=120"])
    with pytest.raises(ValueError, match="num_envs"):
        lunar_exp.make_env(num_envs=0)


# ---- seeds ------------------------------------------------------------------------------

def _masses(env):
    env.reset()
    return [e.total_mass for e in env.episodes]


def test_seeds_never_share_a_stream():
    # With RandomState(seed + i), seeds 0 and 1 of a 16-env run shared 15 of 16 streams.
    a = _masses(lunar_exp.make_env(num_envs=16, seed=0))
    b = _masses(lunar_exp.make_env(num_envs=16, seed=1))
    assert not set(a) & set(b)
    # A stream belongs to (seed, env index): a smaller batch is a prefix of a larger one.
    assert _masses(lunar_exp.make_env(num_envs=4, seed=0)) == a[:4]


@pytest.mark.slow
def test_set_seed_means_the_same_on_both_backends():
    bat = lunar_exp.make_env(SHORT, num_envs=3, seed=0, backend="batched")
    com = lunar_exp.make_env(SHORT, num_envs=3, seed=0, backend="composer")
    bat.set_seed(5)
    com.set_seed(5)
    tb, tc = bat.reset(), com.reset()
    torch.testing.assert_close(tb["observation"], tc["observation"], rtol=0, atol=1e-6)
    assert [t.episode.total_mass for t in com.tasks] == [e.total_mass for e in bat.episodes]
    bat.set_seed(6)
    assert not torch.equal(bat.reset()["observation"], tb["observation"])


def test_composer_env_draws_env_zero_of_the_batched_env():
    com = lunar_exp.make_composer_env(seed=3)
    com.reset()
    bat = lunar_exp.make_env(num_envs=2, seed=3)
    assert com.task.episode.total_mass == _masses(bat)[0]


# ---- dm_control observables -------------------------------------------------------------

def test_composer_observables_read_the_physics():
    env = lunar_exp.make_composer_env(["randomization=none", "env.slope=0"])
    ts = env.reset()
    before = float(ts.observation["clearance"][0])
    physics = env.physics
    clearance = env.task.task_observables["clearance"].observation_callable(physics)
    assert clearance()[0] == pytest.approx(before, abs=1e-6)
    physics.named.data.qpos[0:3] = physics.named.data.qpos[0:3] + [0.0, 0.0, 0.5]
    physics.forward()
    assert clearance()[0] == pytest.approx(before + 0.5, abs=1e-3)


# ---- the policy as a callable -----------------------------------------------------------

@pytest.mark.slow
def test_load_policy_maps_observations_to_actions(tmp_path):
    from lunar_exp.config import compose
    from lunar_exp.train import run

    cfg = compose(["+experiment=smoke", "wandb.mode=disabled", "algo.total_frames=1024",
                   "eval.every=0", "eval.episodes=2"])
    run(cfg, tmp_path, progress=False)
    policy = lunar_exp.load_policy(tmp_path / "checkpoints" / "final.pt")
    env = lunar_exp.make_env(SHORT, num_envs=3)
    td = env.reset()
    action = policy(td["observation"])
    assert action.shape == (3, 12) and action.abs().max() <= 1
    td = env.rollout(4, policy)                          # also drives a TorchRL rollout
    assert td.shape == (3, 4)
    # what its actions mean travels with it: an env built from them is one it was trained for
    assert "task.action.base=impedance" in policy.env_overrides
    assert any(o.startswith("controller.stiffness_scale=") for o in policy.env_overrides)
    assert lunar_exp.make_env(policy.env_overrides + SHORT, num_envs=1).batch_size == (1,)


@pytest.mark.slow
def test_readme_torchrl_ppo_example_trains(capsys):
    # The README's example, run as it stands: PPO from TorchRL's documented parts only.
    import re
    from pathlib import Path

    readme = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    code = re.search(r"<!-- example: torchrl-ppo -->\n```python\n(.*?)```", readme, re.S).group(1)
    scope = {}
    torch.manual_seed(0)
    exec(compile(code, "README.md", "exec"), scope)
    assert len(capsys.readouterr().out.splitlines()) == 4          # one line per batch
    loss = scope["loss"]
    assert all(torch.isfinite(loss[k]) for k in ("loss_objective", "loss_critic"))
    state = scope["optim"].state_dict()["state"]
    assert state and all(s["step"] == 16 for s in state.values())  # 4 batches x 4 epochs
    assert all(s["exp_avg"].abs().sum() > 0 for s in state.values())  # gradients reached all


def test_make_env_draws_the_scenario_episodes():
    env = lunar_exp.make_env(["scenario=tc3"], num_envs=3)
    env.reset()
    tc3 = compose_scenario("tc3")
    assert {e.total_mass for e in env.episodes} == {tc3.total_mass.value}
    assert {e.vertical_velocity for e in env.episodes} == {tc3.vertical_velocity.value}


def compose_scenario(name):
    from lunar_exp.config import compose

    return compose([f"scenario={name}"]).scenario.randomization


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["batched", "composer"])
def test_a_reopened_env_goes_on_with_its_streams(backend):
    env = lunar_exp.make_env(SHORT, num_envs=2, seed=4, backend=backend)
    first = env.reset()["observation"]
    second = env.reset()["observation"]               # the next episodes of the streams
    env.close()
    env.set_seed(4)                                   # allowed while closed
    again = env.reset()["observation"]
    torch.testing.assert_close(again, first, rtol=0, atol=1e-6)
    env.close()
    torch.testing.assert_close(env.reset()["observation"], second, rtol=0, atol=1e-6)


# ---- what third parties see ----------------------------------------------------------------

def test_the_critic_state_is_not_an_observation_unless_asked_for():
    """A generic 'concatenate every observation' wrapper must not hand a policy the episode's
    drawn parameters: "critic_state" is in the outputs only with critic_state=True."""
    env = lunar_exp.make_env(SHORT, num_envs=2)
    assert "critic_state" not in env.observation_spec.keys()
    assert "critic_state" not in env.reset().keys()
    priv = lunar_exp.make_env(SHORT, num_envs=2, critic_state=True)
    assert "critic_state" in priv.observation_spec.keys()
    td = priv.rand_step(priv.reset())
    assert td["next", "critic_state"].shape == (2, 12)
    check_env_specs(priv)


def test_make_env_takes_threads_and_bounds_its_sizes():
    env = lunar_exp.make_env(SHORT, num_envs=2, threads=1)
    assert env.nthread == 1
    for bad in ({"num_envs": 100_000}, {"num_envs": 0}, {"threads": 0}, {"threads": 2.5}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            lunar_exp.make_env(SHORT, **bad)


def test_dm_env_users_read_the_diagnostics_through_the_task():
    from lunar_exp.task.landing import DIAGNOSTICS

    env = lunar_exp.make_composer_env(SHORT)
    env.reset()
    assert env.task.diagnostics() == {} and env.task.reward_terms() == {}
    ts = env.step(np.zeros(env.action_spec().shape))
    d = env.task.diagnostics()
    assert set(d) == set(DIAGNOSTICS)
    assert isinstance(d["success"], bool) and isinstance(d["cause"], int)
    assert d["peak_lin_acc"] >= d["step_lin_acc"] >= 0
    assert sum(env.task.reward_terms().values()) == pytest.approx(ts.reward, rel=1e-9, abs=1e-9)
