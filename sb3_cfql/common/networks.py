"""MLP building blocks shaped like the FQL reference networks.

Reference MLP: ``Dense -> GELU(tanh approx.) [-> LayerNorm]`` for every hidden layer, last layer linear,
Xavier-uniform ("fan_avg", uniform) weights and zero biases. Flax's LayerNorm uses ``eps=1e-6``.

Ensembles (the critic) are one batched tensor op: the weights of the K members are stacked as
``(K, in, out)`` and applied with one batched matmul, never a Python loop over K modules.
"""

from __future__ import annotations

import math
from typing import List, Sequence

import torch as th
import torch.nn.functional as F
from torch import nn

LAYER_NORM_EPS = 1e-6


_TWO_SQRT_2_OVER_PI = 2.0 * math.sqrt(2.0 / math.pi)


class TanhGELU(nn.GELU):
    """GELU, tanh approximation (Flax's default ``nn.gelu``), ``0.5 x (1 + tanh(sqrt(2/pi) (x + 0.044715 x^3)))``.

    Eager: ``F.gelu(x, approximate="tanh")``. Under ``torch.compile``: the same function written as
    ``x * sigmoid(2 sqrt(2/pi) (x + 0.044715 x^3))`` (since ``(1 + tanh(u)) / 2 = sigmoid(2u)``), which
    inductor fuses into cheaper CPU loops than its vectorised ``tanh`` (a compiled 3 x 256 FQL update:
    +27% updates/s in paired windows). Both agree to float32 rounding (max abs difference ~5e-7).
    """

    def __init__(self) -> None:
        super().__init__(approximate="tanh")

    def forward(self, x: th.Tensor) -> th.Tensor:
        if th.compiler.is_compiling():
            return x * th.sigmoid(_TWO_SQRT_2_OVER_PI * (x + 0.044715 * (x * x * x)))
        return F.gelu(x, approximate="tanh")


def gelu_tanh() -> nn.Module:
    return TanhGELU()


class Linear(nn.Linear):
    """``nn.Linear``; under ``torch.compile`` the bias add is left out of the GEMM so that inductor fuses it
    into the next elementwise kernel (``addmm`` first copies the broadcast bias into its output)."""

    def forward(self, x: th.Tensor) -> th.Tensor:
        if th.compiler.is_compiling() and self.bias is not None:
            return th.matmul(x, self.weight.t()) + self.bias
        return F.linear(x, self.weight, self.bias)


class MLP(nn.Module):
    """A plain MLP: hidden layers with GELU (and optionally LayerNorm), linear output.

    :param in_dim: input width
    :param hidden_dims: widths of the hidden layers (the reference uses 4 x 512)
    :param out_dim: output width
    :param layer_norm: whether a LayerNorm follows each hidden activation
    """

    def __init__(self, in_dim: int, hidden_dims: Sequence[int], out_dim: int, layer_norm: bool = False):
        super().__init__()
        layers: List[nn.Module] = []
        last = in_dim
        for width in hidden_dims:
            layers.append(Linear(last, width))
            layers.append(gelu_tanh())
            if layer_norm:
                layers.append(nn.LayerNorm(width, eps=LAYER_NORM_EPS))
            last = width
        layers.append(Linear(last, out_dim))
        self.net = nn.Sequential(*layers)
        for module in self.net:
            if isinstance(module, nn.Linear):
                nn.init.xavier_uniform_(module.weight)
                nn.init.zeros_(module.bias)

    def forward(self, x: th.Tensor) -> th.Tensor:
        return self.net(x)


class EnsembleLinear(nn.Module):
    """K independent linear layers applied as one batched matmul.

    Input ``(B, in)`` (shared by all members) or ``(K, B, in)``; output ``(K, B, out)``.
    """

    def __init__(self, n_members: int, in_dim: int, out_dim: int):
        super().__init__()
        self.n_members, self.in_dim, self.out_dim = n_members, in_dim, out_dim
        self.weight = nn.Parameter(th.empty(n_members, in_dim, out_dim))
        self.bias = nn.Parameter(th.zeros(n_members, 1, out_dim))
        bound = math.sqrt(6.0 / (in_dim + out_dim))  # Xavier uniform for each member
        nn.init.uniform_(self.weight, -bound, bound)

    def forward(self, x: th.Tensor, detach_params: bool = False) -> th.Tensor:
        weight, bias = self.weight, self.bias
        if detach_params:
            weight, bias = weight.detach(), bias.detach()
        if x.dim() == 2:
            # (B, in) @ (K, in, out) broadcasts to (K, B, out) without materialising K copies of x.
            return th.matmul(x, weight) + bias
        if th.compiler.is_compiling():
            return th.bmm(x, weight) + bias
        return th.baddbmm(bias, x, weight)


