"""Actor and critic. Both read the env's flat "observation" and share one running normalizer,
so the normalizer's statistics live in the modules' state dicts (checkpoints, export)."""
from __future__ import annotations

import math

import torch
from tensordict.nn import (AddStateIndependentNormalScale, InteractionType, TensorDictModule,
                           TensorDictSequential)
from tensordict.nn.probabilistic import interaction_type
from torch import nn
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator

from lunar_exp.sim.names import N_JOINTS
from lunar_exp.task import observations as O

OBS_KEY = "observation"
ACTIVATIONS = {"elu": nn.ELU, "tanh": nn.Tanh, "relu": nn.ReLU}


def obs_size(spec=None) -> int:
    """Policy input size, from an env's observation spec when given."""
    return O.SIZE if spec is None else spec[OBS_KEY].shape[-1]


class ObsNormalizer(nn.Module):
    """Running mean/variance (parallel Welford) of the concatenated observation.

    Updated explicitly by the trainer from each collected batch, frozen otherwise, so a PPO
    update sees one fixed normalization and evaluation never changes it."""

    def __init__(self, size: int, clip: float = 10.0, eps: float = 1e-6):
        super().__init__()
        self.register_buffer("count", torch.zeros((), dtype=torch.float64))
        self.register_buffer("mean", torch.zeros(size, dtype=torch.float64))
        self.register_buffer("m2", torch.zeros(size, dtype=torch.float64))
        self.clip, self.eps = clip, eps
        # (mean, std) in the input's dtype, or None before any data: the policy runs on every
        # control step, and deriving them from the float64 buffers is half of its small ops.
        # Dropped whenever the buffers change (update, load_state_dict, .to()).
        self._cache: dict = {}

    def _load_from_state_dict(self, *args, **kwargs):
        self._cache.clear()
        super()._load_from_state_dict(*args, **kwargs)

    def _apply(self, fn, *args, **kwargs):
        self._cache.clear()
        return super()._apply(fn, *args, **kwargs)

    @torch.no_grad()
    def update(self, x: torch.Tensor):
        x = x.reshape(-1, x.shape[-1]).double()
        n, mean, var = x.shape[0], x.mean(0), x.var(0, unbiased=False)
        tot = self.count + n
        delta = mean - self.mean
        self.mean += delta * n / tot
        self.m2 += var * n + delta**2 * self.count * n / tot
        self.count.copy_(tot)
        self._cache.clear()

    @property
    def std(self) -> torch.Tensor:
        var = self.m2 / self.count.clamp(min=1.0)
        return torch.sqrt(var + self.eps)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        stats = self._cache.get(x.dtype, False)
        if stats is False:
            stats = self._cache[x.dtype] = (self.mean.to(x.dtype), self.std.to(x.dtype)) \
                if self.count > 0 else None
        if stats is None:
            return x
        return ((x - stats[0]) / stats[1]).clamp(-self.clip, self.clip)


class ObsEncoder(nn.Module):
    """The flat observation -> its normalized vector."""

    def __init__(self, normalizer: ObsNormalizer):
        super().__init__()
        self.normalizer = normalizer

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.normalizer(obs)


class CriticEncoder(nn.Module):
    """algo.critic_inputs=privileged: the normalized observation and, beside it, the normalized
    critic state (task/landing.CRITIC_STATE: the task's state and the episode's parameters)."""

    def __init__(self, normalizer: ObsNormalizer, privileged: ObsNormalizer):
        super().__init__()
        self.normalizer, self.privileged = normalizer, privileged

    def forward(self, obs: torch.Tensor, critic_state: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.normalizer(obs), self.privileged(critic_state)], -1)


CRITIC_INPUTS = ("observation", "privileged")


