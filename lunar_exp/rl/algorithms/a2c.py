"""A2C, synchronous advantage actor-critic (Mnih et al. 2016), from TorchRL parts (GAE,
A2CLoss): one gradient step per collected batch on the policy gradient with GAE advantages
plus the critic's value loss; no ratio clipping, no epochs, no KL stop. The second algorithm
of the registry: the same networks and normalizer as PPO (lunar_exp.rl.models), so
checkpoints, evaluation and export treat it alike."""
from __future__ import annotations

import math

import torch
from tensordict import TensorDict
from torchrl.objectives import A2CLoss
from torchrl.objectives.value import GAE

from lunar_exp.rl.algorithms.base import ActorCritic, TrainingDiverged, check_actor_critic
from lunar_exp.sim.names import N_JOINTS


class A2C(ActorCritic):
    name = "a2c"

    @staticmethod
    def check_config(cfg) -> None:
        check_actor_critic(cfg)

    def __init__(self, algo_cfg, obs_size: int, device, action_size: int = N_JOINTS):
        self._build(algo_cfg, obs_size, action_size, device)
        a = algo_cfg
        self.loss_fn = A2CLoss(self.actor, self.critic, entropy_bonus=a.entropy_coef > 0,
                               entropy_coeff=a.entropy_coef, critic_coeff=a.value_coef,
                               loss_critic_type="l2")
        self.gae = GAE(gamma=a.gamma, lmbda=a.gae_lambda, value_network=self.critic,
                       average_gae=True)     # normalized advantages: the step size is lr's alone
        self.optimizer = torch.optim.Adam(self.loss_fn.parameters(), lr=a.lr)

    def set_progress(self, fraction: float) -> float:
        return float(self.cfg.lr)                     # constant

    def update(self, data: TensorDict) -> dict:
        data = data.to(self.device)
        stats = {}
        if self.normalizer.count > 0:       # the first batch only seeds the normalizer (as PPO)
            data.set(("next", "reward"), data.get(("next", "reward")) * self.cfg.reward_scale)
            with torch.no_grad():
                self.gae(data)
            out = self.loss_fn(data.reshape(-1).exclude("next", "collector"))
            loss = out["loss_objective"] + out["loss_critic"] + out.get("loss_entropy", 0.0)
            self.optimizer.zero_grad()
            loss.backward()
            gn = max(float(torch.nn.utils.clip_grad_norm_(list(m.parameters()), self.cfg.max_grad_norm))
                     for m in (self.actor, self.critic))
            for what, value in (("loss", loss.detach().item()), ("gradient norm", gn)):
                if not math.isfinite(value):
                    raise TrainingDiverged(f"A2C update: non-finite {what} ({value}); the update "
                                           "was not applied")
            self.optimizer.step()
            stats = {"loss/objective": out["loss_objective"].item(),
                     "loss/critic": out["loss_critic"].item(), "loss/grad_norm": gn}
        self._update_normalizers(data)
        return stats
