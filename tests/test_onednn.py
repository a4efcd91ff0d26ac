"""oneDNN's products in the compiled CPU update (``sb3_cfql.common.onednn``): the same values and gradients as
the eager layers, the choice follows the measurement or ``SB3_CFQL_CPU_GEMM``, only wide layers switch, and a
compiled update with them follows the eager one."""

import pytest
import torch as th

from sb3_cfql import FQL, ValueFlows
from sb3_cfql.common import onednn
from sb3_cfql.common.networks import EnsembleLinear, Linear, TanhGELU
from sb3_cfql.common.offline_algorithm import AUTO_COMPILE_OPTIONS
from tests.test_losses import _BoxEnv, make_model
from tests.test_reproducibility import loss_trace, needs_compiler

needs_onednn = pytest.mark.skipif(not onednn.available(), reason="this PyTorch build has no oneDNN")


@needs_onednn
def test_onednn_product_is_the_linear_product():
    gen = th.Generator().manual_seed(0)
    x, w, b = th.randn(40, 70, generator=gen), th.randn(90, 70, generator=gen), th.randn(90, generator=gen)
    th.testing.assert_close(onednn._linear(x, w, b), th.nn.functional.linear(x, w, b), rtol=1e-5, atol=1e-4)
    # transposed operands, as the backward passes them
    g = th.randn(40, 90, generator=gen)
    th.testing.assert_close(onednn._linear(g, w.t(), None), g @ w, rtol=1e-5, atol=1e-4)
    th.testing.assert_close(onednn._linear(g.t(), x.t(), None), g.t() @ x, rtol=1e-5, atol=1e-4)


@needs_onednn
@needs_compiler
def test_compiled_onednn_layers_follow_eager_values_and_gradients():
    th.manual_seed(0)
    first, hidden, ensemble = Linear(7, 64), Linear(64, 96), EnsembleLinear(2, 96, 80)
    act = TanhGELU()
    model = th.nn.ModuleList([first, hidden, ensemble])
    assert onednn.mark(model, True) == 2 and not first.onednn and hidden.onednn and ensemble.onednn

    def run(x):
        h = act(hidden(act(first(x))))
        shared = ensemble(h)  # a (B, in) input shared by the members
        own = ensemble(th.stack([h, 2.0 * h]))  # a (K, B, in) input
        return shared, own, ensemble(h, detach_params=True)

    x = (th.randn(50, 7) * 3).requires_grad_(True)
    outs = []
    for fn in (run, th.compile(run, dynamic=False, options=AUTO_COMPILE_OPTIONS["cpu"]["options"])):
        a, b, c = fn(x)
        grads = th.autograd.grad(a.square().sum() + b.square().sum() + c.sin().sum(), [x, *model.parameters()])
        outs.append(([a.detach(), b.detach(), c.detach()], grads))
    for eager, compiled in zip(outs[0][0], outs[1][0]):
        th.testing.assert_close(compiled, eager, rtol=1e-5, atol=1e-5)
    for eager_grad, compiled_grad in zip(outs[0][1], outs[1][1]):
        th.testing.assert_close(compiled_grad, eager_grad, rtol=1e-4, atol=1e-4)


def test_auto_follows_the_measured_speedup_and_the_environment(monkeypatch):
    policy = make_model(FQL, policy_kwargs=dict(net_arch=[64, 64])).policy
    monkeypatch.setattr(onednn, "available", lambda: True)
    timed = []
    monkeypatch.setattr(onednn, "measure_speedup", lambda b, w, t: timed.append((b, w)) or speed)
    monkeypatch.delenv(onednn.ENV_VAR, raising=False)
    speed = 1.9
    assert onednn.choose(policy, 256, th.device("cpu")) == (True, 1.9) and timed == [(256, 64)]
    speed = 1.1
    assert onednn.choose(policy, 256, th.device("cpu")) == (False, 1.1)
    assert onednn.choose(policy, 256, th.device("cuda")) == (False, None)
    monkeypatch.setenv(onednn.ENV_VAR, "mkl")
    assert onednn.choose(policy, 256, th.device("cpu")) == (False, None)
    monkeypatch.setenv(onednn.ENV_VAR, "oneDNN")
    assert onednn.choose(policy, 256, th.device("cpu")) == (True, None)
    assert len(timed) == 2  # the environment's choice times nothing
    monkeypatch.setenv(onednn.ENV_VAR, "fast")
    with pytest.raises(ValueError, match="SB3_CFQL_CPU_GEMM='fast'.*auto, mkl, onednn"):
        onednn.choose(policy, 256, th.device("cpu"))
    monkeypatch.setattr(onednn, "available", lambda: False)
    monkeypatch.setenv(onednn.ENV_VAR, "onednn")
    with pytest.raises(RuntimeError, match="no oneDNN"):
        onednn.choose(policy, 256, th.device("cpu"))


def test_only_wide_layers_without_forward_mode_switch():
    fql = make_model(FQL, policy_kwargs=dict(net_arch=[64, 64])).policy
    switched = onednn.mark(fql, True)
    layers = [m for m in fql.modules() if isinstance(m, (Linear, EnsembleLinear))]
    wide = [m for m in layers if m.onednn]
    # the 64 -> 64 hidden layer of the critic, its target, the flow and the actor; not the 6-wide input or the
    # 1- and 2-wide outputs
    assert switched == len(wide) == 4
    assert all(min(onednn._dims(m)) >= onednn.MIN_WIDTH for m in wide)
    assert onednn.mark(fql, False) == 0 and not any(m.onednn for m in layers)
    assert onednn.widest_layer(make_model(FQL).policy) is None  # 32-wide layers: nothing to time
    # Value Flows' critic is differentiated in forward mode: only its flow and actor layers switch
    vf = ValueFlows("MlpPolicy", _BoxEnv(), seed=0, policy_kwargs=dict(net_arch=[64, 64]))
    onednn.mark(vf.policy, True)
    assert not any(m.onednn for m in vf.policy.critic.modules() if isinstance(m, EnsembleLinear))
    assert any(m.onednn for m in vf.policy.flow.modules() if isinstance(m, Linear))


@needs_onednn
def test_measured_speedup_is_a_positive_ratio():
    speedup = onednn.measure_speedup(16, 64, th.get_num_threads())
    assert 0.0 < speedup < float("inf")


@needs_onednn
@needs_compiler
def test_compiled_update_with_onednn_follows_the_eager_update(monkeypatch):
    """The default's compiled update (C++ wrapper) with oneDNN's products: the losses of 200 updates stay
    those of eager mode (MKL) to float32 rounding, as with MKL's products (``test_reproducibility``)."""
    monkeypatch.setenv(onednn.ENV_VAR, "onednn")
    kwargs = dict(policy_kwargs=dict(net_arch=[64, 64]))
    eager = loss_trace(**kwargs)
    models = []
    compiled = loss_trace(torch_compile=dict(AUTO_COMPILE_OPTIONS["cpu"]), models=models, **kwargs)
    assert th.allclose(compiled, eager, rtol=1e-3, atol=1e-4), (compiled - eager).abs().max()
    model = models[0]
    assert model.compiled_gemm == "onednn" and model.compiled_gemm_speedup is None  # set by the environment
    assert model.policy.critic.head.linears[1].onednn  # the 64 -> 64 hidden layer
