"""Load OGBench ``.npz`` datasets into the compact :class:`~sb3_cfql.data.dataset.OfflineDataset` layout.

OGBench files hold one row per environment step (``observations``, ``actions``, ``terminals``, ``qpos``,
``qvel`` and, for scene and puzzle, ``button_states``), with ``terminals == 1`` at the last row of each
episode. The transition leaving row ``t`` goes to row ``t + 1`` unless row ``t`` is terminal, so
``valids = 1 - terminals`` and next observations are read by index: frames are never copied.

Single-task rewards and masks come from OGBench's own ``ogbench.relabel_utils.relabel_dataset``, which
gives a per-row value computed from that row's ``qpos`` (the state ``s_t``). Which row is used for the
transition ``(s_t, a_t, s_{t+1})`` is the *success timing*:

- ``"post"`` (default): the value of row ``t + 1``, i.e. reward and mask are computed on ``s_{t+1}``.
  This is what ogbench 1.1 did, what the FQL and CFQL papers used, and the environments' own default.
- ``"pre"``: the value of row ``t`` (computed on ``s_t``), as ogbench >= 1.2's regular loader does.

Use the same timing for the data and the evaluation environment (see :func:`sb3_cfql.common.env_util.make_ogbench_env`).

A dataset named but missing from the dataset folder is downloaded there with OGBench's own
``ogbench.download_datasets`` (train and ``-val`` files, with its progress bar), as
``ogbench.make_env_and_datasets`` does. ``download=False`` (or ``SB3_CFQL_DOWNLOAD=0`` in the environment)
turns this off. When the download fails (offline machine, server unreachable) the error names the file and
the folder, and gives the command that generates the data locally (``python -m sb3_cfql.data.generate``).
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Optional, Tuple, Union

import gymnasium
import numpy as np

from sb3_cfql.data.checks import (  # noqa: F401  (ACTION_CLIP: re-exported for the package's users)
    ACTION_CLIP,
    NPZ_READ_ERRORS,
    check_dtype,
    check_finite,
    check_values,
    open_npz,
    policy_actions,
    read_npz_member,
    val_path,
)
from sb3_cfql.data.dataset import DatasetError, OfflineDataset

DEFAULT_DATASET_DIR = "~/.ogbench/data"  # unless $OGBENCH_DATA_DIR is set (read at each call)
#: Environment variable that turns the automatic download of missing OGBench files off ("0", "false", "no").
DOWNLOAD_ENV = "SB3_CFQL_DOWNLOAD"


def default_dataset_dir() -> str:
    """OGBench's dataset folder: ``$OGBENCH_DATA_DIR`` (read now, not at import) or ``~/.ogbench/data``."""
    return os.environ.get("OGBENCH_DATA_DIR", DEFAULT_DATASET_DIR)


def dataset_folder(dataset_dir: Optional[Union[str, Path]] = None) -> Path:
    """``dataset_dir`` (or :func:`default_dataset_dir` when ``None``) as an expanded path."""
    return Path(os.path.expanduser(str(dataset_dir if dataset_dir is not None else default_dataset_dir())))


_SUCCESS_TIMINGS = ("pre", "post")
_VERSION_RE = re.compile(r"^v\d+$")
_TASK_RE = re.compile(r"^task(\d+)$")