class Linear(nn.Linear):
    """nn.Linear that may compute in a lower precision, `compute_dtype` (set by
    `set_matmul_dtype` from algo.matmul_dtype): input, weight and bias are rounded to it, the
    matmul kernel accumulates in float32 and rounds its output to it, and autograd runs the
    backward's matmuls in it and hands float32 gradients to the float32 weights (the usual
    mixed precision of GPU training). The same computation serves collection, the update and
    evaluation, so the log-probabilities a batch was collected with are the ones the update's
    first epoch recomputes. Without compute_dtype it is nn.Linear, taking any float input."""

    compute_dtype: torch.dtype | None = None

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        dt = self.compute_dtype
        if dt is None:
            return nn.functional.linear(x.to(self.weight.dtype), self.weight, self.bias)
        if torch.is_grad_enabled() or torch.jit.is_tracing():   # a trace keeps the casts
            weight, bias = self.weight.to(dt), None if self.bias is None else self.bias.to(dt)
        else:
            weight, bias = self._rounded(dt)
        return nn.functional.linear(x.to(dt), weight, bias)

    def _rounded(self, dt):
        """The parameters in dt, reused while they are unchanged: collection calls the policy
        on every control step with the same weights (an in-place update, e.g. the optimizer's
        step or load_state_dict, bumps a tensor's version)."""
        params = (self.weight,) if self.bias is None else (self.weight, self.bias)
        key = (dt, *((p.data_ptr(), p._version) for p in params))
        cached = self.__dict__.get("_rounded_cache")
        if cached is None or cached[0] != key:
            low = [p.detach().to(dt) for p in params]
            cached = self.__dict__["_rounded_cache"] = (key, low[0], low[1] if len(low) > 1 else None)
        return cached[1], cached[2]


def set_matmul_dtype(module: nn.Module, dtype: torch.dtype | None) -> None:
    """Every MLP inside `module` computes its hidden layers in `dtype` (None: float32). The
    output layers stay float32: they are small, and the action mean and value come out in
    full precision."""
    for net in module.modules():
        if isinstance(net, MLP):
            layers = [m for m in net.modules() if isinstance(m, Linear)]
            for i, m in enumerate(layers):
                m.compute_dtype = dtype if i < len(layers) - 1 else None


def resolve_matmul_dtype(name: str, device) -> torch.dtype | None:
    """algo.matmul_dtype -> the hidden layers' compute dtype (None: float32). auto: bfloat16
    on a CPU that has it natively (emulated it would be slower), float32 otherwise (CUDA, as
    the paper)."""
    device = torch.device(device)
    if name == "auto":
        name = "bfloat16" if device.type == "cpu" and native_bf16() else "float32"
    return None if name == "float32" else getattr(torch, name)


def native_bf16() -> bool:
    """The CPU multiplies bfloat16 natively (oneDNN's check: AVX512-BF16 or AMX)."""
    try:
        return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())
    except (AttributeError, RuntimeError):
        return False


