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

from sb3_cfql.data.checks import (
    SUFFIX_KINDS,
    array_headers,
    check_dataset_fit,
    check_dataset_values,
    check_headers_fit,
    dataset_suffix,
    h5_headers,
    h5_keys_and_attrs,
    npz_headers,
    val_path,
)
from sb3_cfql.data.dataset import DatasetError, OfflineDataset
from sb3_cfql.data.formats import LoadOptions, format_for, load_file
from sb3_cfql.data.generic import load_offline_dataset
from sb3_cfql.data.ogbench_data import (
    DATASET_TYPES,
    dataset_env_id,
    dataset_folder,
    dataset_name_from_file,
    dataset_name_of,
    load_ogbench,
    parse_dataset_name,
)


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
    if parts[pos - 1] in DATASET_TYPES:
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
        check_dataset_values(dataset)
        return dataset, None
    if isinstance(dataset, dict):
        return load_offline_dataset(dataset, observation_space=observation_space, action_space=action_space), None
    if dataset is None:
        dataset = dataset_name_for_env(task_name)
    if not isinstance(dataset, (str, os.PathLike)):
        raise TypeError(
            f"dataset must be None, a name, a path, an OfflineDataset or a dict of arrays; got {type(dataset)}"
        )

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
        task_name=task_name,
        observation_space=observation_space,
        action_space=action_space,
        success_timing=success_timing,
    )
    train = load_file(path, options)
    if not want_val:
        return train, None
    val_file = val_path(path)
    if not val_file.is_file():
        warnings.warn(f"Validation file {val_file} not found: training goes on without validation.", stacklevel=3)
        return train, None
    return train, load_file(val_file, options)


#: The formats of the package whose arrays :func:`check_fit` knows (a registered format of the user's own is only
#: picked, its arrays are checked when it loads them).
_PACKAGE_FORMATS = {"ogbench-npz": "ogbench", "ogbench-h5": "ogbench", "generic-npz": "generic", "d4rl-h5": "generic"}


def _is_path(dataset: Any) -> bool:
    text = str(dataset)
    return isinstance(dataset, os.PathLike) or dataset_suffix(Path(text)) in SUFFIX_KINDS or os.sep in text


def _check_file_fit(
    path: Path, task_name: Optional[str], observation_space: Any, action_space: Any, frame_stack: int, confounder: Any
) -> None:
    fmt = format_for(path)  # exists, is the kind its suffix says, and a registered format reads its arrays
    layout = _PACKAGE_FORMATS.get(fmt.name)
    if layout is None:
        return
    is_zip = SUFFIX_KINDS[dataset_suffix(path)] == "zip"
    headers = npz_headers(path) if is_zip else h5_headers(path)
    check_headers_fit(headers, str(path), layout, observation_space, action_space, frame_stack)
    if layout == "ogbench":  # rewards are relabelled for a task: the env's, or the one the file's name gives
        name = task_name or dataset_name_from_file(path)
        if name is None and not is_zip:
            source_name = h5_keys_and_attrs(path)[1].get("source_name")
            name = dataset_name_from_file(Path(str(source_name))) if source_name else None
        if name is None or "singletask" not in dataset_env_id(name).split("-"):
            raise DatasetError(
                f"{path}: {name!r} is not a single-task name and the file has no 'rewards'; give a single-task "
                "env (or dataset name) such as 'cube-single-singletask-task1-v0' to compute rewards for that task"
            )
    frames = len(headers["observations"][0]) >= 4
    if frames and confounder is not None and SUFFIX_KINDS[dataset_suffix(path)] == "hdf5":
        from sb3_cfql.data.confounders import NoConfounder, get_confounder

        if not isinstance(get_confounder(confounder), NoConfounder):
            raise DatasetError(
                f"{path}: confounder {confounder!r} changes the frames in place, but the frames of an HDF5 file stay on "
                "disk (read per batch); use the .npz file, or load the frames into an OfflineDataset first"
            )