class EnsembleLayerNorm(nn.Module):
    """LayerNorm over the last dim with separate affine parameters per ensemble member."""

    def __init__(self, n_members: int, width: int, eps: float = LAYER_NORM_EPS):
        super().__init__()
        self.eps = eps
        self.weight = nn.Parameter(th.ones(n_members, 1, width))
        self.bias = nn.Parameter(th.zeros(n_members, 1, width))

    def forward(self, x: th.Tensor, detach_params: bool = False) -> th.Tensor:
        weight, bias = self.weight, self.bias
        if detach_params:
            weight, bias = weight.detach(), bias.detach()
        x = F.layer_norm(x, x.shape[-1:], eps=self.eps)
        return x * weight + bias


class EnsembleMLP(nn.Module):
    """K MLPs with the reference layout, evaluated together.

    :param n_members: ensemble size K
    :param in_dim: input width
    :param hidden_dims: hidden widths
    :param out_dim: output width
    :param layer_norm: LayerNorm after each hidden activation (the reference critic uses it)
    """

    def __init__(
        self, n_members: int, in_dim: int, hidden_dims: Sequence[int], out_dim: int, layer_norm: bool = True
    ):
        super().__init__()
        self.n_members = n_members
        self.linears = nn.ModuleList()
        self.norms = nn.ModuleList()
        last = in_dim
        for width in hidden_dims:
            self.linears.append(EnsembleLinear(n_members, last, width))
            self.norms.append(EnsembleLayerNorm(n_members, width) if layer_norm else nn.Identity())
            last = width
        self.out = EnsembleLinear(n_members, last, out_dim)
        self.act = gelu_tanh()

    def forward(self, x: th.Tensor, detach_params: bool = False) -> th.Tensor:
        """:param detach_params: evaluate with the parameters cut from the graph, so that gradients
        reach the input (e.g. the actor's action) but never the ensemble's own parameters."""
        for linear, norm in zip(self.linears, self.norms):
            x = self.act(linear(x, detach_params))
            if isinstance(norm, EnsembleLayerNorm):
                x = norm(x, detach_params)
        return self.out(x, detach_params)


class GaussianHead(nn.Module):
    """The reference agents' Gaussian actor head: hidden layers that are all activated (GELU, optional
    LayerNorm), then a linear mean layer whose initial weights are scaled down (``final_init_scale``, the
    reference's variance scale 0.01: Xavier-uniform bounds times ``sqrt(0.01)``).

    ``forward`` returns the mean; the log standard deviation is 0 (``const_std``, the reference's default) or a
    learned state-independent vector ``log_std`` clipped to ``[-5, 2]``.

    :param in_dim: input width
    :param hidden_dims: hidden widths
    :param action_dim: action dimension
    :param layer_norm: LayerNorm after each hidden activation (reference actors: False)
    :param const_std: fixed standard deviation 1 (else a learned ``log_std`` parameter)
    :param final_init_scale: variance scale of the mean layer's initial weights
    """

    LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0

    def __init__(
        self,
        in_dim: int,
        hidden_dims: Sequence[int],
        action_dim: int,
        layer_norm: bool = False,
        const_std: bool = True,
        final_init_scale: float = 1e-2,
    ):
        super().__init__()
        self.mlp = MLP(in_dim, hidden_dims, action_dim, layer_norm=layer_norm)
        last = self.mlp.net[-1]
        with th.no_grad():
            last.weight.mul_(math.sqrt(final_init_scale))
        self.const_std = const_std
        self.log_std = None if const_std else nn.Parameter(th.zeros(action_dim))

    def forward(self, x: th.Tensor) -> th.Tensor:
        return self.mlp(x)

    def log_std_like(self, mean: th.Tensor) -> th.Tensor:
        """The (clipped) log standard deviation, broadcast to ``mean``'s shape."""
        if self.log_std is None:
            return th.zeros_like(mean)
        return self.log_std.clamp(self.LOG_STD_MIN, self.LOG_STD_MAX).expand_as(mean)


def gaussian_log_prob(actions: th.Tensor, mean: th.Tensor, log_std: th.Tensor) -> th.Tensor:
    """Log density of a diagonal Gaussian, summed over the action dimensions: ``(B,)``."""
    z = (actions - mean) * th.exp(-log_std)
    return (-0.5 * z * z - log_std - 0.5 * math.log(2.0 * math.pi)).sum(dim=-1)