def parse_dataset_name(name: str) -> Tuple[str, str, Optional[int], bool]:
    """Split an OGBench dataset name into the environment id and the file stem, as OGBench does.

    ``visual-cube-single-play-singletask-task1-v0`` gives env ``visual-cube-single-singletask-task1-v0``,
    file ``visual-cube-single-play-v0``, task 1, visual. A single-task name without ``taskN``
    (``cube-single-play-singletask-v0``) uses the environment's default task (task ``None``).
    A goal-conditioned name (``cube-single-play-v0``) gives env ``cube-single-v0`` and task ``None``.

    :param name: OGBench dataset name.
    :return: ``(env_name, file_stem, task_id or None, is_visual)``
    :raises DatasetError: (a ``ValueError``) for a name of another form
    """
    if not isinstance(name, str) or not name:
        raise DatasetError(
            f"Expected an OGBench dataset name such as 'cube-single-play-singletask-task1-v0', got {name!r}"
        )
    splits = name.split("-")
    if len(splits) < 3 or not _VERSION_RE.match(splits[-1]):
        raise DatasetError(
            f"{name!r} is not an OGBench dataset name: expected '<env>-<dataset type>[-singletask[-taskN]]-v<k>', "
            "e.g. 'cube-single-play-singletask-task1-v0'"
        )
    if "oraclerep" in splits:
        raise DatasetError(
            f"{name!r}: 'oraclerep' datasets (goal-conditioned, oracle representations) are not supported"
        )
    is_visual = splits[0] == "visual"
    if "singletask" in splits:
        pos = splits.index("singletask")
        if pos < 2:
            raise DatasetError(
                f"{name!r}: expected '<env>-<dataset type>-singletask...', found no dataset type before 'singletask'"
            )
        middle = splits[pos + 1 : -1]
        task_id = None
        if middle:
            match = _TASK_RE.match(middle[0]) if len(middle) == 1 else None
            if match is None:
                raise DatasetError(f"{name!r}: expected 'taskN' (or nothing) between 'singletask' and the version")
            task_id = int(match.group(1))
        env_name = "-".join(splits[: pos - 1] + splits[pos:])
        file_stem = "-".join(splits[:pos] + splits[-1:])
        return env_name, file_stem, task_id, is_visual
    env_name = "-".join(splits[:-2] + splits[-1:])
    return env_name, name, None, is_visual


def is_registered_env(name: str) -> bool:
    """Whether ``name`` is a registered Gymnasium id (OGBench's ids included: importing ogbench registers them)."""
    import gymnasium
    import ogbench  # noqa: F401  (registers the OGBench environments)

    return name in gymnasium.registry


class UnknownEnvError(ValueError, gymnasium.error.NameNotFound):
    """An env id (or dataset name given for an env) that names no registered environment.

    A ``ValueError``, and gymnasium's ``NameNotFound`` (what ``gymnasium.make`` raises for an unknown id), so that
    code catching either keeps working. The message names the id as typed and the closest valid ids.
    """


def is_ogbench_env(name: str) -> bool:
    """Whether ``name`` is the id of an environment registered by OGBench."""
    import gymnasium

    if not is_registered_env(name):
        return False
    entry_point = gymnasium.registry[name].entry_point
    return isinstance(entry_point, str) and entry_point.split(".")[0] == "ogbench"


def ogbench_env_ids() -> Tuple[str, ...]:
    """The ids of every environment OGBench registers (goal-conditioned and single-task)."""
    import gymnasium

    is_registered_env("")  # imports ogbench, which registers them
    return tuple(name for name in gymnasium.registry if is_ogbench_env(name))


#: OGBench's dataset types (the word before ``singletask``, or before the version of a goal-conditioned name).
DATASET_TYPES = ("play", "noisy", "stitch", "navigate", "explore")


def _dataset_type(name: str) -> Optional[str]:
    """The dataset type of a parsable dataset name (``play`` in ``cube-single-play-singletask-task1-v0``)."""
    splits = name.split("-")
    if "singletask" in splits:
        pos = splits.index("singletask")
        return splits[pos - 1] if pos >= 2 else None
    return splits[-2] if len(splits) >= 3 else None


def dataset_name_of(env_id: str, dataset_type: str) -> str:
    """The dataset name of an env id for a dataset type (``cube-single-singletask-task1-v0``, ``play`` ->
    ``cube-single-play-singletask-task1-v0``; ``cube-single-v0`` -> ``cube-single-play-v0``)."""
    splits = env_id.split("-")
    pos = splits.index("singletask") if "singletask" in splits else len(splits) - 1
    return "-".join(splits[:pos] + [dataset_type] + splits[pos:])


def closest_names(name: str, candidates: Any, n: int = 3) -> Tuple[str, ...]:
    """The ``n`` candidates closest to ``name`` (``difflib``), best first."""
    import difflib

    return tuple(difflib.get_close_matches(str(name), list(candidates), n=n, cutoff=0.6))


