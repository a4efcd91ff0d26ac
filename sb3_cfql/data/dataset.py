"""The in-memory (or lazily read) form of an offline dataset that every loader produces.

Layout (OGBench's "compact" layout): one row per environment step, episodes laid end to end.
Row ``t`` holds ``s_t`` and the action ``a_t`` taken there; the transition ``(s_t, a_t, s_{t+1})``
exists only when row ``t + 1`` belongs to the same episode (``valids[t] == 1``). Next observations
are therefore read by index (``t + 1``) and never stored, unless the source only has them as a
separate array (generic data), in which case ``next_observations`` holds them.

``rewards[t]`` and ``masks[t]`` belong to the transition starting at row ``t`` (their values at
invalid rows are never sampled). ``masks`` is the bootstrap flag (0 only when the task is solved);
``terminals`` are never used for bootstrapping.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Union

import numpy as np

from sb3_cfql.data.errors import UserInputError

ArrayLike = Any  # np.ndarray or an array-like with ``__getitem__(index_array)`` (e.g. lazy HDF5 frames)
Observations = Union[ArrayLike, Dict[str, ArrayLike]]


class DatasetError(UserInputError):
    """A dataset file or array is missing, malformed or does not match the environment.

    The message names the file, the key and what was expected.
    """


@dataclass
class OfflineDataset:
    """Offline transitions in compact layout (see the module docstring).

    :param observations: ``(N, *obs_shape)`` array (float32 states, uint8 ``(N, H, W, C)`` frames)
        or a dict of such arrays for ``Dict`` observation spaces.
    :param actions: ``(N, action_dim)`` float32, already in the policy's [-1, 1] range.
    :param rewards: ``(N,)`` float32, reward of the transition leaving row ``t``.
    :param masks: ``(N,)`` float32, bootstrap mask of that transition (0 = solved / terminal state).
    :param valids: ``(N,)`` bool, True where row ``t + 1`` is the next state of row ``t``
        (or where ``next_observations[t]`` is defined).
    :param next_observations: optional explicit next observations (same layout as observations);
        ``None`` means "read row ``t + 1``".
    :param source: where the data came from (a path or a description), used in error messages.
    :param info: free-form extras (``qpos``, ``button_states``, generator settings, ...).
    """

    observations: Observations
    actions: np.ndarray
    rewards: np.ndarray
    masks: np.ndarray
    valids: np.ndarray
    next_observations: Optional[Observations] = None
    source: str = "<arrays>"
    info: Dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return int(self.actions.shape[0])

    @property
    def num_transitions(self) -> int:
        return int(np.count_nonzero(self.valids))

    @property
    def valid_indices(self) -> np.ndarray:
        """Rows that start a valid transition (int64)."""
        return np.flatnonzero(self.valids).astype(np.int64)

    @property
    def episode_starts(self) -> np.ndarray:
        """For each row, the index of the first row of its episode (int64), for frame stacking.

        A row starts an episode when it is row 0 or the previous row has no successor in the
        same episode (``valids[t - 1] == 0``).
        """
        n = len(self)
        is_start = np.ones(n, dtype=bool)
        if n > 1:
            is_start[1:] = ~self.valids[:-1].astype(bool)
        start_idx = np.where(is_start, np.arange(n, dtype=np.int64), 0)
        return np.maximum.accumulate(start_idx)
