"""Turn what a user passes as ``dataset=`` into offline replay buffers.

Accepted forms (``CFQL(..., dataset=...)``):

- ``None``: the OGBench dataset of the env's task (``cube-single-singletask-task1-v0`` reads
  ``cube-single-play-v0.npz`` from the OGBench folder, relabelled for task 1);
- an OGBench dataset name (``"visual-cube-double-play-singletask-task1-v0"``);
- a path: ``.npz`` (OGBench layout, or generic arrays with ``rewards``), ``.h5`` / ``.hdf5``
  (OGBench layout converted by ``sb3_cfql.data.hdf5``, or D4RL layout), read by the format that
  ``sb3_cfql.data.formats`` registers for it;
- an :class:`~sb3_cfql.data.dataset.OfflineDataset`, or a dict of arrays (generic data).

The validation split is the ``-val`` file beside the train file when it exists. An OGBench name whose
files are missing is downloaded into the dataset folder (see ``sb3_cfql.data.ogbench_data``).
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any, Optional, Tuple

from gymnasium import spaces

from sb3_cfql.data.checks import SUFFIX_KINDS, dataset_suffix, val_path
from sb3_cfql.data.dataset import DatasetError, OfflineDataset
from sb3_cfql.data.formats import LoadOptions, load_file
from sb3_cfql.data.generic import load_offline_dataset
from sb3_cfql.data.ogbench_data import load_ogbench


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


def load_any(
    dataset: Any,
    task_name: Optional[str],
    observation_space: Optional[spaces.Space] = None,
    action_space: Optional[spaces.Space] = None,
    success_timing: str = "post",
    want_val: bool = True,
    download: Optional[bool] = None,
) -> Tuple[OfflineDataset, Optional[OfflineDataset]]:
    """Load the train (and, when found, validation) split of ``dataset`` (see the module docstring).

    Files given by path are read by the format :func:`sb3_cfql.data.formats.format_for` picks; every
    format checks the actions against ``action_space`` the same way (rescaled from its bounds, rejected
    outside them).

    :param download: download a missing OGBench dataset given by name (``None``: ``$SB3_CFQL_DOWNLOAD``,
        default on)
    """
    if isinstance(dataset, OfflineDataset):
        return dataset, None
    if isinstance(dataset, dict):
        return load_offline_dataset(dataset, observation_space=observation_space, action_space=action_space), None
    if dataset is None:
        dataset = dataset_name_for_env(task_name)
    if not isinstance(dataset, (str, os.PathLike)):
        raise TypeError(f"dataset must be None, a name, a path, an OfflineDataset or a dict of arrays; got {type(dataset)}")

    text = str(dataset)
    path = Path(os.path.expanduser(text))
    is_path = isinstance(dataset, os.PathLike) or dataset_suffix(path) in SUFFIX_KINDS or os.sep in text
    if not is_path:
        with warnings.catch_warnings():
            if not want_val:
                warnings.simplefilter("ignore")
            return load_ogbench(text, success_timing=success_timing, download=download, action_space=action_space)
    if not path.is_file():
        raise DatasetError(f"{path}: dataset file not found")
    options = LoadOptions(
        task_name=task_name, observation_space=observation_space, action_space=action_space, success_timing=success_timing
    )
    train = load_file(path, options)
    if not want_val:
        return train, None
    val_file = val_path(path)
    if not val_file.is_file():
        warnings.warn(f"Validation file {val_file} not found: training goes on without validation.", stacklevel=3)
        return train, None
    return train, load_file(val_file, options)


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
    download: Optional[bool] = None,
):
    """Load the data and build the train and validation :class:`OfflineReplayBuffer` s.

    :param download: download missing OGBench files named by ``dataset`` (``None``: ``$SB3_CFQL_DOWNLOAD``)
    :param confounder: applied in place to the loaded observations (see ``sb3_cfql.data.confounders``);
        the evaluation env must be wrapped with the same confounder (``sb3_cfql.make_env`` does it)
    """
    from sb3_cfql.data.buffer import OfflineReplayBuffer

    train, val = load_any(
        dataset, task_name, observation_space, action_space, success_timing, want_val=val_dataset is None, download=download
    )
    if val_dataset is not None:
        val, _ = load_any(val_dataset, task_name, observation_space, action_space, success_timing, want_val=False, download=download)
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
