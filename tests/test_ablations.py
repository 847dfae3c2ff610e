"""The ablation arms: reward-only variants in reward=, variants of the action, observation and
randomization in variant=; each changes what it names and nothing else, and every arm scores
the same evaluation episodes."""
import numpy as np
import pytest

from lunar_exp.config import compose
from lunar_exp.task.rewards import RewardFunction
from lunar_exp.validate import validate

PEAK_TERMS = {"lin_acc_barrier", "ang_acc_barrier", "step_peak_lin_acc", "step_peak_ang_acc",
              "peak_growth_lin", "peak_growth_ang", "terminal_peak_lin", "terminal_peak_ang"}
REWARDS = ["paper", "peak_led", "no_peak", "no_barrier", "no_peak_growth", "no_gating"]
VARIANTS = ["default", "world_frame", "no_dr", "end_to_end"]


def active(cfg):
    return set(RewardFunction(cfg.reward, 0.02).terms)


@pytest.mark.parametrize("over", [f"reward={r}" for r in REWARDS] + [f"variant={v}" for v in VARIANTS])
def test_every_ablation_composes_and_validates(over):
    validate(compose([over]))


def test_reward_variants_change_only_the_reward():
    base = compose([])
    paper = active(base)
    assert paper - active(compose(["reward=no_peak"])) == PEAK_TERMS
    assert paper - active(compose(["reward=no_barrier"])) == {"lin_acc_barrier", "ang_acc_barrier"}
    assert paper - active(compose(["reward=no_peak_growth"])) == {"peak_growth_lin", "peak_growth_ang"}
    g = compose(["reward=no_gating"]).reward.terms
    assert not g.attitude.params.gated and g.attitude.weight == -30.0
    for r in REWARDS:
        c = compose([f"reward={r}"])
        for group in ("task", "randomization", "env", "algo", "scenario", "controller"):
            assert c[group] == base[group], (r, group)


def test_variants_change_only_what_they_name():
    """Each variant differs from the default in its own keys alone, and keeps the reward."""
    base = compose([])
    named = {"world_frame": {("task", "observation")}, "end_to_end": {("task", "action")},
             "no_dr": {("randomization",)}}
    assert compose(["variant=no_dr"]).randomization.total_mass.distribution == "fixed"
    assert compose(["variant=world_frame"]).task.observation.frame == "world"
    assert compose(["variant=end_to_end"]).task.action.residual is False
    for v, keys in named.items():
        c = compose([f"variant={v}"])
        assert c.reward == base.reward, v
        changed = {("randomization",)} if c.randomization != base.randomization else set()
        changed |= {("task", k) for k in base.task if c.task[k] != base.task[k]}
        for group in ("env", "algo", "scenario", "controller", "robot"):
            assert c[group] == base[group], (v, group)
        assert changed == keys, v
    # and compose with any reward variant
    c = compose(["variant=world_frame", "reward=no_peak"])
    assert c.task.observation.frame == "world" and active(c) == active(compose(["reward=no_peak"]))


def test_the_world_frame_variant_keeps_the_controller_in_the_terrain_frame():
    """Under variant=world_frame the policy sees the world frame, but the classical base action
    under the residual is the default's on the same states (on an 8 deg slope, where the two
    frames differ)."""
    from lunar_exp.envs.batched import BatchedLandingEnv
    from lunar_exp.envs.factory import scenario_randomization

    runs = []
    for v in ("default", "world_frame"):
        cfg = compose([f"variant={v}", "scenario=tc3", "env.episode_steps=60"])
        env = BatchedLandingEnv(cfg, 2, randomization=scenario_randomization(cfg), seed=0)
        obs, base = [env.reset_all()], []
        zero = np.zeros((2, 12))
        for _ in range(30):                    # through touchdown: leveling acts once in contact
            base.append(env.logic.applied_action(zero))
            obs.append(env.advance(zero).obs)
        runs.append((np.array(obs), np.array(base)))
        env.close()
    (obs_d, base_d), (obs_w, base_w) = runs
    assert np.abs(base_d).max() > 0.05                  # the controller acts
    np.testing.assert_array_equal(base_w, base_d)
    assert np.abs(obs_w - obs_d).max() > 1e-3            # the policy's view is what changed


@pytest.mark.parametrize("scenario", ["random", "tc1", "tc2", "tc3"])
def test_every_variant_scores_the_same_evaluation_episodes(scenario):
    """Scenarios are absolute: no_dr trains on one episode but is evaluated on the same drawn
    episodes as the default, and so are the others (tc1-3 inherit nothing from training)."""
    from lunar_exp.envs.factory import scenario_randomization
    from lunar_exp.seeding import stream
    from lunar_exp.sim.episode import sample_episode
    from lunar_exp.task.landing import episode_parameters

    def drawn(over):
        cfg = compose([*over, f"scenario={scenario}"])
        rand = scenario_randomization(cfg)
        eps = [sample_episode(rand, cfg.env, stream(0, i, "eval")) for i in range(6)]
        return episode_parameters(eps)

    default = drawn([])
    for over in (["variant=no_dr"], ["variant=world_frame"], ["randomization=none"],
                 ["randomization.total_mass.range=[300,301]"]):
        np.testing.assert_array_equal(drawn(over), default, err_msg=str(over))
    if scenario == "random":
        assert np.ptp(default[:, 0]) > 10              # the envelope: the masses differ