def _suggestions(name: str, dataset_names: bool) -> str:
    """``"; closest valid ...: 'a', 'b'"`` for an unknown env id (``dataset_names=False``) or dataset name."""
    ids = ogbench_env_ids()
    if dataset_names:
        env_name: Optional[str]
        dataset_type: Optional[str]
        try:
            env_name = parse_dataset_name(name)[0]
            dataset_type = _dataset_type(name)
        except ValueError:
            env_name = dataset_type = None
        if env_name is not None and dataset_type in DATASET_TYPES:
            close = tuple(dataset_name_of(env_id, dataset_type) for env_id in closest_names(env_name, ids))
        else:
            close = closest_names(name, [dataset_name_of(env_id, "play") for env_id in ids if "singletask" in env_id])
        what, example = "dataset names", "'cube-single-play-singletask-task1-v0'"
    else:
        import gymnasium

        close = closest_names(name, ids) or closest_names(name, gymnasium.registry)
        what, example = "env ids", "'cube-single-singletask-task1-v0'"
    if close:
        return f"; closest valid {what}: " + ", ".join(repr(c) for c in close)
    return f"; valid {what} look like {example}"


def ogbench_env_id(name: str) -> str:
    """The gymnasium id of the environment for an OGBench dataset name or environment id.

    :param name: dataset name (``cube-single-play-singletask-task1-v0``) or env id (``cube-single-singletask-task1-v0``)
    :return: the registered environment id
    :raises UnknownEnvError: naming ``name`` as given and the closest valid ids
    """
    if not isinstance(name, str) or not name:
        raise UnknownEnvError(f"expected an OGBench env id such as 'cube-single-singletask-task1-v0', got {name!r}")
    if is_registered_env(name):
        return name
    try:
        env_name: Optional[str] = parse_dataset_name(name)[0]
    except ValueError:
        env_name = None
    if env_name is None or not is_registered_env(env_name):
        raise UnknownEnvError(
            f"{name!r} is not registered (by gymnasium or ogbench): it is neither an env id nor the dataset name of a "
            "registered env"
            + _suggestions(name, dataset_names=env_name is not None and _dataset_type(name) in DATASET_TYPES)
        )
    return env_name


def dataset_env_id(name: str) -> str:
    """The env id of an OGBench dataset name, checked without any file access.

    :param name: dataset name (``cube-single-play-singletask-task1-v0``) or env id
    :return: the registered environment id
    :raises DatasetError: naming ``name`` and the closest valid dataset names (never gymnasium's ``NameNotFound``)
    """
    if not isinstance(name, str) or not name:
        raise DatasetError(
            f"expected an OGBench dataset name such as 'cube-single-play-singletask-task1-v0', got {name!r}"
        )
    if is_registered_env(name):
        return name
    env_name = parse_dataset_name(name)[0]  # DatasetError for a malformed name
    if not is_registered_env(env_name):
        raise DatasetError(
            f"OGBench dataset {name!r}: no registered OGBench environment {env_name!r} has this dataset"
            + _suggestions(name, dataset_names=True)
        )
    return env_name


def make_single_task_env(name: str, **env_kwargs: Any):
    """Build the OGBench environment of a dataset name or env id (no file access, no download).

    :param name: dataset name or environment id
    :param env_kwargs: passed to the environment (e.g. ``success_timing``)
    :return: the gymnasium environment
    :raises DatasetError: for a name that is no OGBench dataset or env (with the closest valid names)
    """
    import gymnasium
    import ogbench

    dataset_env_id(name)
    if is_registered_env(name):
        return gymnasium.make(name, **env_kwargs)
    return ogbench.make_env_and_datasets(name, env_only=True, **env_kwargs)


def download_enabled(download: Optional[bool] = None) -> bool:
    """Whether missing OGBench files are downloaded: ``download`` when given, else ``$SB3_CFQL_DOWNLOAD``
    (default on; ``0``, ``false``, ``no`` or ``off`` turn it off)."""
    if download is not None:
        return bool(download)
    return os.environ.get(DOWNLOAD_ENV, "1").strip().lower() not in ("0", "false", "no", "off")


