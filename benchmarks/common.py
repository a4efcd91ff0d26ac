"""Shared parts of the benchmark runner, sweep and report: hyperparameter files, run folders, datasets.

Hyperparameter files follow rl-baselines3-zoo's format: one YAML file per algorithm
(``benchmarks/hyperparams/cfql.yml``), top-level key = env id, values = ``n_timesteps``, ``policy``,
``policy_kwargs`` and the algorithm's keyword arguments, plus the benchmark keys of
:data:`RUNNER_DEFAULTS` that the runner reads itself. A key may carry a variant tag after ``@``
(``cube-single-singletask-task2-v0@hide-orientation``): the env is the part before ``@``, the whole key
names the run folder and the report's row.

``policy_kwargs`` is either a YAML mapping or rl-zoo's string form ``"dict(net_arch=[256, 256])"``; the
string is parsed with :mod:`ast` (keyword arguments must be literals), never evaluated.
"""

from __future__ import annotations

import ast
import inspect
import json
import os
import re
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

import yaml

HYPERPARAMS_DIR = Path(__file__).resolve().parent / "hyperparams"
ALGO_NAMES = ("cfql", "fql")
RESULT_FILE = "result.json"
EVALUATIONS_FILE = "evaluations.npz"

# Keys read by the runner (not passed to the algorithm), with their defaults.
RUNNER_DEFAULTS: Dict[str, Any] = {
    "n_timesteps": 1_000_000,
    "policy": "MlpPolicy",
    "policy_kwargs": None,
    "dataset_type": "play",  # OGBench dataset of the env's family: "play" or "noisy"
    "dataset": None,  # explicit dataset (OGBench name or path); overrides dataset_type
    "dataset_episodes": 1000,  # size of a dataset generated when the file is missing (OGBench: 1000)
    "dataset_episode_length": 1001,  # rows per generated episode (OGBench: 1001)
    "data_dir": None,  # dataset folder (default: $OGBENCH_DATA_DIR or ~/.ogbench/data)
    "confounder": None,  # preset name, pixel mode, or a mapping {type: state|pixel, ...}
    "eval_freq": 100_000,
    "n_eval_episodes": 50,
    "n_eval_envs": 10,
    "eval_env_kwargs": None,  # passed to sb3_cfql.make_env (e.g. max_episode_steps)
    "log_interval": 1000,
    "online_timesteps": 0,  # environment steps of online fine-tuning after the offline updates (0: offline only)
    "online_objective": None,  # learn_online's objective: "fql", "causal" or "balanced" (None: "fql")
}

# Algorithm constructor arguments the runner sets itself (never from a hyperparameter file).
_RESERVED_ALGO_ARGS = {"self", "policy", "env", "dataset", "val_dataset", "seed", "device", "verbose",
                       "tensorboard_log", "policy_kwargs", "_init_setup_model", "args", "kwargs"}

# Overrides of ``--smoke``: a few hundred updates of tiny networks on a tiny generated dataset.
SMOKE_OVERRIDES: Dict[str, Any] = {
    "n_timesteps": 200,
    "eval_freq": 100,
    "n_eval_episodes": 2,
    "n_eval_envs": 2,
    "batch_size": 32,
    "policy_kwargs": {"net_arch": [32, 32]},
    "dataset": None,
    "dataset_episodes": 3,
    "dataset_episode_length": 100,
    "eval_env_kwargs": {"max_episode_steps": 50},
    "log_interval": 50,
}
# ``--smoke`` caps an online phase at this many environment steps.
SMOKE_ONLINE_TIMESTEPS = 200


class HyperparamsError(ValueError):
    """A hyperparameter file or entry is missing or malformed."""


# ----------------------------------------------------------------------------------------- files
def hyperparams_path(algo: str, conf: Optional[str] = None) -> Path:
    """The YAML file of ``algo``: ``hyperparams/<algo>.yml``, ``hyperparams/<algo>_<conf>.yml`` for a
    configuration name (``--conf cpu``), or ``conf`` itself when it is a path to a ``.yml`` file."""
    algo = algo.lower()
    if conf is None:
        path = HYPERPARAMS_DIR / f"{algo}.yml"
    elif conf.endswith((".yml", ".yaml")) or os.sep in conf:
        path = Path(conf).expanduser()
    else:
        path = HYPERPARAMS_DIR / f"{algo}_{conf}.yml"
    if not path.is_file():
        known = sorted(p.name for p in HYPERPARAMS_DIR.glob("*.yml"))
        raise HyperparamsError(f"hyperparameter file {path} not found (files in {HYPERPARAMS_DIR}: {known})")
    return path


def read_hyperparams_file(path: Union[str, Path]) -> Dict[str, Dict[str, Any]]:
    """All entries of one file (env key -> mapping)."""
    with open(path) as f:
        data = yaml.safe_load(f) or {}
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise HyperparamsError(f"{path}: expected a mapping of env ids to mappings of hyperparameters")
    return data


