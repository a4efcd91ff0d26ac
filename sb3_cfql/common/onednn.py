"""oneDNN's fp32 products for the compiled CPU update, where they are faster than MKL's.

PyTorch runs a CPU fp32 ``matmul`` with MKL. On some CPUs MKL does not use the widest vector units: on an
AMD EPYC with AVX-512 it runs its AVX2 code (a 256 x 256 x 256 product: about 210 us, 160 GFLOP/s on 2 cores),
while oneDNN, which picks its code by the CPU's instruction set, runs the same product with AVX-512 in about
115 us (XLA, which the JAX reference runs on, about 125 us). On a CPU with AVX2 only, oneDNN's linear (with a
fused GELU) measured about half MKL's speed. So the choice is measured, not assumed (``docs/speed.md``):

- :func:`choose` (called when an update is first compiled on the CPU) times both libraries on the
  model's batch and widest layer, and takes oneDNN when it runs at least ``MIN_SPEEDUP`` times MKL's rate.
  The environment variable ``SB3_CFQL_CPU_GEMM`` overrides the measurement: ``mkl`` or ``onednn``
  (``auto``: measure, the default).
- :func:`mark` then sets ``onednn`` on the policy's :class:`~sb3_cfql.common.networks.Linear` and
  :class:`~sb3_cfql.common.networks.EnsembleLinear` layers whose two widths are at least ``MIN_WIDTH``
  (narrower products, e.g. the first layer's 33 inputs or a 5-dim action output, measured faster in MKL) and
  that no forward-mode derivative goes through. Those layers, under ``torch.compile`` only, compute their
  forward product and both backward products with oneDNN (:class:`OneDnnLinear`).
- Eager mode never changes: its numbers stay bitwise those of MKL. The compiled ones follow them to float32
  rounding (another summation order).

Inside a compiled graph the product is ``torch.ops.mkldnn._linear_pointwise``. Inductor's own lowering of
that operator handles only constant weights (its ``freezing`` path) and fails on a trained weight;
:func:`install_lowering` keeps that lowering for constant weights and calls the operator as it is (an
extern kernel) otherwise.
"""

from __future__ import annotations

import functools
import os
import time
import warnings
from typing import Any, Optional, Tuple

import torch as th
from torch import nn

#: the environment variable that overrides the measured choice: "auto" (default), "mkl" or "onednn"
ENV_VAR = "SB3_CFQL_CPU_GEMM"
CHOICES = ("auto", "mkl", "onednn")
#: a layer uses oneDNN only when its input and output widths are both at least this
MIN_WIDTH = 64
#: "auto" takes oneDNN when its products run at least this many times MKL's rate
MIN_SPEEDUP = 1.2


def available() -> bool:
    """Whether this PyTorch has oneDNN and its dense fp32 linear operator."""
    return bool(th.backends.mkldnn.is_available()) and hasattr(th.ops.mkldnn, "_linear_pointwise")


def _linear(x: th.Tensor, weight: th.Tensor, bias: Optional[th.Tensor]) -> th.Tensor:
    """``x @ weight.T + bias`` by oneDNN (``x`` 2-D, ``weight`` (out, in), any strides)."""
    return th.ops.mkldnn._linear_pointwise.default(x, weight, bias, "none", [], "")


class OneDnnLinear(th.autograd.Function):
    """``x @ w.T + b`` with oneDNN's product forward and backward: ``dx = g @ w`` and ``dw = g.T @ x`` are
    oneDNN products too (transposed operands are passed as views: oneDNN reads a weight's strides, and a
    compiled graph makes a transposed source contiguous, see :func:`install_lowering`). ``x`` is 2-D.
    No forward mode (dynamo cannot trace a custom ``jvp``)."""

    @staticmethod
    def forward(x: th.Tensor, weight: th.Tensor, bias: Optional[th.Tensor]) -> th.Tensor:
        return _linear(x, weight, bias)

    @staticmethod
    def setup_context(ctx, inputs, output) -> None:  # type: ignore[no-untyped-def]
        x, weight, bias = inputs
        ctx.save_for_backward(x, weight)
        ctx.has_bias = bias is not None

    @staticmethod
    def backward(ctx, grad: th.Tensor):  # type: ignore[no-untyped-def]
        x, weight = ctx.saved_tensors
        grad_x = _linear(grad, weight.t(), None) if ctx.needs_input_grad[0] else None
        grad_w = _linear(grad.t(), x.t(), None) if ctx.needs_input_grad[1] else None
        grad_b = grad.sum(0) if ctx.has_bias and ctx.needs_input_grad[2] else None
        return grad_x, grad_w, grad_b