def check_fit(
    dataset: Any,
    task_name: Optional[str],
    observation_space: Any = None,
    action_space: Any = None,
    frame_stack: int = 1,
    confounder: Any = None,
    check_val: bool = True,
) -> None:
    """The checks a model's constructor runs on ``dataset=`` (or ``val_dataset=``), so that data that cannot fit
    the env fails there and not at ``learn`` (``docs/datasets.md``, "Checks at the boundary"). Nothing is loaded:

    - a path: the file exists, is the kind its suffix says and a format reads it; the arrays' headers (``.npy``
      headers of an ``.npz``, dataset shapes of an HDF5 file) give the keys, dtypes, row counts and shapes,
      checked against the spaces; so is the ``-val`` file beside it, when it exists (and ``check_val``: no
      ``val_dataset`` was given);
    - an OGBench name: it names a single-task dataset of a registered env; its file's headers, when the file is
      already in the dataset folder (a missing file is downloaded by ``learn``);
    - a dict of arrays or an ``OfflineDataset``: the shapes and dtypes of its arrays;
    - ``None``: nothing (``learn`` finds the dataset of the env's task, or says why it cannot).

    The values (NaN/inf, action bounds, 0/1 flags, checksums) are checked when ``learn`` loads the data.

    :raises DatasetError: naming the file, the key and what was expected
    """
    if dataset is None:
        return
    if isinstance(dataset, OfflineDataset):
        check_dataset_fit(dataset, observation_space, action_space, frame_stack)
        return
    if isinstance(dataset, dict):
        check_headers_fit(array_headers(dataset), "<arrays>", "generic", observation_space, action_space, frame_stack)
        return
    if not isinstance(dataset, (str, os.PathLike)):
        raise TypeError(
            f"dataset must be None, a name, a path, an OfflineDataset or a dict of arrays; got {type(dataset)}"
        )
    if _is_path(dataset):
        path = Path(os.path.expanduser(str(dataset)))
        if not path.is_file():
            raise DatasetError(f"{path}: dataset file not found")
        _check_file_fit(path, task_name, observation_space, action_space, frame_stack, confounder)
        if check_val and val_path(path).is_file():
            _check_file_fit(val_path(path), task_name, observation_space, action_space, frame_stack, confounder)
        return
    name = str(dataset)
    env_id = dataset_env_id(name)
    if env_id == name:
        if "singletask" in name.split("-"):
            raise DatasetError(
                f"{name!r} is an env id, not a dataset name: the OGBench dataset of this task is "
                f"{dataset_name_for_env(name)!r} (dataset=None finds it for a model of that env)"
            )
        raise DatasetError(
            f"{name!r} is an env id, not a dataset name; name a single-task OGBench dataset such as "
            f"{dataset_name_of(name, 'play').rsplit('-', 1)[0] + '-singletask-task1-' + name.rsplit('-', 1)[-1]!r}"
        )
    if "singletask" not in env_id.split("-"):
        raise DatasetError(
            f"OGBench dataset {name!r} is goal-conditioned: its files hold no rewards, and offline learning needs a task's; "
            f"name a single-task dataset such as {name.rsplit('-', 1)[0] + '-singletask-task1-' + name.rsplit('-', 1)[-1]!r}"
        )
    stem = parse_dataset_name(name)[1]
    folder = dataset_folder()
    for file in (folder / f"{stem}.npz", folder / f"{stem}-val.npz") if check_val else (folder / f"{stem}.npz",):
        if file.is_file():
            check_headers_fit(npz_headers(file), str(file), "ogbench", observation_space, action_space, frame_stack)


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
        dataset,
        task_name,
        observation_space,
        action_space,
        success_timing,
        want_val=val_dataset is None,
        download=download,
    )
    if val_dataset is not None:
        val, _ = load_any(
            val_dataset, task_name, observation_space, action_space, success_timing, want_val=False, download=download
        )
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
