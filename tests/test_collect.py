"""The fast collection path against torchrl's: the sampling policy against the actor, the
BatchedCollector against the Collector."""
import pytest
import torch
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.envs.utils import ExplorationType, set_exploration_type

from lunar_exp.envs.batched import BatchedLandingEnv
from lunar_exp.rl.collect import BatchedCollector
from lunar_exp.rl.models import build_actor_critic, obs_size, sampling_policy
from lunar_exp.task import observations as O


@pytest.fixture
def actor(cfg):
    torch.manual_seed(0)
    actor, _, norm = build_actor_critic(cfg.algo, obs_size())
    norm.update(torch.randn(64, obs_size()) * 3 + 1)      # a non-trivial normalization
    with torch.no_grad():                                # and a mean away from zero
        for p in actor.parameters():
            p.add_(0.05 * torch.randn_like(p))
    return actor


def _obs(n=32):
    g = torch.Generator().manual_seed(1)
    return TensorDict({"observation": torch.randn(n, O.SIZE, generator=g)}, [n])


def test_sampling_policy_draws_what_the_actor_draws(actor):
    fast = sampling_policy(actor)
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        torch.manual_seed(5)
        ref = actor(_obs())
        torch.manual_seed(5)
        out = fast(_obs())
        for k in ("loc", "scale", "action"):
            torch.testing.assert_close(out[k], ref[k], rtol=0, atol=0)
        assert ref["action"].std() > 0.05                # really sampled, not the mean
        # Its log-prob is what the loss recomputes from the actor's distribution.
        torch.testing.assert_close(out["action_log_prob"], ref["action_log_prob"],
                                   rtol=0, atol=1e-5)
        dist = actor.get_dist(out.clone())
        torch.testing.assert_close(out["action_log_prob"], dist.log_prob(out["action"]),
                                   rtol=0, atol=1e-5)
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        torch.testing.assert_close(fast(_obs())["action"], actor(_obs())["action"], rtol=0, atol=0)


def test_sampling_policy_shares_the_actor_parameters(actor):
    fast = sampling_policy(actor)
    with torch.no_grad():
        before = fast(_obs())["loc"]
        for p in actor.parameters():
            p.mul_(1.5)
        assert not torch.equal(fast(_obs())["loc"], before)


def _collect(make, cfg, n=3, steps=12, batches=2, critic_state=False):
    env = BatchedLandingEnv(cfg, n, seed=4, critic_state=critic_state)
    torch.manual_seed(9)
    col = make(env, n * steps, n * steps * batches)
    out = [b.clone() for b in col]
    col.shutdown()
    return out


@pytest.mark.parametrize("critic_state", [False, True])
def test_batched_collector_yields_the_collector_batches(make_cfg, actor, critic_state):
    cfg = make_cfg("env.episode_steps=7")                 # resets inside and across batches
    policy = sampling_policy(actor)
    ref = _collect(lambda e, f, t: Collector(e, policy, frames_per_batch=f, total_frames=t,
                                             auto_register_policy_transforms=False), cfg,
                   critic_state=critic_state)
    fast = _collect(lambda e, f, t: BatchedCollector(e, policy, f, t), cfg,
                    critic_state=critic_state)
    assert ("critic_state" in fast[0].keys()) == critic_state == \
        (("next", "critic_state") in ref[0].keys(True))
    assert len(fast) == len(ref) == 2
    for b_ref, b_fast in zip(ref, fast):
        assert b_fast.batch_size == b_ref.batch_size
        keys = set(b_fast.keys(True, True))
        # The Collector also carries reward terms and diagnostics over to the root (zeros
        # after a reset); nothing else differs.
        extra = set(b_ref.keys(True, True)) - keys - {"reward_terms", "diagnostics"}
        assert not extra and keys <= set(b_ref.keys(True, True))
        for k in keys:
            assert b_fast[k].dtype == b_ref[k].dtype, k
            torch.testing.assert_close(b_fast[k], b_ref[k], rtol=0, atol=1e-6, msg=str(k))
    assert ref[0]["next", "done"].any() and ref[1]["next", "done"].any()
    assert ref[1]["collector", "traj_ids"].max() > 3     # new trajectories were numbered