def linear(x: th.Tensor, weight: th.Tensor, bias: Optional[th.Tensor]) -> th.Tensor:
    """:class:`OneDnnLinear` for an input of any number of leading dimensions."""
    if x.dim() == 2:
        return OneDnnLinear.apply(x, weight, bias)
    out = OneDnnLinear.apply(x.reshape(-1, x.shape[-1]), weight, bias)
    return out.reshape(*x.shape[:-1], weight.shape[0])


def _is_graph_constant(node: Any) -> bool:
    from torch._inductor.virtualized import V

    try:
        return node.get_name() in V.graph.constants
    except Exception:  # a view or a computed tensor: no name among the constants
        return False


def install_lowering() -> None:
    """Let inductor compile ``mkldnn._linear_pointwise`` (and the ``.binary`` form its pattern passes fuse an
    add into) with a trained (non-constant) weight: such a call becomes an extern kernel that calls the
    operator itself, on a contiguous source; a constant weight (``freezing``) keeps inductor's own lowering.
    Idempotent."""
    from torch._inductor import lowering as inductor_lowering

    packet = th.ops.mkldnn._linear_pointwise
    _register_binary_fake()
    for op, weight_index in ((packet.default, 1), (packet.binary, 2)):
        own = inductor_lowering.lowerings.get(op)
        if getattr(own, "_sb3_cfql", False):
            continue
        extern = inductor_lowering.register_lowering(op, type_promotion_kind=None, lowering_dict={})(
            inductor_lowering.fallback_handler(op, add_to_fallback_set=False)
        )
        inductor_lowering.lowerings[op] = _dispatch(own, extern, weight_index)


@functools.lru_cache(maxsize=None)
def _register_binary_fake() -> None:
    """The shape function of ``mkldnn._linear_pointwise.binary`` (``attr(x @ w.T + b, other)``), which PyTorch
    leaves out: inductor's pattern passes fuse an add into a linear as that form, and an extern kernel needs
    the output's shape."""
    if th._C._dispatch_has_kernel_for_dispatch_key("mkldnn::_linear_pointwise.binary", "Meta"):
        return

    def fake(x: th.Tensor, other: th.Tensor, weight: th.Tensor, bias: Optional[th.Tensor], attr: str) -> th.Tensor:
        return x.new_empty((*x.shape[:-1], weight.shape[0]))

    th.library.register_fake("mkldnn::_linear_pointwise.binary", fake)


def _dispatch(own: Any, extern: Any, weight_index: int) -> Any:
    def lowering(*args: Any, **kwargs: Any) -> Any:
        if own is not None and len(args) > weight_index and _is_graph_constant(args[weight_index]):
            return own(*args, **kwargs)
        # A transposed source (the weight gradient's ``grad.T``: the batch is contracted) is written contiguous
        # by inductor, most often in the kernel that computes ``grad``: oneDNN's inner product would copy it
        # itself, a separate pass that measured about twice the cost of a plain transpose.
        from torch._inductor import ir

        return extern(ir.ExternKernel.require_contiguous(args[0]), *args[1:], **kwargs)

    lowering._sb3_cfql = True  # type: ignore[attr-defined]
    return lowering


def _seconds_per_call(fn: Any, reps: int) -> float:
    start = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - start) / reps