def _generate_command(file_stem: str, folder: Path) -> str:
    splits = file_stem.split("-")
    pixels = splits[0] == "visual"
    family = "-".join(splits[1 if pixels else 0 : -2]) or file_stem
    dataset_type = splits[-2] if len(splits) >= 3 else "play"
    return (
        f"python -m sb3_cfql.data.generate --env {family} --dataset-type {dataset_type}"
        + (" --pixels" if pixels else "")
        + f" --out {folder}"
    )


def _file_stem(path: Path) -> str:
    stem = path.name[: -len(".npz")] if path.name.endswith(".npz") else path.name
    return stem[: -len("-val")] if stem.endswith("-val") else stem


def _missing_file_error(path: Path, name: str, split: str) -> DatasetError:
    """The dataset is missing and downloading is off."""
    stem = _file_stem(path)
    return DatasetError(
        f"OGBench dataset {name!r} ({split} split) not found: looked for {path}. Automatic download is off "
        f"(download=False or {DOWNLOAD_ENV}=0). Download it with `ogbench.download_datasets([{stem!r}], "
        f"dataset_dir={str(path.parent)!r})`, or generate it locally with `{_generate_command(stem, path.parent)}` "
        "(see its --help), or set OGBENCH_DATA_DIR / pass dataset_dir to the folder that holds it."
    )


def _download_failed_error(path: Path, name: str, split: str, url: str, error: BaseException) -> DatasetError:
    stem = _file_stem(path)
    return DatasetError(
        f"OGBench dataset {name!r} ({split} split): {path.name} is not in {path.parent}, and downloading it "
        f"with ogbench.download_datasets from {url} failed ({type(error).__name__}: {error}). If this machine "
        "is offline or the server is unreachable, generate the data locally with "
        f"`{_generate_command(stem, path.parent)}` (see its --help), or download the files on a machine with "
        f"network access and copy them into {path.parent} (or set OGBENCH_DATA_DIR / pass dataset_dir)."
    )


def download_dataset(name: str, dataset_dir: Optional[Union[str, Path]] = None, split: str = "train") -> Path:
    """Download the missing files of an OGBench dataset (train and ``-val``) into the dataset folder with
    OGBench's own ``ogbench.download_datasets`` (files already there are kept).

    :param name: OGBench dataset name (the task part is dropped: one file serves all tasks)
    :param dataset_dir: folder of the files (default ``$OGBENCH_DATA_DIR`` or ``~/.ogbench/data``)
    :param split: the split the caller needs (``"train"`` or ``"val"``), checked to exist afterwards
    :return: the path of that split's file
    """
    import ogbench
    import ogbench.utils

    _, file_stem, _, _ = parse_dataset_name(name)
    folder = dataset_folder(dataset_dir)
    path = folder / (file_stem + ("-val" if split == "val" else "") + ".npz")
    url = f"{ogbench.utils.DATASET_URL}/{path.name}"
    try:
        ogbench.download_datasets([file_stem], dataset_dir=str(folder))
    except Exception as error:  # URLError, HTTPError, timeouts, OSError (folder not writable), ...
        for partial in (file_stem + ".npz.tmp", file_stem + "-val.npz.tmp"):  # what OGBench leaves behind
            (folder / partial).unlink(missing_ok=True)
        raise _download_failed_error(path, name, split, url, error) from error
    if not path.is_file():
        raise _download_failed_error(path, name, split, url, FileNotFoundError(f"{path} was not written"))
    return path


