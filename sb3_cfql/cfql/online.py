"""Offline-to-online fine-tuning (placeholder: the online phase is not implemented yet)."""

from __future__ import annotations


class OnlineMixin:
    """Online fine-tuning methods of :class:`~sb3_cfql.CFQL`."""

    online_objective = None

    def train_online(self, gradient_steps: int, batch_size: int = 256) -> None:
        raise NotImplementedError("online fine-tuning is not implemented yet")