@functools.lru_cache(maxsize=None)
def measure_speedup(batch: int, width: int, threads: int) -> float:
    """MKL's time over oneDNN's for the products of a ``width x width`` layer on ``batch`` rows: the forward
    product and the weight gradient's transposed one, each the best of 5 rounds, the two libraries
    alternating (about 0.1-0.5 s). Cached per shape and thread count."""
    gen = th.Generator().manual_seed(0)
    x = th.randn(batch, width, generator=gen)
    w = th.randn(width, width, generator=gen)
    g = th.randn(batch, width, generator=gen)
    g_t = g.t().contiguous()
    reps = max(3, int(2e8 / (2.0 * batch * width * width)))  # about 0.2 GFLOP a round
    pairs = [
        (lambda: th.mm(x, w.t()), lambda: _linear(x, w, None)),
        # (compiled, the transposed source reaches oneDNN contiguous: see ``_dispatch``)
        (lambda: th.mm(g.t(), x), lambda: _linear(g_t, x.t(), None)),
    ]
    mkl = onednn = 0.0
    for plain, fast in pairs:
        plain(), fast()  # warm-up (oneDNN builds and caches its kernel on the first call)
        mkl_best = onednn_best = float("inf")
        for _ in range(5):
            mkl_best = min(mkl_best, _seconds_per_call(plain, reps))
            onednn_best = min(onednn_best, _seconds_per_call(fast, reps))
        mkl += mkl_best
        onednn += onednn_best
    return mkl / onednn


def setting() -> str:
    """The ``SB3_CFQL_CPU_GEMM`` setting ("auto" when unset); a clear error for any other value."""
    value = os.environ.get(ENV_VAR, "auto").strip().lower() or "auto"
    if value not in CHOICES:
        raise ValueError(f"{ENV_VAR}={os.environ[ENV_VAR]!r}: expected one of {', '.join(CHOICES)}")
    return value


def widest_layer(module: nn.Module) -> Optional[int]:
    """The largest ``min(in, out)`` among the layers :func:`mark` could switch (None: there is none)."""
    widths = [min(dims) for dims in (_dims(m) for m in module.modules()) if dims is not None and min(dims) >= MIN_WIDTH]
    return max(widths) if widths else None


def _dims(module: nn.Module) -> Optional[Tuple[int, int]]:
    from sb3_cfql.common.networks import EnsembleLinear, Linear

    if isinstance(module, Linear):
        return module.in_features, module.out_features
    if isinstance(module, EnsembleLinear) and not module.forward_ad:
        return module.in_dim, module.out_dim
    return None


def choose(module: nn.Module, batch: int, device: th.device) -> Tuple[bool, Optional[float]]:
    """Whether the compiled update of ``module`` (a policy) on ``device`` should use oneDNN, and the measured
    speedup (None when nothing was timed): never off the CPU or without oneDNN; ``SB3_CFQL_CPU_GEMM`` decides
    when set to "mkl" or "onednn" (the latter raises where oneDNN is missing); otherwise oneDNN when
    :func:`measure_speedup` is at least ``MIN_SPEEDUP``."""
    value = setting()
    if th.device(device).type != "cpu" or value == "mkl":
        return False, None
    if not available():
        if value == "onednn":
            raise RuntimeError(f"{ENV_VAR}=onednn, but this PyTorch build has no oneDNN (torch.backends.mkldnn)")
        return False, None
    width = widest_layer(module)
    if width is None:
        return False, None
    if value == "onednn":
        return True, None
    speedup = measure_speedup(int(batch), int(width), th.get_num_threads())
    return speedup >= MIN_SPEEDUP, speedup


def mark(module: nn.Module, use: bool) -> int:
    """Set ``onednn`` on the layers of ``module`` that take oneDNN's product (both widths at least
    ``MIN_WIDTH``, no forward-mode derivative) to ``use``, on every other layer to False; installs the
    inductor lowering when ``use``. Returns the number of layers switched on."""
    from sb3_cfql.common.networks import EnsembleLinear, Linear

    if use:
        try:
            install_lowering()
        except Exception as error:  # another PyTorch whose inductor differs: keep MKL's products
            warnings.warn(f"oneDNN's products are not used in the compiled update ({error!r}); MKL's are", RuntimeWarning)
            use = False
    count = 0
    for layer in module.modules():
        if isinstance(layer, (Linear, EnsembleLinear)):
            dims = _dims(layer)
            layer.onednn = bool(use and dims is not None and min(dims) >= MIN_WIDTH)
            count += layer.onednn
    return count