def resolve_dataset_path(
    name: str, dataset_dir: Optional[Union[str, Path]] = None, split: str = "train", download: Optional[bool] = None
) -> Path:
    """Path of an OGBench dataset file, downloaded when missing (see :func:`download_dataset`).

    :param name: OGBench dataset name (the task part is dropped: one file serves all tasks)
    :param dataset_dir: folder of the files (default ``$OGBENCH_DATA_DIR`` or ``~/.ogbench/data``)
    :param split: ``"train"`` (``NAME.npz``) or ``"val"`` (``NAME-val.npz``)
    :param download: download a missing file (``None``: ``$SB3_CFQL_DOWNLOAD``, default on)
    :return: the path of the existing file
    """
    if split not in ("train", "val"):
        raise ValueError(f"split must be 'train' or 'val', got {split!r}")
    _, file_stem, _, _ = parse_dataset_name(name)
    dataset_env_id(name)  # an unknown name is named, with the closest valid ones, before any download
    folder = dataset_folder(dataset_dir)
    path = folder / (file_stem + ("-val" if split == "val" else "") + ".npz")
    if not path.is_file():
        if not download_enabled(download):
            raise _missing_file_error(path, name, split)
        download_dataset(name, dataset_dir, split)
    return path


def _read_small(raw: Mapping, key: str, source: str) -> np.ndarray:
    if key not in raw:
        raise DatasetError(f"{source}: missing key {key!r} (keys present: {sorted(raw.keys())})")
    return np.asarray(raw[key][()])


def _check_observations(observations: Any, n: int, env: Any, source: str) -> bool:
    """Validate the observation array without reading it whole; return whether it holds pixels."""
    shape = tuple(getattr(observations, "shape", ()))
    dtype = np.dtype(getattr(observations, "dtype", np.float64))
    if len(shape) == 0 or shape[0] != n:
        raise DatasetError(f"{source}: key 'observations' has shape {shape}; expected {n} rows (as many as 'actions')")
    is_pixels = len(shape) == 4
    if is_pixels:
        if dtype != np.uint8 or shape[-1] not in (1, 3):
            raise DatasetError(
                f"{source}: key 'observations' is {dtype} {shape}; pixel observations must be uint8 (N, H, W, C) "
                "with C = 3 (or 1)"
            )
    elif len(shape) == 2:
        if not np.issubdtype(dtype, np.floating):
            raise DatasetError(
                f"{source}: key 'observations' is {dtype}; state observations must be float (N, obs_dim)"
            )
    else:
        raise DatasetError(
            f"{source}: key 'observations' has shape {shape}; expected (N, obs_dim) float states or (N, H, W, C) uint8 pixels"
        )
    if env is not None:
        space = env.observation_space
        if tuple(space.shape) != shape[1:]:
            raise DatasetError(
                f"{source}: observations have shape {shape[1:]} per row but the environment's observation space is "
                f"{space} (wrong dataset for this environment?)"
            )
        if is_pixels != (np.dtype(space.dtype) == np.uint8):
            raise DatasetError(f"{source}: observations are {dtype} but the environment's observation space is {space}")
    if not is_pixels:
        check_finite(observations, source, "observations")
    return is_pixels


#: The simulator-state arrays of an OGBench file and the kind of numbers each must hold (``qpos`` decides the
#: relabelled rewards: a NaN there would silently score the row as a failure).
STATE_KEYS = {"qpos": "float", "qvel": "float", "button_states": "number"}


def _state_arrays(raw: Mapping, n: int, source: str) -> dict:
    """The arrays of :data:`STATE_KEYS` present in ``raw``, each checked (dtype, ``n`` rows, finite)."""
    states = {}
    for key, kind in STATE_KEYS.items():
        if key in raw:
            value = _read_small(raw, key, source)
            check_values(value, source, key, kind, rows=n)
            states[key] = value
    return states


