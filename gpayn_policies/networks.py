"""Networks of the SAC core: an MLP, the squashed-Gaussian actor, a BC actor (IBRL) and a vectorised critic ensemble
(two members by default; RLPD's ten). No training logic.

Sizes and initialisation follow the reference (SB3 SAC ``MlpPolicy`` with ``net_arch=[1024, 1024]``): ReLU MLPs,
PyTorch's default ``nn.Linear`` init U(-1/sqrt(fan_in), 1/sqrt(fan_in)) for weights and biases, a state-dependent
log-std head clamped to [log_std_min, log_std_max], and ``n_critics`` independent Q-MLPs on concat(obs, action).

Actions live in the scaled box [-1, 1]^A; mapping to environment units is the caller's job.

``matmul_dtype=torch.bfloat16`` (``SACConfig.matmul_precision="bf16"``) runs the large layers (both sides at least
``LOW_PRECISION_MIN_WIDTH`` wide: the hidden-to-hidden layers, and the input layer when the observation is wide) as
bf16 matmuls with fp32 accumulation, on bf16 activations; the small input layers and every output head (Q-values,
mu, log_std) stay fp32. Parameters, gradients and optimizer state stay fp32 ("master weights"): each forward casts the
weights it uses, and autograd casts their gradients back. On CPUs with AMX-BF16 this is ~4x faster per matmul.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor, nn

_LOG_2 = math.log(2.0)
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)
ATANH_CLIP = 1.0 - 1e-3
"""Given (e.g. demo) actions are clipped to +-ATANH_CLIP before atanh when their log-prob is needed. Scripted
actions are often exactly +-1, where a squashed Gaussian has zero density: at 1 - 1e-6 each saturated dimension
would add ~-13 nats of tanh correction plus a huge Gaussian term and dominate AWAC's weighted likelihood; at 1 - 1e-3
(atanh = 3.8, within the policy's reach) the density and its gradient stay sane."""


MATMUL_DTYPES = {"fp32": torch.float32, "bf16": torch.bfloat16}
"""``SACConfig.matmul_precision`` -> the ``matmul_dtype`` of the networks."""


def native_bf16(device: torch.device | str) -> bool:
    """Whether ``device`` multiplies bf16 in hardware: AMX or AVX512-BF16 CPUs, CUDA GPUs of compute capability 8+.
    Elsewhere bf16 matmuls are emulated: 3x slower than fp32 at 256x256 on an AVX512 Xeon without BF16."""
    device = torch.device(device)
    if device.type == "cuda":
        return torch.cuda.is_available() and torch.cuda.is_bf16_supported(including_emulation=False)
    if device.type == "cpu":
        return bool(torch.cpu._is_amx_tile_supported() or torch.cpu._is_avx512_bf16_supported())
    return False


def resolve_precision(precision: str, device: torch.device | str) -> str:
    """``"auto"`` -> ``"bf16"`` where ``device`` has native bf16, else ``"fp32"``; other values unchanged."""
    if precision != "auto":
        return precision
    return "bf16" if native_bf16(device) else "fp32"
LOW_PRECISION_MIN_WIDTH = 64
"""With a low-precision ``matmul_dtype``, a layer runs in it only when both its fan-in and fan-out reach this."""


def _layer_dtype(fan_in: int, fan_out: int, matmul_dtype: torch.dtype) -> torch.dtype:
    """The compute dtype of a ``fan_in -> fan_out`` layer: ``matmul_dtype`` for large layers, else fp32."""
    return matmul_dtype if min(fan_in, fan_out) >= LOW_PRECISION_MIN_WIDTH else torch.float32


def init_fan_in_uniform_(tensor: Tensor, fan_in: int, generator: torch.Generator | None = None) -> Tensor:
    """In-place U(-1/sqrt(fan_in), 1/sqrt(fan_in)): ``nn.Linear``'s default init for weight and bias."""
    bound = 1.0 / math.sqrt(fan_in)
    with torch.no_grad():
        return tensor.uniform_(-bound, bound, generator=generator)


class MLP(nn.Sequential):
    """Linear -> ReLU -> ... -> Linear. ``out_dim=None`` ends with the last hidden ReLU (a feature trunk)."""

    def __init__(
        self,
        in_dim: int,
        hidden_sizes: Sequence[int],
        out_dim: int | None = None,
        generator: torch.Generator | None = None,
        matmul_dtype: torch.dtype = torch.float32,
    ) -> None:
        layers: list[nn.Module] = []
        sizes = [in_dim, *hidden_sizes]
        for fan_in, fan_out in zip(sizes[:-1], sizes[1:], strict=True):
            layers += [nn.Linear(fan_in, fan_out), nn.ReLU()]
        if out_dim is not None:
            layers.append(nn.Linear(sizes[-1], out_dim))
        super().__init__(*layers)
        self.out_features = sizes[-1] if out_dim is None else out_dim
        for layer in self:
            if isinstance(layer, nn.Linear):
                init_fan_in_uniform_(layer.weight, layer.in_features, generator)
                init_fan_in_uniform_(layer.bias, layer.in_features, generator)
        self.layer_dtypes = [_layer_dtype(m.in_features, m.out_features, matmul_dtype)
                             for m in self if isinstance(m, nn.Linear)]
        self.mixed_precision = any(dt != torch.float32 for dt in self.layer_dtypes)

    def forward(self, x: Tensor, dropout: float = 0.0, generator: torch.Generator | None = None) -> Tensor:
        """The plain ``nn.Sequential`` forward, or (mixed precision) each Linear in its layer's dtype; the output is
        in the last layer's dtype (a bf16 trunk feeds its head, which casts back). ``dropout`` > 0 zeroes each
        hidden unit with that probability (masks drawn from ``generator``) and scales the rest by 1 / (1 - p)."""
        if not self.mixed_precision and not dropout:
            return super().forward(x)
        dtypes = iter(self.layer_dtypes)
        for layer in self:
            if isinstance(layer, nn.Linear):
                dt = next(dtypes)
                x = F.linear(x.to(dt), layer.weight.to(dt), layer.bias.to(dt)) if self.mixed_precision else layer(x)
            else:
                x = layer(x)
                if dropout:
                    keep = torch.rand(x.shape, generator=generator, device=x.device) >= dropout
                    x = x * keep.to(x.dtype) / (1.0 - dropout)
        return x


def acting_copy(module: nn.Module) -> nn.Module:
    """A frozen copy of ``module`` whose layers all compute in fp32: the loop acts on one observation per env, where
    casting the weights to bf16 on every call costs more than the narrower matmul saves (0.12 vs 0.056 ms per act)."""
    out = copy.deepcopy(module).requires_grad_(False)
    for m in out.modules():
        if isinstance(m, MLP):
            m.layer_dtypes = [torch.float32] * len(m.layer_dtypes)
            m.mixed_precision = False
        elif isinstance(m, TwinCritic):  # a critic inside an acting policy (IBRL scores its proposals)
            m.in_dtype = torch.float32
            m.layer_dtypes = [torch.float32] * len(m.layer_dtypes)
    return out


class PolicySample(NamedTuple):
    """A reparameterised action in [-1, 1]^A and its log-density log pi(action | obs) of shape (B,)."""

    action: Tensor
    log_prob: Tensor


def _tanh_log_det(pre_tanh: Tensor) -> Tensor:
    """sum_i log(1 - tanh(u_i)^2), written stably as 2 * (log 2 - u - softplus(-2u))."""
    return (2.0 * (_LOG_2 - pre_tanh - F.softplus(-2.0 * pre_tanh))).sum(-1)


def squashed_sample(mu: Tensor, log_std: Tensor, eps: Tensor) -> PolicySample:
    """The sample tanh(mu + exp(log_std) * eps) of standard-normal noise ``eps`` (B, A), with its log-density."""
    pre_tanh = mu + log_std.exp() * eps
    gaussian = (-0.5 * eps.square() - log_std - _LOG_SQRT_2PI).sum(-1)
    return PolicySample(torch.tanh(pre_tanh), gaussian - _tanh_log_det(pre_tanh))


class SquashedGaussianActor(nn.Module):
    """pi(a|s): a = tanh(u), u ~ N(mu(s), exp(log_std(s))^2); the deterministic action is tanh(mu(s)).

    log pi(a|s) = sum_i log N(u_i; mu_i, sigma_i) - sum_i log(1 - tanh(u_i)^2), computed with the exact stable form of
    the tanh correction (SB3 adds 1e-6 inside the log instead; the two agree away from |a| = 1).

    AWAC reuses this actor. That deviates from the reference's d3rlpy 1.1.1 AWAC, whose policy is a *non-squashed*
    Gaussian N(tanh(mu(s)), sigma) with a state-independent log-sigma in [-6, 0]; sharing one actor keeps one
    ``act``/checkpoint path for all four methods, and ``log_prob`` evaluates buffer actions through atanh.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        hidden_sizes: Sequence[int],
        log_std_min: float = -20.0,
        log_std_max: float = 2.0,
        generator: torch.Generator | None = None,
        matmul_dtype: torch.dtype = torch.float32,
    ) -> None:
        super().__init__()
        self.action_dim = action_dim
        self.log_std_min = log_std_min
        self.log_std_max = log_std_max
        self.trunk = MLP(obs_dim, hidden_sizes, generator=generator, matmul_dtype=matmul_dtype)
        self.head = nn.Linear(self.trunk.out_features, 2 * action_dim)  # [mu | log_std]
        init_fan_in_uniform_(self.head.weight, self.head.in_features, generator)
        init_fan_in_uniform_(self.head.bias, self.head.in_features, generator)

    def forward(self, obs: Tensor) -> tuple[Tensor, Tensor]:
        """(mu, log_std) of the pre-tanh Gaussian, each (B, A); log_std hard-clamped like SB3."""
        mu, log_std = self.head(self.trunk(obs).float()).chunk(2, dim=-1)
        return mu, log_std.clamp(self.log_std_min, self.log_std_max)

    def sample(self, obs: Tensor, generator: torch.Generator | None = None) -> PolicySample:
        """Reparameterised sample a = tanh(mu + sigma * eps) with its log-prob (gradients flow through both)."""
        mu, log_std = self(obs)
        eps = torch.randn(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
        return squashed_sample(mu, log_std, eps)

    def log_prob(self, obs: Tensor, action: Tensor) -> Tensor:
        """log pi(action | obs) of given actions in [-1, 1] (clipped to +-ATANH_CLIP first), shape (B,)."""
        mu, log_std = self(obs)
        pre_tanh = torch.atanh(action.clamp(-ATANH_CLIP, ATANH_CLIP))
        z = (pre_tanh - mu) * torch.exp(-log_std)
        gaussian = (-0.5 * z.square() - log_std - _LOG_SQRT_2PI).sum(-1)
        return gaussian - _tanh_log_det(pre_tanh)

    def deterministic(self, obs: Tensor) -> Tensor:
        """The evaluation action tanh(mu(obs))."""
        mu, _ = self(obs)
        return torch.tanh(mu)

    def act(self, obs: Tensor, deterministic: bool, generator: torch.Generator | None) -> Tensor:
        """Actions for obs (B, D) without log-probs: tanh(mu) if ``deterministic``, else tanh(mu + sigma * eps) with
        the noise ``sample`` would draw from ``generator``. Every acting policy has this method (``SACAgent.act``)."""
        mu, log_std = self(obs)
        if deterministic:
            return torch.tanh(mu)
        eps = torch.randn(mu.shape, generator=generator, device=mu.device, dtype=mu.dtype)
        return torch.tanh(mu + log_std.exp() * eps)


class BCActor(nn.Module):
    """A deterministic policy a = tanh(MLP(obs)) for behaviour cloning (IBRL's imitation actor, ``methods/ibrl.py``).

    As IBRL's state-based BC policy: ReLU hidden layers, dropout after each while it trains, a tanh output in the
    scaled action box. ``forward(obs)`` is the dropout-free action that acting and TD targets use.
    """

    def __init__(self, obs_dim: int, action_dim: int, hidden_sizes: Sequence[int], dropout: float = 0.0,
                 generator: torch.Generator | None = None, matmul_dtype: torch.dtype = torch.float32) -> None:
        super().__init__()
        self.action_dim = action_dim
        self.dropout = dropout
        self.trunk = MLP(obs_dim, hidden_sizes, action_dim, generator=generator, matmul_dtype=matmul_dtype)

    def forward(self, obs: Tensor, generator: torch.Generator | None = None) -> Tensor:
        """tanh(MLP(obs)), (B, A); with ``generator`` (training) hidden units drop out with masks drawn from it."""
        if generator is None:
            return torch.tanh(self.trunk(obs).float())
        return torch.tanh(self.trunk(obs, self.dropout, generator).float())

    def act(self, obs: Tensor, deterministic: bool, generator: torch.Generator | None) -> Tensor:
        """The BC action (deterministic either way)."""
        return self(obs)


class TwinCritic(nn.Module):
    """``n_critics`` Q-MLPs on concat(obs, action), evaluated together with batched matmuls.

    Each member i is the usual ``Linear(obs+act, h1) -> ReLU -> ... -> Linear(h_last, 1)`` (member 0 is ``qf1``,
    member 1 ``qf2``); the weights of all members are stacked on a leading axis so one ``baddbmm`` runs a layer for
    every member. The first layer is split into an observation part and an action part. That is the same function,
    and it lets the actor loss back-propagate into the (small) action part only (``detach_params=True``) instead of
    through the whole (obs + action)-wide first layer. Any ``n_critics`` works the same way (RLPD's ensemble of 10:
    one ``baddbmm`` of 10 members per layer, no Python loop); ``members`` evaluates a subset only (a random subset's
    TD target runs 2 of 10 members, not 10).
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        hidden_sizes: Sequence[int],
        n_critics: int = 2,
        generator: torch.Generator | None = None,
        matmul_dtype: torch.dtype = torch.float32,
        layer_norm: bool = False,
    ) -> None:
        super().__init__()
        sizes = [*hidden_sizes, 1]
        fan_in = obs_dim + action_dim
        self.n_critics = n_critics
        # the first layer's dtype follows its (large) observation part; the action part joins it in that dtype
        self.in_dtype = _layer_dtype(obs_dim, sizes[0], matmul_dtype)
        self.layer_dtypes = [_layer_dtype(i, o, matmul_dtype) for i, o in zip(sizes[:-1], sizes[1:], strict=True)]
        self.in_obs = nn.Parameter(torch.empty(n_critics, obs_dim, sizes[0]))
        self.in_action = nn.Parameter(torch.empty(n_critics, action_dim, sizes[0]))
        self.in_bias = nn.Parameter(torch.empty(n_critics, 1, sizes[0]))
        for p in (self.in_obs, self.in_action, self.in_bias):
            init_fan_in_uniform_(p, fan_in, generator)
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for layer_in, layer_out in zip(sizes[:-1], sizes[1:], strict=True):
            w = nn.Parameter(torch.empty(n_critics, layer_in, layer_out))
            b = nn.Parameter(torch.empty(n_critics, 1, layer_out))
            init_fan_in_uniform_(w, layer_in, generator)
            init_fan_in_uniform_(b, layer_in, generator)
            self.weights.append(w)
            self.biases.append(b)
        self.layer_norm = layer_norm
        if layer_norm:  # per member affine parameters of each hidden layer's LayerNorm
            self.norm_scales = nn.ParameterList(nn.Parameter(torch.ones(n_critics, 1, h)) for h in hidden_sizes)
            self.norm_shifts = nn.ParameterList(nn.Parameter(torch.zeros(n_critics, 1, h)) for h in hidden_sizes)

    def forward(self, obs: Tensor, action: Tensor, *, detach_params: bool = False,
                members: Tensor | None = None) -> Tensor:
        """Q-values of every member, shape (n_critics, *action.shape[:-1]), or of the ``members`` (M,) given.

        ``obs`` is (B, D); ``action`` is (B, A) or (K, B, A) for K action sets scored on the same observations (the
        observation part of the first layer is computed once). ``detach_params=True`` treats the critic as a fixed
        function: gradients reach ``action`` but no critic parameter. ``members`` (member indices) runs only those
        members, in that order: row j of the result is member ``members[j]``.
        """
        return self.q_from_features(self.obs_features(obs, detach_params=detach_params, members=members), action,
                                    detach_params=detach_params, members=members)

    @staticmethod
    def _param(p: Tensor, detach: bool, members: Tensor | None) -> Tensor:
        if members is not None:
            p = p.index_select(0, members)
        return p.detach() if detach else p

    def obs_features(self, obs: Tensor, *, detach_params: bool = False, members: Tensor | None = None) -> Tensor:
        """Observation part of the first layer plus its bias, (n_critics or M, B, H1); the expensive, action-free
        part."""
        weight = self._param(self.in_obs, detach_params, members)
        bias = self._param(self.in_bias, detach_params, members)
        dt = self.in_dtype
        return torch.baddbmm(bias.to(dt), obs.to(dt).expand(weight.shape[0], *obs.shape), weight.to(dt))

    def q_from_features(self, obs_features: Tensor, action: Tensor, *, detach_params: bool = False,
                        members: Tensor | None = None) -> Tensor:
        """Finish ``forward`` from ``obs_features`` (of the same ``members``) for actions (B, A) or (K, B, A)."""
        n, batch, width = obs_features.shape
        lead = action.shape[:-1]
        n_sets = action.numel() // (batch * action.shape[-1])

        def param(p: Tensor) -> Tensor:
            return self._param(p, detach_params, members)

        h = obs_features
        if n_sets > 1:
            h = h.unsqueeze(1).expand(n, n_sets, batch, width).reshape(n, n_sets * batch, width)
        dt = h.dtype
        flat_action = action.reshape(1, n_sets * batch, action.shape[-1]).expand(n, -1, -1)
        h = torch.baddbmm(h, flat_action.to(dt), param(self.in_action).to(dt))
        for i, (w, b, dt) in enumerate(zip(self.weights, self.biases, self.layer_dtypes, strict=True)):
            if self.layer_norm:
                normed = F.layer_norm(h, h.shape[-1:])
                h = torch.addcmul(param(self.norm_shifts[i]).to(normed.dtype), normed,
                                  param(self.norm_scales[i]).to(normed.dtype))
            # relu in place: baddbmm's backward does not need its output
            h = torch.baddbmm(param(b).to(dt), h.relu_().to(dt), param(w).to(dt))
        return h.view(n, *lead)