@pytest.mark.parametrize("matmul_dtype", ["float32", "bfloat16"])
def test_update_recomputes_the_log_probs_the_batch_was_collected_with(make_cfg, matmul_dtype):
    # Collection calls the actor on one step of the envs at a time, the update on the whole
    # batch at once; both must compute the same function, or the first epoch's PPO ratios
    # would not start at 1. In float32 that holds to float32 rounding (the kernels' summation
    # order depends on the batch size: ~2e-6 here). bfloat16 kernels are not
    # batch-invariant on every CPU (AMX picks another blocking for a batch of 4 than of 64:
    # action means differ by ~1e-4 on one Xeon, bit-equal on another), so there the test asks
    # what PPO needs: ratios within 1 % of 1, far inside the 0.2 clip range.
    cfg = make_cfg(f"algo.matmul_dtype={matmul_dtype}")
    torch.manual_seed(0)
    actor, _, norm = build_actor_critic(cfg.algo, obs_size())
    norm.update(torch.randn(64, obs_size()) * 3 + 1)
    with torch.no_grad():
        for p in actor.parameters():
            p.add_(0.05 * torch.randn_like(p))
    env = BatchedLandingEnv(cfg, 4, seed=0)
    batch = BatchedCollector(env, sampling_policy(actor), 64, 64).rollout(16).reshape(-1)
    key = actor.module[1].log_prob_key
    with torch.no_grad():
        params = actor.module[0](batch.clone())
        again = actor.get_dist(batch.clone()).log_prob(batch["action"])
    torch.testing.assert_close(params["scale"], batch["scale"], rtol=0, atol=0)
    # torchrl's TanhNormal recovers the pre-tanh sample from the float32 action by atanh,
    # which loses digits within ~1e-4 of the bounds (in float32 as well): compare the rest.
    inner = batch["action"].abs().amax(-1) < 0.999
    assert inner.sum() > 10
    # Tolerances from the precision, not from one CPU. float32: a different summation order
    # over 512 products of order 1 moves a sum by up to ~512 x 6e-8 = 3e-5 worst case (2e-6
    # seen); the log-prob sums 12 such errors scaled by z / scale (~10): ratios within 1e-3.
    # bfloat16: hidden activations rounded to 8 bits (relative 2^-9 = 2e-3) when the kernels
    # block differently; loc within 2e-3, and PPO needs ratios far inside its 0.2 clip: 1 %.
    loc_tol, ratio_tol = (2e-5, 1e-3) if matmul_dtype == "float32" else (2e-3, 1e-2)
    assert (params["loc"] - batch["loc"]).abs().max() < loc_tol
    ratio = (again - batch[key])[inner].exp()
    assert (ratio - 1).abs().max() < ratio_tol
    env.close()


def test_batched_collector_rejects_a_ragged_batch(cfg, actor):
    env = BatchedLandingEnv(cfg, 3, seed=0)
    with pytest.raises(ValueError, match="frames_per_batch=10 is not a multiple of num_envs=3"):
        BatchedCollector(env, sampling_policy(actor), 10, 10)
    env.close()


@pytest.mark.slow
def test_ppo_learns_the_same_with_either_collector(tmp_path):
    from lunar_exp.config import compose
    from lunar_exp.rl.logger import RunLogger
    from lunar_exp.rl.runner import train

    rows = {}
    for kind in ("batched", "torchrl"):
        # One minibatch of the whole batch, as the paper's table (the smoke preset's two
        # minibatches are covered by test_train).
        cfg = compose(["+experiment=smoke", "wandb.mode=disabled", "eval.every=0",
                       "checkpoint.every=0", "algo.total_frames=1024", "eval.episodes=2",
                       "algo.minibatch_size=512", f"algo.collector={kind}"])
        log = RunLogger(cfg, tmp_path / kind)
        rows[kind] = train(cfg, tmp_path / kind, log, progress=False)
        log.close()
    for k in ("loss/objective", "loss/critic", "loss/approx_kl", "eval/return"):
        assert rows["batched"][k] == pytest.approx(rows["torchrl"][k], rel=1e-4, abs=1e-7), k


def test_evaluate_rollout_scores_the_episodes_env_rollout_scores(make_cfg, actor):
    from lunar_exp.rl.collect import evaluate_rollout
    from lunar_exp.rl.episodes import first_episodes

    cfg = make_cfg("env.episode_steps=9")
    env = BatchedLandingEnv(cfg, 3, seed=2)
    terms = env.reward_term_names
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        ref = env.rollout(20, actor, break_when_any_done=False, auto_reset=True)
    env.set_seed(2)
    fast = evaluate_rollout(env, sampling_policy(actor), 20)
    assert fast.shape == (3, 9)                          # stopped once every env had finished
    want, got = first_episodes(ref, 3, terms), first_episodes(fast, 3, terms)
    assert len(got) == 3 and [e["length"] for e in got] == [9, 9, 9]
    for a, b in zip(want, got):
        assert a.keys() == b.keys()
        assert b["cause"] == a["cause"]
        for k in a.keys() - {"cause"}:
            assert b[k] == pytest.approx(a[k], rel=1e-5, abs=1e-6), k


def test_batched_collector_refuses_a_non_finite_observation(cfg, actor):
    env = BatchedLandingEnv(cfg, 2, seed=0)
    col = BatchedCollector(env, sampling_policy(actor), 4, 4)
    env.reset_all()
    geometry = env.logic._geometry

    def broken(sig, rows):
        geo = geometry(sig, rows)
        geo.clearance = geo.clearance * float("nan")
        return geo

    env.logic._geometry = broken
    with pytest.raises(FloatingPointError, match="non-finite observation 'clearance'"):
        next(iter(col))