def parse_policy_kwargs(value: Any, source: str = "policy_kwargs") -> Dict[str, Any]:
    """``policy_kwargs`` from a mapping or rl-zoo's string ``"dict(key=literal, ...)"`` (no code is run).

    :param value: ``None``, a mapping, or the string form
    :param source: where the value comes from, for error messages
    """
    if value is None:
        return {}
    if isinstance(value, dict):
        return dict(value)
    if not isinstance(value, str):
        raise HyperparamsError(f"{source}: policy_kwargs must be a mapping or a 'dict(...)' string, got {value!r}")
    try:
        node = ast.parse(value.strip(), mode="eval").body
    except SyntaxError as e:
        raise HyperparamsError(f"{source}: cannot parse policy_kwargs {value!r}: {e}") from e
    if isinstance(node, ast.Dict):
        try:
            return dict(ast.literal_eval(node))
        except ValueError as e:
            raise HyperparamsError(f"{source}: policy_kwargs {value!r} must hold literals only") from e
    if not (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "dict" and not node.args):
        raise HyperparamsError(f"{source}: policy_kwargs {value!r} must be of the form 'dict(key=value, ...)'")
    out: Dict[str, Any] = {}
    for kw in node.keywords:
        if kw.arg is None:
            raise HyperparamsError(f"{source}: '**' is not supported in policy_kwargs {value!r}")
        try:
            out[kw.arg] = ast.literal_eval(kw.value)
        except ValueError as e:
            raise HyperparamsError(
                f"{source}: policy_kwargs[{kw.arg!r}] in {value!r} is not a literal (numbers, strings, lists, dicts); "
                "classes such as activation functions cannot be set from a hyperparameter file"
            ) from e
    return out


def algo_arg_names() -> List[str]:
    """Keyword arguments of ``CFQL.__init__`` a hyperparameter file may set."""
    from sb3_cfql import CFQL

    params = inspect.signature(CFQL.__init__).parameters
    return sorted(n for n in params if n not in _RESERVED_ALGO_ARGS)


def split_env_key(key: str) -> Tuple[str, Optional[str]]:
    """``"env-id@tag"`` -> ``("env-id", "tag")``; a plain env id -> ``(env_id, None)``."""
    env_id, _, tag = key.partition("@")
    return env_id, (tag or None)


def load_hyperparams(algo: str, env_key: str, conf: Optional[str] = None) -> Dict[str, Any]:
    """The hyperparameters of one entry, with runner defaults filled in and ``policy_kwargs`` parsed.

    Raises :class:`HyperparamsError` naming the file and the known ids when ``env_key`` has no entry,
    and naming the keys when an entry holds keys that are neither runner keys nor algorithm arguments.
    """
    path = hyperparams_path(algo, conf)
    entries = read_hyperparams_file(path)
    if env_key not in entries:
        raise HyperparamsError(
            f"{env_key!r} has no entry in {path}. Known ids ({len(entries)}): {', '.join(sorted(entries))}"
        )
    cfg = {**RUNNER_DEFAULTS, **entries[env_key]}
    validate_hyperparams(cfg, f"{path} [{env_key}]")
    cfg["policy_kwargs"] = parse_policy_kwargs(cfg.get("policy_kwargs"), f"{path} [{env_key}]")
    cfg["n_timesteps"] = int(float(cfg["n_timesteps"]))
    return cfg


def validate_hyperparams(cfg: Dict[str, Any], source: str) -> None:
    """Reject keys that are neither runner keys nor algorithm arguments (typos would be silently ignored)."""
    allowed = set(RUNNER_DEFAULTS) | set(algo_arg_names())
    unknown = sorted(set(cfg) - allowed)
    if unknown:
        raise HyperparamsError(
            f"{source}: unknown keys {unknown}. Runner keys: {sorted(RUNNER_DEFAULTS)}; algorithm arguments: {algo_arg_names()}"
        )


def algo_kwargs(cfg: Dict[str, Any]) -> Dict[str, Any]:
    """The entries of ``cfg`` that go to the algorithm's constructor."""
    return {k: v for k, v in cfg.items() if k not in RUNNER_DEFAULTS}


def make_confounder(spec: Any) -> Any:
    """A confounder from a preset name, a pixel mode, or a mapping ``{type: state|pixel, **kwargs}``
    (the fields of :class:`~sb3_cfql.data.confounders.StateConfounder` / ``PixelConfounder``)."""
    if spec is None or not isinstance(spec, dict):
        return spec
    from sb3_cfql.data.confounders import PixelConfounder, StateConfounder

    spec = dict(spec)
    kind = spec.pop("type", "state")
    classes = {"state": StateConfounder, "pixel": PixelConfounder}
    if kind not in classes:
        raise HyperparamsError(f"confounder type must be one of {sorted(classes)}, got {kind!r}")
    for key in ("hide", "noise_dims", "keys"):
        if key in spec and spec[key] is not None:
            spec[key] = tuple(spec[key])
    return classes[kind](**spec)


def confounder_label(spec: Any) -> str:
    """A short name of a confounder spec for logs and results."""
    if spec is None:
        return "none"
    if isinstance(spec, dict):
        return str(spec.get("name", spec.get("type", "custom")))
    return str(spec)