def _single_task_rewards(
    raw: Mapping, env_name: str, env: Any, n: int, source: str, success_timing: str, states: Optional[dict] = None
) -> Tuple[np.ndarray, np.ndarray, dict]:
    from ogbench.relabel_utils import relabel_dataset

    states = _state_arrays(raw, n, source) if states is None else states
    info = {key: states[key] for key in ("qpos", "button_states") if key in states}
    if "qpos" not in info:
        raise DatasetError(
            f"{source}: missing key 'qpos', needed to compute single-task rewards (keys: {sorted(raw.keys())})"
        )
    env_id = dataset_env_id(env_name)
    if ("scene" in env_id or "puzzle" in env_id) and "button_states" not in info:
        raise DatasetError(f"{source}: missing key 'button_states', needed to compute {env_id} rewards")
    if env is None:
        env = make_single_task_env(env_name)
    if getattr(env.unwrapped, "_reward_task_id", None) is None:
        raise DatasetError(
            f"{source}: environment {env_id!r} is not a single-task environment; rewards cannot be computed"
        )
    relabelled = dict(info)
    relabel_dataset(env_id, env, relabelled)
    rewards, masks = relabelled["rewards"], relabelled["masks"]
    if success_timing == "post":
        # The transition leaving row t is scored on s_{t+1} = row t + 1. The last row has no successor
        # (it is never a valid transition): keep its own value.
        rewards = np.concatenate([rewards[1:], rewards[-1:]])
        masks = np.concatenate([masks[1:], masks[-1:]])
    return rewards.astype(np.float32), masks.astype(np.float32), info


def ogbench_dataset_from_arrays(
    raw: Mapping,
    env_name: Optional[str],
    source: str,
    env: Any = None,
    success_timing: str = "post",
    keep_info: bool = False,
    action_space: Any = None,
) -> OfflineDataset:
    """Validate raw OGBench arrays and build the compact :class:`OfflineDataset` (frames are not copied).

    :param raw: mapping with ``observations``, ``actions``, ``terminals`` and ``qpos`` (+ ``button_states``),
        as numpy arrays or lazily read arrays (h5py datasets): ``observations`` is never read whole,
        except to check state observations for NaN/inf chunk by chunk.
        If it holds ``rewards`` (and optionally ``masks``, default 1), these are used instead of relabelling.
    :param env_name: OGBench single-task dataset name or env id that defines the task
        (``cube-single-play-singletask-task1-v0``); may be ``None`` when ``raw`` holds rewards.
    :param source: where the arrays come from (a path), used in error messages
    :param env: the environment used to check observation shapes and to relabel rewards;
        built from ``env_name`` when needed and not given
    :param success_timing: ``"post"`` (reward/mask of the transition leaving row t computed on row t + 1,
        as in ogbench 1.1 and the papers) or ``"pre"`` (on row t, as ogbench >= 1.2's loader)
    :param keep_info: keep ``qpos`` / ``button_states`` in ``dataset.info``
    :param action_space: the Box the actions must lie in (rescaled from it to [-1, 1], rejected outside it,
        as every loader does: ``sb3_cfql.data.checks.policy_actions``); default: the env's, else [-1, 1]
    :return: the dataset
    """
    if success_timing not in _SUCCESS_TIMINGS:
        raise ValueError(f"success_timing must be 'pre' or 'post', got {success_timing!r}")
    source = str(source)
    if "observations" not in raw:
        raise DatasetError(f"{source}: missing key 'observations' (keys present: {sorted(raw.keys())})")

    actions = _read_small(raw, "actions", source)
    if actions.ndim != 2 or not np.issubdtype(actions.dtype, np.floating):
        raise DatasetError(
            f"{source}: key 'actions' is {actions.dtype} {actions.shape}; expected float (N, action_dim)"
        )
    n = actions.shape[0]
    if n < 2:
        raise DatasetError(f"{source}: {n} rows; expected at least 2 (one transition)")

    terminals = _read_small(raw, "terminals", source)
    check_dtype(terminals, source, "terminals", "number")
    if terminals.shape != (n,):
        raise DatasetError(f"{source}: key 'terminals' has shape {terminals.shape}; expected ({n},) (one flag per row)")
    if not np.isin(terminals, (0, 1)).all():
        raise DatasetError(f"{source}: key 'terminals' must hold only 0 and 1")
    terminals = terminals.astype(bool)
    if not terminals[-1]:
        raise DatasetError(
            f"{source}: key 'terminals' is 0 at the last row; expected 1 (the file ends inside an episode)"
        )

    if env is None and env_name is not None:
        env = make_single_task_env(env_name)
    if action_space is None and env is not None:
        action_space = env.action_space
    actions = policy_actions(actions, action_space, source)
    observations = raw["observations"]
    is_pixels = _check_observations(observations, n, env, source)
    if isinstance(observations, np.ndarray) and not is_pixels and observations.dtype != np.float32:
        observations = observations.astype(np.float32)  # states only (small); frames are never copied

    info: dict = {}
    states = _state_arrays(raw, n, source)
    if "rewards" in raw:
        rewards, masks = _read_small(raw, "rewards", source), np.ones(n, np.float32)
        check_dtype(rewards, source, "rewards", "number")
        if "masks" in raw:
            masks = _read_small(raw, "masks", source)
            check_dtype(masks, source, "masks", "number")
        rewards, masks = rewards.astype(np.float32).reshape(-1), masks.astype(np.float32).reshape(-1)
        if rewards.shape != (n,) or masks.shape != (n,):
            raise DatasetError(
                f"{source}: keys 'rewards'/'masks' have shapes {rewards.shape}/{masks.shape}; expected ({n},)"
            )
        check_finite(rewards, source, "rewards")
        check_finite(masks, source, "masks")
    else:
        if env_name is None or "singletask" not in dataset_env_id(env_name).split("-"):
            raise DatasetError(
                f"{source}: {env_name!r} is not a single-task name and the file has no 'rewards'; give a single-task "
                "dataset name such as 'cube-single-play-singletask-task1-v0' to compute rewards for that task"
            )
        rewards, masks, info = _single_task_rewards(raw, env_name, env, n, source, success_timing, states)
    return OfflineDataset(
        observations=observations,
        actions=actions,
        rewards=rewards,
        masks=masks,
        valids=~terminals,
        source=source,
        info=info if keep_info else {},
    )


