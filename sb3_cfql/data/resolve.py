"""Turn what a user passes as ``dataset=`` into offline replay buffers.

Accepted forms (``CFQL(..., dataset=...)``):

- ``None``: the OGBench dataset of the env's task (``cube-single-singletask-task1-v0`` reads
  ``cube-single-play-v0.npz`` from the OGBench folder, relabelled for task 1);
- an OGBench dataset name (``"visual-cube-double-play-singletask-task1-v0"``);
- a path: ``.npz`` (OGBench layout, or generic arrays with ``rewards``), ``.h5`` / ``.hdf5``
  (OGBench layout converted by ``sb3_cfql.data.hdf5``, or D4RL layout);
- an :class:`~sb3_cfql.data.dataset.OfflineDataset`, or a dict of arrays (generic data).

The validation split is the ``-val`` file beside the train file when it exists.
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Optional, Tuple

import numpy as np
from gymnasium import spaces

from sb3_cfql.data.dataset import DatasetError, OfflineDataset


def dataset_name_for_env(env_id: Optional[str], dataset_type: str = "play") -> str:
    """The OGBench dataset name of a single-task env id (``cube-single-singletask-task1-v0`` ->
    ``cube-single-play-singletask-task1-v0``); dataset names are returned unchanged."""
    if not env_id:
        raise DatasetError(
            "dataset=None needs an OGBench single-task env (e.g. made by sb3_cfql.make_env('cube-single-singletask-task1-v0')) "
            "to find its dataset; pass dataset=<name, path or arrays> for other envs"
        )
    parts = env_id.split("-")
    if "singletask" not in parts:
        raise DatasetError(
            f"env {env_id!r} is not an OGBench single-task env, so no dataset can be inferred: pass "
            "dataset=<OGBench name, .npz/.h5 path, OfflineDataset or dict of arrays> (CFQL learns offline), or "
            "call model.set_dataset(...) before learn()"
        )
    pos = parts.index("singletask")
    if parts[pos - 1] in ("play", "noisy", "stitch", "navigate", "explore"):
        return env_id  # already a dataset name
    return "-".join(parts[:pos] + [dataset_type] + parts[pos:])


def _val_path(path: Path) -> Path:
    for suffix in (".npz", ".h5", ".hdf5"):
        if path.name.endswith(suffix):
            return path.with_name(path.name[: -len(suffix)] + "-val" + suffix)
    return path.with_name(path.name + "-val")


def _is_ogbench_npz(path: Path) -> bool:
    with np.load(path, allow_pickle=False) as npz:
        return "rewards" not in npz.files and "qpos" in npz.files


def _h5_is_d4rl(path: Path) -> bool:
    import h5py

    from sb3_cfql.data.hdf5 import _is_d4rl_layout

    with h5py.File(path, "r") as h5:
        return _is_d4rl_layout(set(h5.keys()), dict(h5.attrs))


def load_any(
    dataset: Any,
    task_name: Optional[str],
    observation_space: Optional[spaces.Space] = None,
    action_space: Optional[spaces.Space] = None,
    success_timing: str = "post",
    want_val: bool = True,
) -> Tuple[OfflineDataset, Optional[OfflineDataset]]:
    """Load the train (and, when found, validation) split of ``dataset`` (see the module docstring)."""
    if isinstance(dataset, OfflineDataset):
        return dataset, None
    if isinstance(dataset, dict):
        from sb3_cfql.data.generic import load_offline_dataset

        return load_offline_dataset(dataset, observation_space=observation_space, action_space=action_space), None
    if dataset is None:
        dataset = dataset_name_for_env(task_name)
    if not isinstance(dataset, (str, os.PathLike)):
        raise TypeError(f"dataset must be None, a name, a path, an OfflineDataset or a dict of arrays; got {type(dataset)}")

    text = str(dataset)
    path = Path(os.path.expanduser(text))
    is_path = path.suffix in (".npz", ".h5", ".hdf5") or os.sep in text
    if not is_path:
        from sb3_cfql.data.ogbench_data import load_ogbench

        with warnings.catch_warnings():
            if not want_val:
                warnings.simplefilter("ignore")
            return load_ogbench(text, success_timing=success_timing)
    if not path.is_file():
        raise DatasetError(f"{path}: dataset file not found")
    val_path = _val_path(path)
    if path.suffix in (".h5", ".hdf5"):
        from sb3_cfql.data.hdf5 import load_h5_dataset

        # D4RL-layout files rescale their actions with the env's bounds; OGBench-layout files ignore it.
        spaces_only = None
        if observation_space is not None and action_space is not None:
            spaces_only = SimpleNamespace(observation_space=observation_space, action_space=action_space)

        def load(p: Path) -> OfflineDataset:
            if _h5_is_d4rl(p):
                return load_h5_dataset(p, env=spaces_only)
            return load_h5_dataset(p, env_name=task_name, success_timing=success_timing)

    elif _is_ogbench_npz(path):
        from sb3_cfql.data.ogbench_data import load_ogbench_dataset

        def load(p: Path) -> OfflineDataset:
            return load_ogbench_dataset(p, env_name=task_name, success_timing=success_timing)

    else:
        from sb3_cfql.data.generic import load_offline_dataset

        def load(p: Path) -> OfflineDataset:
            return load_offline_dataset(str(p), observation_space=observation_space, action_space=action_space)

    train = load(path)
    if not want_val:
        return train, None
    if not val_path.is_file():
        warnings.warn(f"Validation file {val_path} not found: training goes on without validation.", stacklevel=3)
        return train, None
    return train, load(val_path)


def make_offline_buffers(
    dataset: Any,
    val_dataset: Any,
    task_name: Optional[str],
    observation_space: spaces.Space,
    action_space: spaces.Space,
    device: Any = "auto",
    frame_stack: int = 1,
    success_timing: str = "post",
    storage_device: str = "cpu",
    confounder: Any = None,
    verbose: int = 0,
):
    """Load the data and build the train and validation :class:`OfflineReplayBuffer` s.

    :param confounder: applied in place to the loaded observations (see ``sb3_cfql.data.confounders``);
        the evaluation env must be wrapped with the same confounder (``sb3_cfql.make_env`` does it)
    """
    from sb3_cfql.data.buffer import OfflineReplayBuffer

    train, val = load_any(dataset, task_name, observation_space, action_space, success_timing, want_val=val_dataset is None)
    if val_dataset is not None:
        val, _ = load_any(val_dataset, task_name, observation_space, action_space, success_timing, want_val=False)
    if confounder is not None:
        from sb3_cfql.data.confounders import apply_confounder

        train = apply_confounder(train, confounder)
        if val is not None:
            val = apply_confounder(val, confounder)
    kwargs = dict(device=device, frame_stack=frame_stack, storage_device=storage_device)
    train_buffer = OfflineReplayBuffer(train, observation_space, action_space, **kwargs)
    val_buffer = OfflineReplayBuffer(val, observation_space, action_space, **kwargs) if val is not None else None
    if verbose >= 1:
        print(
            f"Offline data: {train.source} ({train.num_transitions} transitions)"
            + (f", validation {val.source} ({val.num_transitions})" if val is not None else ", no validation split")
        )
    return train_buffer, val_buffer
