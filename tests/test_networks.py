"""The compiled path's network pieces compute what the eager ones do: the rational tanh of the fused GELU
(the approximation XLA uses for the reference code's float32 tanh on CPU) and the Linear whose bias add
is left for inductor to fuse."""

import math

import pytest
import torch as th
import torch.nn.functional as F

from sb3_cfql.common.networks import EnsembleLinear, Linear, TanhGELU, rational_tanh
from tests.test_reproducibility import needs_compiler


def test_rational_tanh_matches_tanh_to_float32_rounding():
    x = th.linspace(-20.0, 20.0, 400_001)
    exact = th.tanh(x.double())
    approx = rational_tanh(x)
    assert (approx.double() - exact).abs().max() < 5e-7
    assert th.equal(rational_tanh(-x), -approx)  # odd, like tanh
    assert approx.abs().max() <= 1.0  # saturates without overshoot past the clamp
    assert th.equal(rational_tanh(th.zeros(3)), th.zeros(3))


def test_eager_tanh_gelu_is_torch_gelu():
    x = th.randn(64, 32) * 4
    assert th.equal(TanhGELU()(x), F.gelu(x, approximate="tanh"))
    assert isinstance(TanhGELU(), th.nn.GELU) and TanhGELU().approximate == "tanh"


@needs_compiler
def test_compiled_gelu_and_linear_follow_eager_values_and_gradients():
    th.manual_seed(0)
    layers = th.nn.Sequential(Linear(7, 33), TanhGELU(), Linear(33, 3))
    ensemble = EnsembleLinear(2, 33, 4)

    def run(x):
        h = layers[1](layers[0](x))
        return layers[2](h), ensemble(h.unsqueeze(0).expand(2, -1, -1).contiguous())

    x = (th.randn(50, 7) * 3).requires_grad_(True)
    compiled = th.compile(run, dynamic=False)
    outs = []
    for fn in (run, compiled):
        a, b = fn(x)
        params = [x, *layers.parameters(), *ensemble.parameters()]
        grads = th.autograd.grad(a.square().sum() + b.square().sum(), params)
        outs.append((a.detach(), b.detach(), grads))
    (a0, b0, g0), (a1, b1, g1) = outs
    th.testing.assert_close(a1, a0, rtol=1e-5, atol=1e-5)
    th.testing.assert_close(b1, b0, rtol=1e-5, atol=1e-5)
    for eager_grad, compiled_grad in zip(g0, g1):
        th.testing.assert_close(compiled_grad, eager_grad, rtol=1e-4, atol=1e-4)


@pytest.mark.parametrize("x", [0.0, 0.3, -1.7, 3.0, 9.0, -40.0])
def test_rational_tanh_gelu_formula_at_points(x):
    t = th.tensor([x])
    formula = 0.5 * t * (1.0 + rational_tanh(math.sqrt(2.0 / math.pi) * (t + 0.044715 * t**3)))
    assert abs(float(formula) - float(F.gelu(t.double(), approximate="tanh"))) < 1e-6 * max(1.0, abs(x))