def _looks_like_path(name_or_path: Union[str, Path]) -> bool:
    text = str(name_or_path)
    return isinstance(name_or_path, Path) or text.endswith(".npz") or os.sep in text


def dataset_name_from_file(path: Path) -> Optional[str]:
    """``cube-single-play-v0.npz`` -> ``cube-single-play-singletask-v0`` (default task), if it parses."""
    stem = path.name[: -len(".npz")] if path.name.endswith(".npz") else path.stem
    if stem.endswith("-val"):
        stem = stem[: -len("-val")]
    try:
        env_name, _, _, _ = parse_dataset_name(stem)
    except ValueError:
        return None
    if "singletask" in stem.split("-"):
        return stem
    splits = stem.split("-")
    candidate = "-".join(splits[:-1] + ["singletask", splits[-1]])
    try:
        return candidate if is_registered_env(parse_dataset_name(candidate)[0]) else None
    except ValueError:
        return None


class _CheckedNpz(Mapping):
    """An open ``.npz`` whose members are read with :func:`~sb3_cfql.data.checks.read_npz_member`
    (zip CRC checked, errors naming the file and the member)."""

    def __init__(self, npz: Any, path: Path):
        self._npz, self._path = npz, path

    def __getitem__(self, key: str) -> np.ndarray:
        if key not in self._npz.files:
            raise KeyError(key)
        return read_npz_member(self._npz, key, self._path)

    def __iter__(self):
        return iter(self._npz.files)

    def __len__(self) -> int:
        return len(self._npz.files)


