"""PPO from TorchRL parts (Collector, GAE, ClipPPOLoss) with the paper's PPO table."""
from __future__ import annotations

import math
import signal
import time
from pathlib import Path

import numpy as np
import torch
from tensordict import TensorDict
from tensordict.nn import TensorDictModule
from torchrl.collectors import Collector
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import ProbabilisticActor
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE
from tqdm import tqdm

from lunar_exp.envs.batched import BatchedLandingEnv
from lunar_exp.envs.factory import make_env, scenario_randomization
from lunar_exp.rl import checkpoint as ckpt_io
from lunar_exp.rl.collect import BatchedCollector, evaluate_rollout
from lunar_exp.rl.episodes import EpisodeTracker, first_episodes, summarize
from lunar_exp.rl.models import OBS_KEYS, build_actor_critic, obs_size, sampling_policy
from lunar_exp.sim.names import N_JOINTS


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


class NominalPolicy(TensorDictModule):
    """Zero residual: the nominal PD posture alone (the baseline)."""

    def __init__(self):
        super().__init__(lambda x: torch.zeros(*x.shape[:-1], N_JOINTS, dtype=x.dtype),
                         in_keys=["joint_pos"], out_keys=["action"])


@torch.no_grad()
def evaluate_policy(env, policy, episodes_needed: int, max_steps: int, term_names) -> list[dict]:
    """Deterministic rollouts of a (batched) env until each env finished one episode."""
    if isinstance(env, BatchedLandingEnv):
        if isinstance(policy, ProbabilisticActor):
            policy = sampling_policy(policy)
        td = evaluate_rollout(env, policy, max_steps)
    else:
        with set_exploration_type(ExplorationType.DETERMINISTIC):
            td = env.rollout(max_steps, policy, break_when_any_done=False, auto_reset=True)
    n = env.batch_size[0] if env.batch_size else 1
    eps = first_episodes(td, n, term_names)
    return eps[:episodes_needed]


class _checkpoint_on_crash:
    """An exception out of the training loop still leaves last.pt behind."""

    def __init__(self, save):
        self.save = save

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and issubclass(exc_type, Exception):
            self.save("last.pt")
        return False


class _Stop:
    """SIGINT/SIGTERM -> finish the current iteration, checkpoint, close loggers."""

    def __init__(self):
        self.requested = None
        self._old = {}

    def __enter__(self):
        for s in (signal.SIGINT, signal.SIGTERM):
            self._old[s] = signal.signal(s, self._handle)
        return self

    def _handle(self, signum, frame):
        self.requested = signal.Signals(signum).name

    def __exit__(self, *exc):
        for s, h in self._old.items():
            signal.signal(s, h)


def make_collector(env, actor, kind: str, frames_per_batch: int, total_frames: int, device):
    """algo.collector: the BatchedCollector (batched env, CPU policy) or torchrl's Collector.
    Both draw actions with sampling_policy(actor) and yield the same batches."""
    policy = sampling_policy(actor)
    fast = isinstance(env, BatchedLandingEnv) and device.type == "cpu"
    if kind == "batched" or (kind == "auto" and fast):
        if not fast:
            raise ValueError("algo.collector=batched: needs env.backend=batched and a CPU policy")
        return BatchedCollector(env, policy, frames_per_batch, total_frames)
    # The policy is feed-forward: it needs no env transforms (no InitTracker).
    return Collector(env, policy, frames_per_batch=frames_per_batch, total_frames=total_frames,
                     device=device, auto_register_policy_transforms=False)