# ---------------------------------------------------------------------------------------- datasets
def family_of(env_id: str) -> str:
    """OGBench family of an env id: ``visual-cube-double-singletask-task1-v0`` -> ``cube-double``."""
    from sb3_cfql.data.generate import FAMILIES

    name = env_id[len("visual-"):] if env_id.startswith("visual-") else env_id
    for family in sorted(FAMILIES, key=len, reverse=True):
        if name.startswith(family + "-"):
            return family
    raise HyperparamsError(f"{env_id!r} is not an OGBench manipulation env; families: {sorted(FAMILIES)}")


def default_data_dir() -> Path:
    """OGBench's dataset folder: ``$OGBENCH_DATA_DIR`` or ``~/.ogbench/data`` (expanded)."""
    from sb3_cfql.data.ogbench_data import dataset_folder

    return dataset_folder()


def dataset_spec(env_id: str, cfg: Dict[str, Any], data_dir: Optional[Union[str, Path]] = None) -> Dict[str, Any]:
    """Where the dataset of a run lives and how to generate it when missing.

    Files of OGBench's official size (1000 episodes x 1001 rows) live in the data folder itself, under
    OGBench's name; smaller generated files go to a subfolder ``generated-<episodes>x<length>`` so that
    they are never mistaken for the official data.

    :return: dict with ``path`` (the train file), ``family``, ``pixels``, ``dataset_type``, ``episodes``,
        ``episode_length``, ``out_dir`` and ``generate`` (False for an explicit dataset)
    """
    from sb3_cfql.data.generate import dataset_name

    if cfg.get("dataset"):
        explicit = str(cfg["dataset"])
        return {"path": explicit, "generate": False}
    base = Path(data_dir or cfg.get("data_dir") or default_data_dir()).expanduser()
    family = family_of(env_id)
    pixels = env_id.startswith("visual-")
    episodes, length = int(cfg["dataset_episodes"]), int(cfg["dataset_episode_length"])
    out_dir = base if (episodes, length) == (1000, 1001) else base / f"generated-{episodes}x{length}"
    name = dataset_name(family, cfg["dataset_type"], pixels)
    return dict(
        path=str(out_dir / f"{name}.npz"),
        family=family,
        pixels=pixels,
        dataset_type=cfg["dataset_type"],
        episodes=episodes,
        episode_length=length,
        out_dir=str(out_dir),
        generate=True,
    )


def ensure_dataset(spec: Dict[str, Any], workers: int = 2, progress: bool = True) -> str:
    """The train file of ``spec``, generated first (with its ``-val`` file) when it does not exist."""
    path = spec["path"]
    if not spec.get("generate") or os.path.exists(path):
        return path
    from sb3_cfql.data.generate import generate_dataset

    print(
        f"[benchmarks] generating {path} ({spec['episodes']} episodes x {spec['episode_length']} rows, "
        f"{workers} workers)",
        flush=True,
    )
    train_path, _ = generate_dataset(
        spec["family"],
        dataset_type=spec["dataset_type"],
        episodes=spec["episodes"],
        pixels=spec["pixels"],
        episode_length=spec["episode_length"],
        workers=workers,
        out_dir=spec["out_dir"],
        progress=progress,
    )
    return train_path


# -------------------------------------------------------------------------------------- run folders
def run_dir(log_folder: Union[str, Path], algo: str, env_key: str, seed: int) -> Path:
    """rl-zoo's layout: ``<log_folder>/<algo>/<env>_<id>``, with the seed as the id (so a rerun finds it)."""
    return Path(log_folder) / algo.lower() / f"{env_key}_{int(seed)}"


_RUN_DIR_RE = re.compile(r"^(?P<key>.+)_(?P<seed>\d+)$")


def parse_run_dir(path: Union[str, Path]) -> Tuple[str, str, int]:
    """``logs/cfql/<env>_<seed>`` -> ``("cfql", "<env>", seed)``."""
    path = Path(path)
    match = _RUN_DIR_RE.match(path.name)
    if not match:
        raise ValueError(f"{path} is not a run folder named <env>_<seed>")
    return path.parent.name, match["key"], int(match["seed"])


def is_complete(path: Union[str, Path]) -> bool:
    """A run is complete when its ``result.json`` exists (it is written last, atomically)."""
    return (Path(path) / RESULT_FILE).is_file()


def write_json_atomic(path: Union[str, Path], data: Dict[str, Any]) -> None:
    """Write JSON to a temporary file in the same folder and rename it (readers never see half a file)."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, sort_keys=True, default=_json_default)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_yaml(path: Union[str, Path], data: Any) -> None:
    with open(path, "w") as f:
        yaml.safe_dump(_plain(data), f, sort_keys=True)


def _plain(value: Any) -> Any:
    """YAML/JSON-safe copy (tuples to lists, numpy scalars to Python, other objects to their repr)."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    try:
        import numpy as np

        if isinstance(value, np.generic):
            return value.item()
    except ImportError:  # pragma: no cover
        pass
    return repr(value)


def _json_default(value: Any) -> Any:
    return _plain(value)