def load_ogbench_dataset(
    name_or_path: Union[str, Path],
    dataset_dir: Optional[Union[str, Path]] = None,
    split: str = "train",
    env: Any = None,
    success_timing: str = "post",
    env_name: Optional[str] = None,
    keep_info: bool = False,
    download: Optional[bool] = None,
    action_space: Any = None,
) -> OfflineDataset:
    """Load one OGBench file (by dataset name or explicit ``.npz`` path) as an :class:`OfflineDataset`.

    :param name_or_path: single-task dataset name (``cube-single-play-singletask-task1-v0``) or a ``.npz`` path
    :param dataset_dir: folder of the files when a name is given (default ``$OGBENCH_DATA_DIR`` or ``~/.ogbench/data``)
    :param split: ``"train"`` or ``"val"`` (names only; a path is read as given)
    :param env: environment used for checks and relabelling (built from the name when ``None``)
    :param success_timing: ``"post"`` or ``"pre"`` (see the module docstring)
    :param env_name: dataset name or env id defining the task, for a path; when ``None`` it is inferred from an
        OGBench-like file name (``cube-single-play-v0.npz`` -> the environment's default task)
    :param keep_info: keep ``qpos`` / ``button_states`` in ``dataset.info``
    :param download: download a file named but missing (``None``: ``$SB3_CFQL_DOWNLOAD``, default on);
        a path is never downloaded
    :param action_space: the Box the actions must lie in (default: the env's)
    :return: the dataset
    """
    if _looks_like_path(name_or_path):
        path = Path(os.path.expanduser(str(name_or_path)))
        if env_name is None:
            env_name = dataset_name_from_file(path)
        if not path.is_file():
            raise DatasetError(
                f"{path}: file not found. Pass an OGBench dataset name instead of a path to download it into the "
                "dataset folder, generate a file with `python -m sb3_cfql.data.generate --env <family> ...`, or "
                "download it with `ogbench.download_datasets([...], dataset_dir=...)`."
            )
    else:
        path = resolve_dataset_path(str(name_or_path), dataset_dir, split, download=download)
        env_name = env_name or str(name_or_path)
    npz = open_npz(path)
    try:
        try:
            return ogbench_dataset_from_arrays(
                _CheckedNpz(npz, path),
                env_name,
                str(path),
                env=env,
                success_timing=success_timing,
                keep_info=keep_info,
                action_space=action_space,
            )
        except DatasetError:
            raise
        except NPZ_READ_ERRORS as error:
            raise DatasetError(
                f"{path}: cannot read the archive's arrays (truncated or corrupted?): {error}"
            ) from error
    finally:
        npz.close()


def load_ogbench(
    name: str,
    dataset_dir: Optional[Union[str, Path]] = None,
    path: Optional[Union[str, Path]] = None,
    env: Any = None,
    success_timing: str = "post",
    keep_info: bool = False,
    download: Optional[bool] = None,
    action_space: Any = None,
) -> Tuple[OfflineDataset, Optional[OfflineDataset]]:
    """Load the train and validation files of an OGBench single-task dataset.

    :param name: single-task dataset name (defines the task)
    :param dataset_dir: folder of the files (default ``$OGBENCH_DATA_DIR`` or ``~/.ogbench/data``)
    :param path: explicit train ``.npz`` path (its validation file is ``<path>-val.npz``)
    :param env: environment used for checks and relabelling (built once from ``name`` when ``None``)
    :param success_timing: ``"post"`` or ``"pre"`` (see the module docstring)
    :param keep_info: keep ``qpos`` / ``button_states`` in ``dataset.info``
    :param download: download missing files of a named dataset (``None``: ``$SB3_CFQL_DOWNLOAD``, default on)
    :param action_space: the Box the actions must lie in (default: the env's)
    :return: ``(train, val)``; ``val`` is ``None`` (with a warning) when the validation file is missing
    """
    if env is None:
        env = make_single_task_env(name)
    kwargs = dict(env=env, success_timing=success_timing, keep_info=keep_info, action_space=action_space)
    reason = "not found"
    if path is not None:
        train_path = Path(os.path.expanduser(str(path)))
        train = load_ogbench_dataset(train_path, env_name=name, **kwargs)
        val_file = val_path(train_path) if train_path.name.endswith(".npz") else None
    else:
        train = load_ogbench_dataset(name, dataset_dir=dataset_dir, split="train", download=download, **kwargs)
        val_file = dataset_folder(dataset_dir) / (parse_dataset_name(name)[1] + "-val.npz")
        if not val_file.is_file() and download_enabled(download):
            try:
                download_dataset(name, dataset_dir, split="val")
            except DatasetError as error:
                reason = f"not found and not downloaded ({error.__cause__})"
    if val_file is None or not val_file.is_file():
        warnings.warn(f"Validation file {val_file} {reason}: training goes on without validation.", stacklevel=2)
        return train, None
    return train, load_ogbench_dataset(val_file, env_name=name, **kwargs)
