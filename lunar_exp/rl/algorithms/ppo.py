"""PPO from TorchRL parts (GAE, ClipPPOLoss) with the paper's PPO table, as an algorithm
object: networks, normalizer, optimizer and the update; the loop is the runner's."""
from __future__ import annotations

import math

import numpy as np
import torch
from tensordict import TensorDict
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from lunar_exp.config import ConfigError, check_number
from lunar_exp.rl.algorithms.base import (ActorCritic, TrainingDiverged, batch_text,
                                          check_actor_critic, frames_per_batch)
from lunar_exp.sim.names import N_JOINTS


# algo.lr_schedule -> factor of algo.lr at a fraction of the run's frames
LR_SCHEDULES = {"constant": lambda f: 1.0, "linear": lambda f: max(0.0, 1.0 - f)}
# algo.kl_stop: where algo.target_kl ends an update (docs/formulation.md "KL stop")
KL_STOPS = ("minibatch", "epoch")
SB3_KL_FACTOR = 1.5      # minibatch: SB3 stops at 1.5 x target_kl


class PPO(ActorCritic):
    name = "ppo"

    @staticmethod
    def check_config(cfg) -> None:
        check_actor_critic(cfg, positive=("clip_epsilon", "target_kl"))
        a = cfg.algo
        if a.lr_schedule not in LR_SCHEDULES:
            raise ConfigError(f"algo.lr_schedule={a.lr_schedule!r}: allowed {list(LR_SCHEDULES)}")
        if a.kl_stop not in KL_STOPS:
            raise ConfigError(f"algo.kl_stop={a.kl_stop!r}: allowed {list(KL_STOPS)}")
        for k in ("minibatch_size", "epochs"):
            check_number(cfg, f"algo.{k}", lo=1, integer=True)
        if a.minibatch_size > frames_per_batch(a):
            raise ConfigError(f"algo.minibatch_size={a.minibatch_size}: larger than a batch "
                              f"({batch_text(a)})")
        if frames_per_batch(a) % a.minibatch_size:
            raise ConfigError(f"algo.minibatch_size={a.minibatch_size}: does not divide the batch "
                              f"({batch_text(a)}); the remainder would never be trained on")

    def __init__(self, algo_cfg, obs_size: int, device, action_size: int = N_JOINTS):
        self._build(algo_cfg, obs_size, action_size, device)
        a = algo_cfg
        self.loss_fn = ClipPPOLoss(self.actor, self.critic, clip_epsilon=a.clip_epsilon,
                                   entropy_bonus=a.entropy_coef > 0, entropy_coeff=a.entropy_coef,
                                   critic_coeff=a.value_coef, loss_critic_type="l2",
                                   normalize_advantage=a.normalize_advantage)
        self.gae = GAE(gamma=a.gamma, lmbda=a.gae_lambda, value_network=self.critic,
                       average_gae=False)
        self.optimizer = torch.optim.Adam(self.loss_fn.parameters(), lr=a.lr)

    # ---- learning ------------------------------------------------------------------------
    def set_progress(self, fraction: float) -> float:
        """The learning rate for a run `fraction` of the way through its frames
        (algo.lr_schedule); -> that rate. Set before every update, so a resumed run continues
        the schedule from its frame count."""
        lr = float(self.cfg.lr) * LR_SCHEDULES[self.cfg.lr_schedule](fraction)
        for group in self.optimizer.param_groups:
            group["lr"] = lr
        return lr

    def update(self, data: TensorDict) -> dict:
        data = data.to(self.device)
        if self.normalizer.count > 0:
            # PPO sees rewards times algo.reward_scale (value targets of order 1).
            data.set(("next", "reward"), data.get(("next", "reward")) * self.cfg.reward_scale)
            stats = self._ppo_update(data)
        else:
            # A fresh run's first batch only seeds the normalizer (no loss rows): it was
            # collected on raw observations (forces in newtons), and one Adam step on
            # those moved the policy by an approximate KL of ~200, unlike any later update.
            stats = {}
        self._update_normalizers(data)        # after the update (ActorCritic)
        return stats

    def _ppo_update(self, data: TensorDict) -> dict:
        algo, loss_fn, optim = self.cfg, self.loss_fn, self.optimizer
        # The gradient-norm limit applies to each network on its own: a joint clip would let
        # the critic's large early gradients shrink the actor's step to nothing.
        groups = [list(self.actor.parameters()), list(self.critic.parameters())]
        n = data.numel()
        mb = min(int(algo.minibatch_size), n)
        logs, epochs_done, steps, stopped_early = [], 0, 0, False
        for epoch in range(int(algo.epochs)):
            if epoch == 0 or algo.recompute_advantage:
                with torch.no_grad():
                    self.gae(data)
                # Once GAE has run, the loss reads only root entries: the minibatches leave
                # the next-step entries out of the shuffle.
                flat = data.reshape(-1).exclude("next", "collector")
            # One minibatch of the whole batch: the loss is a mean, shuffling changes nothing.
            perm = torch.randperm(n) if mb < n else None
            kls = []
            for i in range(0, n - mb + 1, mb):
                batch = flat if perm is None else flat[perm[i:i + mb]]
                out = loss_fn(batch)
                kl = out["kl_approx"].item()            # k1: mean(log pi_old - log pi)
                # k3 = mean(r - 1 - log r), r = pi / pi_old (SB3's estimate, >= 0: the clamp
                # takes float32 rounding near 0): from the loss's own mean ratio and k1, no
                # second forward pass.
                kl3 = max(0.0, out["mean_ratio"].item() - 1.0 + kl)
                if algo.kl_stop == "minibatch" and kl3 > SB3_KL_FACTOR * algo.target_kl:
                    stopped_early = True                # this minibatch is not stepped on
                    break
                loss = out["loss_objective"] + out["loss_critic"] + out.get("loss_entropy", 0.0)
                optim.zero_grad()
                loss.backward()
                gn = max(float(torch.nn.utils.clip_grad_norm_(g, algo.max_grad_norm)) for g in groups)
                # Never step on a non-finite loss or gradient: the networks stay as they were.
                for what, value in (("loss", loss.detach().item()), ("gradient norm", gn)):
                    if not math.isfinite(value):
                        raise TrainingDiverged(f"PPO update: non-finite {what} ({value}) in "
                                               f"epoch {epoch + 1}; the update was not applied")
                optim.step()
                steps += 1
                kls.append(kl)
                logs.append({"loss/objective": out["loss_objective"].item(),
                             "loss/critic": out["loss_critic"].item(),
                             "loss/approx_kl": kl, "loss/approx_kl_k3": kl3,
                             "loss/clip_fraction": out.get("clip_fraction", torch.tensor(float("nan"))).item(),
                             "loss/entropy": out.get("entropy", torch.tensor(float("nan"))).item(),
                             "loss/grad_norm": float(gn)})
            if stopped_early:
                break
            epochs_done += 1
            finite = [k for k in kls if math.isfinite(k)]
            if algo.kl_stop == "epoch" and finite and np.mean(finite) > algo.target_kl:
                stopped_early = True
                break
        with torch.no_grad():
            v, ret = data["state_value"].reshape(-1), data["value_target"].reshape(-1)
            ev = 1.0 - torch.var(ret - v) / torch.var(ret).clamp(min=1e-8)
        stats = {}
        for k in (logs[0] if logs else ()):
            vals = [l[k] for l in logs if math.isfinite(l[k])]
            stats[k] = float(np.mean(vals)) if vals else None
        stats.update({"loss/explained_variance": float(ev), "loss/epochs": epochs_done,
                      "loss/gradient_steps": steps,
                      "loss/kl_early_stop": stopped_early,
                      "action_std": float(data["scale"].mean()) if "scale" in data.keys() else None})
        return stats