def train(cfg, run_dir: Path, logger, progress: bool = True) -> dict:
    """Train PPO; returns the final summary. Checkpoints land in run_dir/checkpoints."""
    algo = cfg.algo
    # Few torch threads while collecting (algo.collect_threads): the policy call is small, and
    # idle OpenMP threads spin and steal the cores MuJoCo's rollout threads need. The update
    # uses cfg.threads.
    torch.set_num_threads(algo.collect_threads)
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    device = resolve_device(cfg.device)
    run_dir = Path(run_dir)
    ckpt_dir = run_dir / "checkpoints"

    revision = ckpt_io.git_revision()          # the code this process runs
    start = ckpt_io.load(cfg.resume, cfg) if cfg.resume else None
    eval_rand = scenario_randomization(cfg)
    env = make_env(cfg, algo.num_envs, seed=cfg.seed,
                   randomization=eval_rand if cfg.train_on_scenario else None)
    eval_seed = cfg.seed + 1_000_003
    eval_env = make_env(cfg, cfg.eval.episodes, seed=eval_seed, randomization=eval_rand)
    term_names = list(env.observation_spec["terms"].keys())
    actor, critic, norm = build_actor_critic(algo, obs_size(env.observation_spec), device=device)
    loss_fn = ClipPPOLoss(actor, critic, clip_epsilon=algo.clip_epsilon,
                          entropy_bonus=algo.entropy_coef > 0, entropy_coeff=algo.entropy_coef,
                          critic_coeff=algo.value_coef, loss_critic_type="l2",
                          normalize_advantage=algo.normalize_advantage)
    gae = GAE(gamma=algo.gamma, lmbda=algo.gae_lambda, value_network=critic, average_gae=False)
    optim = torch.optim.Adam(loss_fn.parameters(), lr=algo.lr)
    frames, iteration, best = 0, 0, -math.inf
    if start is not None:
        actor.load_state_dict(start["actor"])
        critic.load_state_dict(start["critic"])
        if start["optimizer"] is not None:
            optim.load_state_dict(start["optimizer"])
        frames, iteration = start["frames"], start["iteration"]
        best = start["extra"].get("best_eval_return", -math.inf)

    remaining = int(algo.total_frames) - frames
    summary = {"frames": frames, "iteration": iteration}
    if remaining <= 0:
        env.close(), eval_env.close()
        return summary
    fpb = int(algo.frames_per_batch)
    collector = make_collector(env, actor, algo.collector, fpb,
                               math.ceil(remaining / fpb) * fpb, device)
    tracker = EpisodeTracker(algo.num_envs, term_names)
    recent: list[dict] = []
    bar = tqdm(total=int(algo.total_frames), initial=frames, unit="frame", disable=not progress,
               dynamic_ncols=True, smoothing=0.1)
    t_start = t_prev = time.time()
    frames_at_start = frames

    def save(name, eval_return=None):
        ckpt_io.save(ckpt_dir / name, cfg=cfg, actor=actor, critic=critic, optimizer=optim,
                     frames=frames, iteration=iteration,
                     extra={"best_eval_return": best, "eval_return": eval_return},
                     revision=revision)

    stop_reason = "total_frames"
    with _Stop() as stop, _checkpoint_on_crash(save):
        for data in collector:
            data = data.to(device)
            finished = tracker.update(data)
            recent = (recent + finished)[-100:]
            # PPO sees rewards times algo.reward_scale (value targets of order 1); every logged
            # return is in the reward's own units.
            data.set(("next", "reward"), data.get(("next", "reward")) * algo.reward_scale)
            if norm.count > 0:
                torch.set_num_threads(cfg.threads)
                stats = _ppo_update(data, loss_fn, gae, optim, algo, actor, critic)
                torch.set_num_threads(algo.collect_threads)
            else:
                # A fresh run's first batch only seeds the normalizer (no loss rows): it was
                # collected on raw observations (forces in newtons), and one Adam step on
                # those moved the policy by an approximate KL of ~200, unlike any later update.
                stats = {}
            frames += data.numel()     # counted once used: a checkpoint never skips a batch
            iteration += 1
            # Normalizer statistics advance after the update: the update saw the same
            # normalization the batch was collected with.
            norm.update(torch.cat([data[k] for k in OBS_KEYS], -1))
            collector.update_policy_weights_()
            now = time.time()
            row = {"iteration": iteration, **stats,
                   "fps": data.numel() / max(now - t_prev, 1e-9),       # collection + update
                   "fps_total": (frames - frames_at_start) / (now - t_start)}
            t_prev = now
            row.update({f"train/{k}": v for k, v in summarize(finished).items()})
            row["train/recent_return"] = float(np.mean([e["return"] for e in recent])) if recent else None
            row["train/recent_success_rate"] = float(np.mean([e["success"] for e in recent])) if recent else None
            last = frames >= int(algo.total_frames) or stop.requested is not None
            if (cfg.eval.every and iteration % cfg.eval.every == 0) or last:
                eval_env.set_seed(eval_seed)   # every evaluation scores the same episodes
                ev = summarize(evaluate_policy(eval_env, actor, cfg.eval.episodes,
                                               int(cfg.env.episode_steps), term_names))
                row.update({f"eval/{k}": v for k, v in ev.items()})
                if ev["return"] > best:
                    best = ev["return"]
                    save("best.pt", ev["return"])
            logger.log(row, step=frames)
            bar.update(data.numel())
            bar.set_postfix(ret=row["train/recent_return"], succ=row["train/recent_success_rate"])
            if cfg.checkpoint.every and iteration % cfg.checkpoint.every == 0:
                save(f"iter_{iteration:06d}.pt")
            summary = row
            if stop.requested is not None:
                stop_reason = stop.requested
                break
    bar.close()
    save("last.pt")
    if stop_reason == "total_frames":
        save("final.pt")
    collector.shutdown()   # closes env
    eval_env.close()
    summary = {**summary, "frames": frames, "iteration": iteration, "stopped_by": stop_reason,
               "wall_time_s": time.time() - t_start,
               "fps_total": (frames - frames_at_start) / max(time.time() - t_start, 1e-9)}
    return summary


