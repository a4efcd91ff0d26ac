"""The optimizer step of an update without ``Optimizer.step``'s per-parameter Python work.

``torch.optim.Adam(fused=True)`` (the package's default optimizer) spends a third of a small network's step
outside its one fused kernel (3 x 256 IQL: 0.14 of 0.45 ms): ``Adam.step`` rebuilds the lists of parameters,
gradients and moments from the state dict on every call. :class:`FusedAdamStep` builds those lists once and
then calls the same operations ``Adam.step`` calls for a fused group (``_foreach_add_`` on the step counts,
then ``torch._fused_adam_`` / ``torch._fused_adamw_``) on the same tensors in the same order, so the
parameters and moments are bitwise the ones ``Adam.step`` gives. A parameter without a gradient is skipped, as
``Adam.step`` skips it. Any other optimizer, or a fused Adam with hooks, a gradient scaler, tensor
hyperparameters or a state not yet built, goes through ``optimizer.step()``; a state replaced by
``load_state_dict`` rebuilds the lists (``docs/algorithms.md``, "One update").
"""

from __future__ import annotations

from typing import List, Optional, Tuple

import torch as th
from torch.optim import optimizer as _optimizer_module

#: per param group: params, exp_avgs, exp_avg_sqs, max_exp_avg_sqs (empty without amsgrad), state steps
_GroupLists = Tuple[List[th.Tensor], List[th.Tensor], List[th.Tensor], List[th.Tensor], List[th.Tensor]]


def _hooks_registered(optimizer: th.optim.Optimizer) -> bool:
    return bool(
        getattr(optimizer, "_optimizer_step_pre_hooks", None)
        or getattr(optimizer, "_optimizer_step_post_hooks", None)
        or getattr(_optimizer_module, "_global_optimizer_pre_hooks", None)
        or getattr(_optimizer_module, "_global_optimizer_post_hooks", None)
    )


class FusedAdamStep:
    """``zero_grad`` and ``step`` for one optimizer; a fused ``torch.optim.Adam`` takes the cached-list path."""

    def __init__(self) -> None:
        self._optimizer: Optional[th.optim.Optimizer] = None
        self._state: object = None
        self._param_groups: object = None
        self._groups: Optional[List[_GroupLists]] = None
        self._params: List[th.Tensor] = []

    # ------------------------------------------------------------------------------------------ cache
    def _lists(self, optimizer: th.optim.Optimizer) -> Optional[List[_GroupLists]]:
        """The cached lists for ``optimizer``, rebuilt when its state or groups were replaced; ``None`` when
        the shortcut does not apply (then ``optimizer.step()`` runs)."""
        if type(optimizer) is not th.optim.Adam or _hooks_registered(optimizer) or "step" in vars(optimizer):
            return None  # (an instance attribute ``step``: wrapped, e.g. by an LR scheduler)
        if getattr(optimizer, "grad_scale", None) is not None or getattr(optimizer, "found_inf", None) is not None:
            return None
        if (
            optimizer is self._optimizer
            and optimizer.state is self._state
            and optimizer.param_groups is self._param_groups
            and self._groups is not None
            and len(self._groups) == len(optimizer.param_groups)
        ):
            return self._groups
        self._optimizer, self._state, self._param_groups, self._groups = optimizer, None, None, None
        groups: List[_GroupLists] = []
        for group in optimizer.param_groups:
            if not group.get("fused") or group.get("capturable") or group.get("differentiable"):
                return None
            params = list(group["params"])
            if not params:
                return None
            device, dtype = params[0].device, params[0].dtype
            exp_avgs, exp_avg_sqs, max_sqs, steps = [], [], [], []
            for p in params:
                state = optimizer.state.get(p)
                if not state or "step" not in state or p.device != device or p.dtype != dtype or th.is_complex(p):
                    return None  # (the first step builds the state through ``optimizer.step()``)
                if state["step"].device != device:
                    return None
                exp_avgs.append(state["exp_avg"])
                exp_avg_sqs.append(state["exp_avg_sq"])
                if group["amsgrad"]:
                    max_sqs.append(state["max_exp_avg_sq"])
                steps.append(state["step"])
            groups.append((params, exp_avgs, exp_avg_sqs, max_sqs, steps))
        self._state, self._param_groups, self._groups = optimizer.state, optimizer.param_groups, groups
        self._params = [p for lists in groups for p in lists[0]]
        return groups

    # ------------------------------------------------------------------------------------------- API
    def zero_grad(self, optimizer: th.optim.Optimizer) -> None:
        """``optimizer.zero_grad(set_to_none=True)``."""
        if self._lists(optimizer) is None:
            optimizer.zero_grad(set_to_none=True)
            return
        for p in self._params:
            p.grad = None

    def step(self, optimizer: th.optim.Optimizer) -> None:
        """``optimizer.step()``, bitwise (see the module docstring)."""
        groups = self._lists(optimizer)
        if groups is None:
            optimizer.step()
            return
        calls = []
        for group, lists in zip(optimizer.param_groups, groups):
            beta1, beta2 = group["betas"]
            if any(isinstance(v, th.Tensor) for v in (group["lr"], beta1, beta2, group["weight_decay"], group["eps"])):
                optimizer.step()
                return
            grads = [p.grad for p in lists[0]]
            if any(g is None for g in grads):
                # As Adam: a parameter without a gradient (e.g. the actor on a critic-only update) is skipped.
                keep = [i for i, g in enumerate(grads) if g is not None]
                if not keep:
                    continue
                lists = tuple([values[i] for i in keep] if values else values for values in lists)  # type: ignore[assignment]
                grads = [grads[i] for i in keep]
            if any(g.is_sparse for g in grads):
                optimizer.step()  # (raises Adam's own error)
                return
            params, exp_avgs, exp_avg_sqs, max_sqs, steps = lists
            calls.append((group, beta1, beta2, params, grads, exp_avgs, exp_avg_sqs, max_sqs, steps))
        with th.no_grad():
            for group, beta1, beta2, params, grads, exp_avgs, exp_avg_sqs, max_sqs, steps in calls:
                th._foreach_add_(steps, 1)
                fused = th._fused_adamw_ if group.get("decoupled_weight_decay", False) else th._fused_adam_
                fused(
                    params,
                    grads,
                    exp_avgs,
                    exp_avg_sqs,
                    max_sqs,
                    steps,
                    amsgrad=group["amsgrad"],
                    lr=group["lr"],
                    beta1=beta1,
                    beta2=beta2,
                    weight_decay=group["weight_decay"],
                    eps=group["eps"],
                    maximize=group["maximize"],
                    grad_scale=None,
                    found_inf=None,
                )