def build_actor_critic(algo_cfg, n_obs: int, n_act: int = N_JOINTS, device="cpu"):
    """-> (actor, critic, normalizer) on `device`. The actor is a bounded TanhNormal policy
    whose mode at initialization is ~0: the untrained policy is the nominal posture. The
    critic reads the observation, or with algo.critic_inputs=privileged also the env's
    "critic_state" (its own normalizer: `critic.privileged_normalizer`). The hidden layers
    compute in algo.matmul_dtype."""
    norm = ObsNormalizer(n_obs)
    act = ACTIVATIONS[algo_cfg.activation]
    encode = TensorDictModule(ObsEncoder(norm), in_keys=[OBS_KEY], out_keys=["obs_vec"])
    mean_net = MLP(in_features=n_obs, out_features=n_act, num_cells=list(algo_cfg.hidden),
                   activation_class=act, layer_class=Linear)
    with torch.no_grad():  # near-zero residual at start
        mean_net[-1].weight.mul_(0.01)
        mean_net[-1].bias.zero_()
    # TanhNormal's scale is pre-tanh; for a mean near 0 it is the action std.
    init = math.log(algo_cfg.init_std)  # the scale module maps exp(param)
    loc_scale = TensorDictModule(
        nn.Sequential(mean_net, AddStateIndependentNormalScale(n_act, init_value=init)),
        in_keys=["obs_vec"], out_keys=["loc", "scale"])
    actor = ProbabilisticActor(
        TensorDictSequential(encode, loc_scale), in_keys=["loc", "scale"], out_keys=["action"],
        distribution_class=TanhNormal, distribution_kwargs={"low": -1.0, "high": 1.0},
        return_log_prob=True)
    inputs = algo_cfg.critic_inputs
    if inputs not in CRITIC_INPUTS:
        raise ValueError(f"algo.critic_inputs={inputs!r}: allowed {list(CRITIC_INPUTS)}")
    privileged, critic_encode, critic_key, n_critic = None, encode, "obs_vec", n_obs
    if inputs == "privileged":
        from lunar_exp.task.landing import CRITIC_STATE

        privileged = ObsNormalizer(len(CRITIC_STATE))
        critic_key, n_critic = "critic_vec", n_obs + len(CRITIC_STATE)
        critic_encode = TensorDictModule(CriticEncoder(norm, privileged),
                                         in_keys=[OBS_KEY, "critic_state"], out_keys=[critic_key])
    value_net = MLP(in_features=n_critic, out_features=1, num_cells=list(algo_cfg.hidden),
                    activation_class=act, layer_class=Linear)
    critic = TensorDictSequential(critic_encode, ValueOperator(value_net, in_keys=[critic_key]))
    critic.privileged_normalizer = privileged
    actor, critic = actor.to(device), critic.to(device)
    dtype = resolve_matmul_dtype(algo_cfg.matmul_dtype, device)
    set_matmul_dtype(actor, dtype)
    set_matmul_dtype(critic, dtype)
    return actor, critic, norm


class _SampleHead(nn.Module):
    """The actor's forward in one module: observations -> loc, scale, action, log-prob.

    Same parameters (shared, not copied) and the same TanhNormal on [-1, 1] as the
    ProbabilisticActor, written out: torchrl's distribution object and the module chain's
    TensorDict plumbing cost ~0.7 ms of the ~1 ms actor call at 16 envs."""

    _HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)

    def __init__(self, actor: ProbabilisticActor):
        super().__init__()
        seq, prob = actor.module[0], actor.module[1]
        kw = dict(prob.distribution_kwargs)
        if prob.distribution_class is not TanhNormal or kw.get("tanh_loc", False) or \
                (kw.get("low", -1.0), kw.get("high", 1.0)) != (-1.0, 1.0):
            raise ValueError("sampling policy: the actor must be a TanhNormal on [-1, 1]")
        self.encode, self.loc_scale = seq[0].module, seq[1].module
        self.default = prob.default_interaction_type

    def forward(self, obs: torch.Tensor):
        loc, scale = self.loc_scale(self.encode(obs))
        mode = interaction_type() or self.default
        # Pre-tanh sample x = loc + scale z; log N(x; loc, scale) = -z^2/2 - log(scale) - log(2 pi)/2.
        if mode is InteractionType.RANDOM:
            z = torch.randn_like(loc)
            x = loc + scale * z
            log_normal = -0.5 * z * z - scale.log() - self._HALF_LOG_2PI
        elif mode is InteractionType.DETERMINISTIC:
            x = loc                                        # TanhNormal's deterministic sample
            log_normal = (-scale.log() - self._HALF_LOG_2PI).expand_as(loc)
        else:
            raise NotImplementedError(f"sampling policy: interaction type {mode} is not supported")
        # minus log|d tanh/dx|, with log(1 - tanh^2 x) = 2 (log 2 - x - softplus(-2x))
        log_jac = 2.0 * (math.log(2.0) - x - nn.functional.softplus(-2.0 * x))
        return loc, scale, torch.tanh(x), (log_normal - log_jac).sum(-1)


def sampling_policy(actor: ProbabilisticActor) -> TensorDictModule:
    """The actor as one TensorDictModule for collection: writes the keys the actor writes
    (loc, scale, action and its log-prob), which is what ClipPPOLoss reads back."""
    log_prob_key = actor.module[1].log_prob_key
    return TensorDictModule(_SampleHead(actor), in_keys=[OBS_KEY],
                            out_keys=["loc", "scale", "action", log_prob_key])