def _ppo_update(data: TensorDict, loss_fn, gae, optim, algo, actor, critic) -> dict:
    # The gradient-norm limit applies to each network on its own: a joint clip would let the
    # critic's large early gradients shrink the actor's step to nothing.
    groups = [list(actor.parameters()), list(critic.parameters())]
    n = data.numel()
    mb = min(int(algo.minibatch_size), n)
    logs, epochs_done, stopped_early = [], 0, False
    for epoch in range(int(algo.epochs)):
        if epoch == 0 or algo.recompute_advantage:
            with torch.no_grad():
                gae(data)
            # Once GAE has run, the loss reads only root entries: the minibatches leave the
            # next-step entries (54 of the 71 collected) out of the shuffle.
            flat = data.reshape(-1).exclude("next", "collector")
        # One minibatch of the whole batch: the loss is a mean, so shuffling it changes nothing.
        perm = torch.randperm(n) if mb < n else None
        kls = []
        for i in range(0, n - mb + 1, mb):
            batch = flat if perm is None else flat[perm[i:i + mb]]
            out = loss_fn(batch)
            loss = out["loss_objective"] + out["loss_critic"] + out.get("loss_entropy", 0.0)
            optim.zero_grad()
            loss.backward()
            gn = max(float(torch.nn.utils.clip_grad_norm_(g, algo.max_grad_norm)) for g in groups)
            optim.step()
            kl = out.get("kl_approx", torch.tensor(float("nan"))).item()
            kls.append(kl)
            logs.append({"loss/objective": out["loss_objective"].item(),
                         "loss/critic": out["loss_critic"].item(),
                         "loss/approx_kl": kl,
                         "loss/clip_fraction": out.get("clip_fraction", torch.tensor(float("nan"))).item(),
                         "loss/entropy": out.get("entropy", torch.tensor(float("nan"))).item(),
                         "loss/grad_norm": float(gn)})
        epochs_done += 1
        finite = [k for k in kls if math.isfinite(k)]
        if finite and np.mean(finite) > algo.target_kl:
            stopped_early = True
            break
    with torch.no_grad():
        v, ret = data["state_value"].reshape(-1), data["value_target"].reshape(-1)
        ev = 1.0 - torch.var(ret - v) / torch.var(ret).clamp(min=1e-8)
    stats = {}
    for k in logs[0]:
        vals = [l[k] for l in logs if math.isfinite(l[k])]
        stats[k] = float(np.mean(vals)) if vals else None
    stats.update({"loss/explained_variance": float(ev), "loss/epochs": epochs_done,
                  "loss/kl_early_stop": stopped_early,
                  "action_std": float(data["scale"].mean()) if "scale" in data.keys() else None})
    return stats
