"""Generate OGBench manipulation datasets locally, the way OGBench collected its own.

OGBench's files are downloaded from a web server that machines without internet cannot reach;
this module rebuilds them on disk with the scripted experts shipped in the ``ogbench`` package
(``ogbench/manipspace/oracles``), following OGBench's ``data_gen_scripts/generate_manipspace.py``:

- the env is made with ``mode="data_collection"``, ``terminate_at_goal=False`` and
  ``max_episode_steps=episode_length`` (1001 for the official files);
- ``"play"`` datasets use the plan oracles (keyframe plans with temporally smoothed noise,
  noise 0.1, smoothing 0.5); ``"noisy"`` datasets use the Markov (closed-loop) oracles with
  Gaussian action noise of scale ``xi ~ U(0, 0.1)`` drawn once per episode (per action dim
  ``[xi, xi, xi, 3 xi, 10 xi]``) and a uniformly random action with probability 0.1
  (0.2 for puzzle);
- a new target is set after each finished subtask (``set_new_target``), the cube stacking
  probability is 0 for cube-single, ``U(0, 0.25)`` per episode for cube-double, 0.5 otherwise;
- scene episodes where the cube leaves the visible area are discarded and redone
  (OGBench's "health check");
- keys ``observations, actions, terminals, qpos, qvel`` (+ ``button_states`` for scene and
  puzzle), with ``qpos``/``qvel``/``button_states`` of the pre-action state of each row;
  dtypes float32 (uint8 frames for pixels), bool ``terminals`` (True at the last row of each
  episode), int64 ``button_states``.

The experts read privileged state from ``info`` (cube poses, targets), never the observation,
so a pixel dataset made this way carries the observation mismatch the CFQL paper studies.

Differences from OGBench's script (they do not change the data distribution): every episode
has its own seed (derived from ``seed``, the split and the episode index), so the files do
not depend on the number of worker processes; the validation file comes from its own seed
stream instead of the episodes after the training ones; random actions are drawn uniformly
from the seeded ``np.random`` stream (OGBench's ``action_space`` is rebuilt, unseeded, at each access).

Command line::

    python -m sb3_cfql.data.generate --env cube-single --dataset-type play --episodes 1000 \\
        --workers 2 --out ~/.ogbench/data
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import multiprocessing
import os
import sys
from typing import Any, Dict, Iterator, List, Optional, Sequence, Tuple

import numpy as np

from sb3_cfql.data.checks import write_npz
from sb3_cfql.data.ogbench_data import dataset_folder

FAMILIES: Dict[str, str] = {
    "cube-single": "cube-single-v0",
    "cube-double": "cube-double-v0",
    "scene": "scene-v0",
    "puzzle-3x3": "puzzle-3x3-v0",
    "puzzle-4x4": "puzzle-4x4-v0",
}
DATASET_TYPES = ("play", "noisy")
OFFICIAL_EPISODE_LENGTH = 1001

# OGBench's collection settings (generate_manipspace.py flags and its published commands).
PLAN_NOISE = 0.1
PLAN_NOISE_SMOOTHING = 0.5
MARKOV_NOISE = 0.1
MARKOV_MIN_NORM = 0.4
# Per-dimension factor of the Markov action noise (x, y, z, yaw, gripper).
MARKOV_NOISE_FACTORS = np.array([1.0, 1.0, 1.0, 3.0, 10.0])

_TRAIN_STREAM, _VAL_STREAM = 0, 1


def _ensure_gl() -> None:
    # MuJoCo picks its OpenGL backend at import time: set it before anything imports mujoco.
    os.environ.setdefault("MUJOCO_GL", "egl")


def default_data_dir() -> str:
    """OGBench's dataset folder: ``$OGBENCH_DATA_DIR`` or ``~/.ogbench/data`` (expanded)."""
    return str(dataset_folder())


def _check_family(family: str) -> str:
    if family.startswith("visual-"):
        family = family[len("visual-") :]
    if family.endswith("-v0"):
        family = family[: -len("-v0")]
    if family not in FAMILIES:
        raise ValueError(f"Unknown environment family {family!r}: expected one of {sorted(FAMILIES)}")
    return family


def dataset_name(family: str, dataset_type: str = "play", pixels: bool = False) -> str:
    """OGBench's dataset name, e.g. ``"visual-cube-single-play-v0"``.

    :param family: one of ``FAMILIES`` (``"cube-single"``, ``"scene"``, ...).
    :param dataset_type: ``"play"`` or ``"noisy"``.
    :param pixels: image observations (``visual-`` prefix).
    """
    family = _check_family(family)
    if dataset_type not in DATASET_TYPES:
        raise ValueError(f"Unknown dataset type {dataset_type!r}: expected one of {DATASET_TYPES}")
    return f"{'visual-' if pixels else ''}{family}-{dataset_type}-v0"


def random_action_probability(family: str, dataset_type: str) -> float:
    """Probability of a uniformly random action, as in OGBench's published commands."""
    if dataset_type == "play":
        return 0.0
    return 0.2 if _check_family(family).startswith("puzzle") else 0.1


def stack_probability(family: str) -> float:
    """Cube stacking probability of one episode (draws from ``np.random`` like OGBench)."""
    if family == "cube-single":
        return 0.0
    if family == "cube-double":
        return float(np.random.uniform(0.0, 0.25))
    return 0.5


def set_shadow_size(env: Any, shadow_size: int) -> None:
    """Change the shadow-map resolution of a (reset) OGBench MuJoCo env and rebuild its renderer.

    MuJoCo's default is 4096 (what OGBench rendered with); 1024 renders about 2x faster on a
    software renderer with nearly identical 64x64 images.

    :param env: an OGBench manipulation env (wrapped or not), already reset once.
    :param shadow_size: shadow map size in pixels.
    """
    base = env.unwrapped
    if getattr(base, "_model", None) is None:
        raise ValueError("set_shadow_size: reset the env before changing its render settings")
    base._model.vis.quality.shadowsize = int(shadow_size)
    if base._renderer is not None:
        base._renderer.close()
        base._renderer = None  # made again on the next render, with the new shadow map


def make_collection_env(
    family: str,
    pixels: bool = False,
    episode_length: int = OFFICIAL_EPISODE_LENGTH,
    shadow_size: Optional[int] = None,
) -> Any:
    """The env OGBench collects data in (``mode="data_collection"``, no termination at goal).

    :param family: one of ``FAMILIES``.
    :param pixels: render 64x64 frames as observations.
    :param episode_length: rows per episode (``max_episode_steps``).
    :param shadow_size: shadow map size for pixels (``None``: OGBench's default render settings).
    """
    _ensure_gl()
    import gymnasium
    import ogbench.manipspace  # noqa: F401  (registers the envs)

    env_id = ("visual-" if pixels else "") + FAMILIES[_check_family(family)]
    env = gymnasium.make(
        env_id,
        terminate_at_goal=False,
        mode="data_collection",
        max_episode_steps=int(episode_length),
    )
    if pixels and shadow_size is not None:
        env.reset(seed=0)
        set_shadow_size(env, shadow_size)
    return env


def make_oracles(env: Any, family: str, dataset_type: str) -> Dict[str, Any]:
    """OGBench's scripted experts for ``family``, keyed by ``info["privileged/target_task"]``.

    :param env: the collection env.
    :param family: one of ``FAMILIES``.
    :param dataset_type: ``"play"`` (plan oracles) or ``"noisy"`` (Markov oracles).
    """
    from ogbench.manipspace.oracles.markov.button_markov import ButtonMarkovOracle
    from ogbench.manipspace.oracles.markov.cube_markov import CubeMarkovOracle
    from ogbench.manipspace.oracles.markov.drawer_markov import DrawerMarkovOracle
    from ogbench.manipspace.oracles.markov.window_markov import WindowMarkovOracle
    from ogbench.manipspace.oracles.plan.button_plan import ButtonPlanOracle
    from ogbench.manipspace.oracles.plan.cube_plan import CubePlanOracle
    from ogbench.manipspace.oracles.plan.drawer_plan import DrawerPlanOracle
    from ogbench.manipspace.oracles.plan.window_plan import WindowPlanOracle

    family = _check_family(family)
    plan = dict(env=env, noise=PLAN_NOISE, noise_smoothing=PLAN_NOISE_SMOOTHING)
    markov = dict(env=env, min_norm=MARKOV_MIN_NORM)
    if dataset_type not in DATASET_TYPES:
        raise ValueError(f"Unknown dataset type {dataset_type!r}: expected one of {DATASET_TYPES}")
    if family.startswith("cube"):
        return {"cube": CubePlanOracle(**plan) if dataset_type == "play" else CubeMarkovOracle(**markov)}
    if family == "scene":
        if dataset_type == "play":
            return {
                "cube": CubePlanOracle(**plan),
                "button": ButtonPlanOracle(**plan),
                "drawer": DrawerPlanOracle(**plan),
                "window": WindowPlanOracle(**plan),
            }
        return {
            "cube": CubeMarkovOracle(max_step=100, **markov),
            "button": ButtonMarkovOracle(**markov),
            "drawer": DrawerMarkovOracle(**markov),
            "window": WindowMarkovOracle(**markov),
        }
    # Puzzle: only buttons, pressed with a closed gripper.
    if dataset_type == "play":
        return {"button": ButtonPlanOracle(gripper_always_closed=True, **plan)}
    return {"button": ButtonMarkovOracle(gripper_always_closed=True, **markov)}


def episode_seeds(seed: int, stream: int, episodes: int) -> List[int]:
    """One independent 32-bit seed per episode of a split (0: train, 1: validation).

    :param seed: the dataset's seed.
    :param stream: the split.
    :param episodes: number of episodes.
    """
    root = np.random.SeedSequence([int(seed), int(stream)])
    return [int(child.generate_state(1)[0]) for child in root.spawn(episodes)]


def _scene_episode_is_healthy(qpos: np.ndarray) -> bool:
    # OGBench's check: the cube stays visible unless it is inside the drawer.
    block_xyz = qpos[:, 14:17]
    if (block_xyz[:, 1] >= 0.29).any():
        return False
    too_far_left = (block_xyz[:, 1] <= -0.3) & ((block_xyz[:, 2] < 0.06) | (block_xyz[:, 2] > 0.08))
    return not too_far_left.any()


def collect_episode(
    env: Any,
    oracles: Dict[str, Any],
    family: str,
    dataset_type: str,
    seed: int,
) -> Dict[str, np.ndarray]:
    """Roll out one full collection episode (``max_episode_steps`` rows).

    Seeds ``np.random`` (the oracles' and OGBench's source of noise) and the env from ``seed``,
    so the episode depends on ``seed`` only.

    :param env: the collection env (:func:`make_collection_env`).
    :param oracles: :func:`make_oracles` of that env.
    :param family: one of ``FAMILIES``.
    :param dataset_type: ``"play"`` or ``"noisy"``.
    :param seed: the episode's seed.
    :return: arrays of the episode, keyed as in OGBench's files.
    """
    family = _check_family(family)
    p_random = random_action_probability(family, dataset_type)
    markov = dataset_type == "noisy"
    has_buttons = hasattr(env.unwrapped, "_cur_button_states")
    action_dim = int(np.prod(env.action_space.shape))
    np.random.seed(int(np.random.SeedSequence(seed).generate_state(1)[0]))
    reset_seed: Optional[int] = int(seed)

    while True:
        ob, info = env.reset(seed=reset_seed)
        reset_seed = None  # a redone (unhealthy) episode continues the same random streams
        p_stack = stack_probability(family)
        if markov:
            xi = np.random.uniform(0, MARKOV_NOISE)
        agent = oracles[info["privileged/target_task"]]
        agent.reset(ob, info)

        rows: Dict[str, list] = {k: [] for k in ("observations", "actions", "terminals", "qpos", "qvel")}
        if has_buttons:
            rows["button_states"] = []
        done = False
        while not done:
            if np.random.rand() < p_random:
                # Uniform in [-1, 1]^d like OGBench's action_space.sample(), but seeded (OGBench's
                # action_space property builds a new, unseeded Box at every access).
                action: np.ndarray = np.random.uniform(-1.0, 1.0, size=action_dim).astype(np.float32)
            else:
                action = np.asarray(agent.select_action(ob, info))
                if markov:
                    action = action + np.random.normal(0, xi * MARKOV_NOISE_FACTORS, action.shape)
            action = np.clip(action, -1, 1)
            next_ob, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
            if agent.done:
                agent_ob, agent_info = env.unwrapped.set_new_target(p_stack=p_stack)
                agent = oracles[agent_info["privileged/target_task"]]
                agent.reset(agent_ob, agent_info)
            rows["observations"].append(ob)
            rows["actions"].append(action)
            rows["terminals"].append(done)
            rows["qpos"].append(info["prev_qpos"])
            rows["qvel"].append(info["prev_qvel"])
            if has_buttons:
                rows["button_states"].append(info["prev_button_states"])
            ob = next_ob

        episode = {k: np.asarray(v, dtype=_dtype(k, v[0])) for k, v in rows.items()}
        if family != "scene" or _scene_episode_is_healthy(episode["qpos"]):
            return episode


def _dtype(key: str, first: Any) -> Any:
    # OGBench's dtypes.
    if key == "observations" and np.asarray(first).dtype == np.uint8:
        return np.uint8
    if key == "terminals":
        return bool
    if key == "button_states":
        return np.int64
    return np.float32


# Worker processes: one env per process, made once by the pool initializer.
_WORKER: Dict[str, Any] = {}


def _init_worker(family: str, dataset_type: str, pixels: bool, episode_length: int, shadow_size: Optional[int]) -> None:
    _ensure_gl()
    env = make_collection_env(family, pixels=pixels, episode_length=episode_length, shadow_size=shadow_size)
    _WORKER.update(env=env, oracles=make_oracles(env, family, dataset_type), family=family, dataset_type=dataset_type)


def _worker_episode(seed: int) -> Dict[str, np.ndarray]:
    return collect_episode(_WORKER["env"], _WORKER["oracles"], _WORKER["family"], _WORKER["dataset_type"], seed)


def collect_episodes(
    family: str,
    dataset_type: str,
    seeds: Sequence[int],
    pixels: bool = False,
    episode_length: int = OFFICIAL_EPISODE_LENGTH,
    workers: int = 1,
    shadow_size: Optional[int] = None,
    progress: bool = True,
    desc: str = "episodes",
) -> Dict[str, np.ndarray]:
    """Collect one episode per seed and lay them end to end, in seed order.

    :param family: one of ``FAMILIES``.
    :param dataset_type: ``"play"`` or ``"noisy"``.
    :param seeds: one seed per episode (:func:`episode_seeds`).
    :param pixels: image observations.
    :param episode_length: rows per episode.
    :param workers: worker processes (1: collect in this process).
    :param shadow_size: shadow map size for pixels (``None``: OGBench's default).
    :param progress: show a tqdm bar over episodes.
    :param desc: label of the progress bar.
    :return: concatenated arrays (``episode_length * len(seeds)`` rows).
    """
    from tqdm import tqdm

    if len(seeds) < 1:
        raise ValueError("collect_episodes: need at least one episode")
    if episode_length < 2:
        raise ValueError(f"episode_length must be >= 2 (one transition), got {episode_length}")
    args = (_check_family(family), dataset_type, bool(pixels), int(episode_length), shadow_size)
    bar = tqdm(total=len(seeds), desc=desc, unit="ep", disable=not progress, file=sys.stderr)
    out: Dict[str, np.ndarray] = {}

    def store(i: int, episode: Dict[str, np.ndarray]) -> None:
        # Preallocate on the first episode: every episode has exactly episode_length rows.
        if not out:
            for k, v in episode.items():
                out[k] = np.empty((len(seeds) * episode_length, *v.shape[1:]), dtype=v.dtype)
        for k, v in episode.items():
            out[k][i * episode_length : (i + 1) * episode_length] = v
        bar.update(1)

    try:
        if workers <= 1:
            rng_state = np.random.get_state()  # the oracles use the global generator: restore it after
            _init_worker(*args)
            try:
                for i, s in enumerate(seeds):
                    store(i, _worker_episode(s))
            finally:
                _WORKER.pop("env").close()
                _WORKER.clear()
                np.random.set_state(rng_state)
        else:
            _ensure_gl()  # inherited by the spawned workers before they import mujoco
            ctx = multiprocessing.get_context("spawn")
            with ctx.Pool(min(int(workers), len(seeds)), initializer=_init_worker, initargs=args) as pool:
                for i, episode in enumerate(pool.imap(_worker_episode, list(seeds), chunksize=1)):
                    store(i, episode)
    finally:
        bar.close()
    return out


def save_dataset(path: str, arrays: Dict[str, np.ndarray], format: str = "npz", compress: bool = True) -> str:
    """Write a dataset file atomically (through a temporary file, then renamed).

    :param path: destination file.
    :param arrays: arrays keyed as in OGBench's files.
    :param format: ``"npz"`` (OGBench's format) or ``"h5"``.
    :param compress: ``np.savez_compressed`` (as OGBench) instead of ``np.savez`` for npz.
    :return: ``path``.
    """
    path = os.fspath(path)
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    if format == "npz":
        write_npz(path, arrays, compress=compress)
    elif format == "h5":
        from sb3_cfql.data.hdf5 import save_h5

        save_h5(path, arrays)
    else:
        raise ValueError(f"save_dataset: unknown format {format!r}: expected 'npz' or 'h5'")
    return path


@contextlib.contextmanager
def output_lock(path: str) -> Iterator[None]:
    """Hold an exclusive ``fcntl.flock`` on ``path + ".lock"`` (created beside ``path``) while writing it.

    One writer per file at a time; the others wait. The holder removes the lock file before it releases
    the lock, and a waiter that then gets the lock of a removed file locks the current one instead. The
    OS releases the lock when its process dies, so a killed generation never blocks the next one (its
    lock file stays, unlocked, until the next generation removes it).

    :param path: the file about to be written.
    """
    lock_path = os.fspath(path) + ".lock"
    os.makedirs(os.path.dirname(os.path.abspath(lock_path)), exist_ok=True)
    while True:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            try:
                current = os.fstat(fd).st_ino == os.stat(lock_path).st_ino
            except FileNotFoundError:
                current = False
        except BaseException:
            os.close(fd)
            raise
        if current:
            break
        os.close(fd)  # the lock of a file removed by the previous holder: lock the current one
    try:
        yield
    finally:
        try:
            with contextlib.suppress(FileNotFoundError):
                os.remove(lock_path)
        finally:
            os.close(fd)  # releases the lock


def generate_dataset(
    env: str,
    dataset_type: str = "play",
    episodes: int = 1000,
    seed: int = 0,
    pixels: bool = False,
    episode_length: int = OFFICIAL_EPISODE_LENGTH,
    workers: int = 1,
    out_dir: Optional[str] = None,
    val_episodes: Optional[int] = None,
    progress: bool = True,
    shadow_size: Optional[int] = None,
    format: str = "npz",
    overwrite: bool = True,
) -> Tuple[str, str]:
    """Generate an OGBench dataset and its validation file, e.g. ``cube-single-play-v0.npz``.

    :param env: environment family (``"cube-single"``, ``"cube-double"``, ``"scene"``,
        ``"puzzle-3x3"``, ``"puzzle-4x4"``).
    :param dataset_type: ``"play"`` (plan oracles) or ``"noisy"`` (Markov oracles with noise).
    :param episodes: training episodes (OGBench: 1000).
    :param seed: seed of the whole dataset (train and validation use different streams).
    :param pixels: 64x64 image observations (``visual-`` file names).
    :param episode_length: rows per episode (OGBench: 1001); shorter for small test files.
    :param workers: worker processes; the output does not depend on it.
    :param out_dir: destination folder (default :func:`default_data_dir`).
    :param val_episodes: validation episodes (default 10% of ``episodes``, at least 1; 0: none).
    :param progress: show a progress bar.
    :param shadow_size: shadow map size for pixels (``None``: OGBench's render settings).
    :param format: file format passed to :func:`save_dataset`.
    :param overwrite: regenerate files that exist; with False, files that exist once the lock is held
        (another process generated them while this one waited) are returned as they are.
    :return: ``(train_path, val_path)`` (``val_path`` is not written when ``val_episodes == 0``).
    """
    family = _check_family(env)
    name = dataset_name(family, dataset_type, pixels)
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    if val_episodes is None:
        val_episodes = max(1, episodes // 10)
    out_dir = os.path.expanduser(out_dir) if out_dir is not None else default_data_dir()
    ext = "npz" if format == "npz" else format
    train_path = os.path.join(out_dir, f"{name}.{ext}")
    val_path = os.path.join(out_dir, f"{name}-val.{ext}")
    # Train and validation episodes in one pass (one pool of workers, one progress bar), each
    # split from its own seed stream; every episode has exactly episode_length rows.
    seeds = episode_seeds(seed, _TRAIN_STREAM, episodes) + episode_seeds(seed, _VAL_STREAM, val_episodes)
    # One generation per file: the lock is held from collection to the last write (see output_lock).
    with output_lock(train_path):
        if not overwrite and os.path.exists(train_path) and (val_episodes == 0 or os.path.exists(val_path)):
            return train_path, val_path
        for stale in (train_path + ".tmp", val_path + ".tmp"):  # left by a killed writer
            if os.path.exists(stale):
                os.remove(stale)
        arrays = collect_episodes(
            family,
            dataset_type,
            seeds,
            pixels=pixels,
            episode_length=episode_length,
            workers=workers,
            shadow_size=shadow_size,
            progress=progress,
            desc=name,
        )
        split = episodes * int(episode_length)
        # The train file last: once it exists, so does its validation file.
        if val_episodes > 0:
            save_dataset(val_path, {k: v[split:] for k, v in arrays.items()}, format=format)
        save_dataset(train_path, {k: v[:split] for k, v in arrays.items()}, format=format)
    return train_path, val_path


# ----------------------------------------------------------------------------------------------
# Expert check: does the scripted expert solve the single-task evaluation tasks?


def _cube_target_info(base: Any, block: int) -> Dict[str, Any]:
    from ogbench.manipspace import lie

    mocap_id = base._cube_target_mocap_ids[block]
    return {
        "privileged/target_task": "cube",
        "privileged/target_block": block,
        "privileged/target_block_pos": base._data.mocap_pos[mocap_id].copy(),
        "privileged/target_block_yaw": np.array([lie.SO3(wxyz=base._data.mocap_quat[mocap_id]).compute_yaw_radians()]),
    }


def _next_unsolved_block(base: Any) -> int:
    # Blocks off target, lowest target first (so a block to be stacked on is placed before).
    targets = np.array([base._data.mocap_pos[m] for m in base._cube_target_mocap_ids])
    positions = np.array([base._data.joint(f"object_joint_{i}").qpos[:3] for i in range(base._num_cubes)])
    off = np.flatnonzero(np.linalg.norm(targets - positions, axis=-1) > 0.04)
    if off.size == 0:
        return 0
    return int(off[np.argmin(targets[off, 2])])


def evaluate_expert(
    env_name: str = "cube-single-singletask-task1-v0",
    episodes: int = 5,
    seed: int = 0,
    noise: float = 0.0,
) -> float:
    """Success rate of OGBench's cube plan oracle in a single-task evaluation env.

    The oracle is given the task's target poses (the evaluation env does not put them in
    ``info``) and moves the cubes that are off target one after the other.

    :param env_name: a cube single-task env, e.g. ``"cube-single-singletask-task2-v0"``.
    :param episodes: evaluation episodes.
    :param seed: seed of the env and of the oracle's noise.
    :param noise: the plan oracle's noise level (0: noiseless expert).
    :return: fraction of episodes ending with ``info["success"]``.
    """
    _ensure_gl()
    import gymnasium
    import ogbench.manipspace  # noqa: F401
    from ogbench.manipspace.oracles.plan.cube_plan import CubePlanOracle

    if "cube" not in env_name:
        raise ValueError(f"evaluate_expert supports cube tasks only, got {env_name!r}")
    env = gymnasium.make(env_name)
    rng_state = np.random.get_state()
    np.random.seed(seed)
    agent = CubePlanOracle(env=env, noise=noise, noise_smoothing=PLAN_NOISE_SMOOTHING)
    base = env.unwrapped
    successes = 0
    try:
        for ep in range(episodes):
            ob, info = env.reset(seed=seed + ep)
            agent.reset(ob, {**info, **_cube_target_info(base, _next_unsolved_block(base))})
            done = False
            while not done:
                action = np.clip(agent.select_action(ob, info), -1, 1)
                ob, _, terminated, truncated, info = env.step(action)
                done = terminated or truncated
                if agent.done and not done:
                    agent.reset(ob, {**info, **_cube_target_info(base, _next_unsolved_block(base))})
            successes += int(bool(info.get("success", False)))
    finally:
        env.close()
        np.random.set_state(rng_state)
    return successes / episodes


#: rows per second on one worker process (docs/datasets.md): states about 600, pixels 3-10 depending on load
#: and --shadow-size; the --help's cost estimates use them
_ROWS_PER_S_STATES = 600
_ROWS_PER_S_PIXELS = (3, 10)


def _cost(episodes: int, episode_length: int) -> str:
    rows = episodes * episode_length * 1.1  # with the default 10% of validation episodes
    states_min = rows / _ROWS_PER_S_STATES / 60
    slow, fast = _ROWS_PER_S_PIXELS
    return (
        f"{episodes} x {episode_length} rows take about {states_min:.0f} minutes for states and "
        f"{rows / fast / 86400:.0f}-{rows / slow / 86400:.0f} days for pixels on one worker process"
    )


def build_parser() -> argparse.ArgumentParser:
    """The command line of :func:`main`."""
    from sb3_cfql.data.cli import HelpFormatter

    parser = argparse.ArgumentParser(
        prog="sb3-cfql-generate",
        formatter_class=HelpFormatter,
        description=(
            "Generate an OGBench manipulation dataset (and its -val file) locally with OGBench's scripted experts.\n\n"
            "A file smaller than OGBench's (fewer than 1000 episodes of 1001 rows) is never written under the official\n"
            "name in the OGBench dataset folder, where the loader would take it for the real data: without --out it\n"
            "goes to the subfolder generated-<episodes>x<length>/ of that folder; --official-name writes it there anyway.\n\n"
            "Also: python -m sb3_cfql.data.generate ..."
        ),
        epilog=f"Cost of the defaults: {_cost(1000, OFFICIAL_EPISODE_LENGTH)} (--workers N divides it).",
    )
    parser.add_argument("--env", required=True, help=f"environment family: {', '.join(FAMILIES)}")
    parser.add_argument(
        "--dataset-type",
        default="play",
        choices=DATASET_TYPES,
        help="play: plan oracles; noisy: Markov oracles with noise",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=1000,
        help=f"training episodes (OGBench's files: 1000; {_cost(1000, OFFICIAL_EPISODE_LENGTH)})",
    )
    parser.add_argument(
        "--val-episodes", type=int, default=None, help="validation episodes; None: 10%% of --episodes, at least 1"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the whole dataset")
    parser.add_argument(
        "--pixels",
        action="store_true",
        help="64x64 image observations (visual-* files; 60-200x slower to generate than states)",
    )
    parser.add_argument(
        "--episode-length", type=int, default=OFFICIAL_EPISODE_LENGTH, help="rows per episode (OGBench's files: 1001)"
    )
    parser.add_argument("--workers", type=int, default=1, help="worker processes (the files do not depend on it)")
    parser.add_argument(
        "--shadow-size",
        type=int,
        default=None,
        help="shadow map size for pixels; None: OGBench's 4096 (smaller renders faster)",
    )
    parser.add_argument("--format", default="npz", choices=("npz", "h5"), help="file format")
    parser.add_argument(
        "--out",
        default=None,
        help="output folder; None: $OGBENCH_DATA_DIR or ~/.ogbench/data, or its generated-<episodes>x<length>/ for a smaller file",
    )
    parser.add_argument(
        "--official-name",
        action="store_true",
        help="write a file smaller than OGBench's under the official name into the OGBench dataset folder anyway",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    return parser


def output_folder(out: Optional[str], episodes: int, episode_length: int, official_name: bool = False) -> str:
    """Where the command line writes: ``out``; by default the OGBench dataset folder for a file of OGBench's size,
    its subfolder ``generated-<episodes>x<length>`` for a smaller one (unless ``official_name``).

    :raises ValueError: ``out`` is the OGBench dataset folder, the file is smaller than OGBench's and
        ``official_name`` is not set (the loader would take it for the real data)
    """
    folder = default_data_dir()
    official = episodes >= 1000 and episode_length == OFFICIAL_EPISODE_LENGTH
    if out is None:
        return folder if official or official_name else os.path.join(folder, f"generated-{episodes}x{episode_length}")
    if not official and not official_name and os.path.realpath(os.path.expanduser(out)) == os.path.realpath(folder):
        raise ValueError(
            f"--out {out} is the OGBench dataset folder, where the loader would take a {episodes}-episode x "
            f"{episode_length}-row file for OGBench's own (1000 x {OFFICIAL_EPISODE_LENGTH}): give another --out, "
            "leave --out out (it then goes to a generated-<episodes>x<length>/ subfolder), or add --official-name"
        )
    return out


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry point (``sb3-cfql-generate``): returns the exit status (2 after one ``error:`` line for
    a configuration the generator refuses)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(_main, "sb3-cfql-generate", argv, errors=(ValueError,))


def _main(argv: Optional[Sequence[str]] = None) -> None:
    args = build_parser().parse_args(argv)
    if args.episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {args.episodes}")
    _check_family(args.env)
    out = output_folder(args.out, args.episodes, args.episode_length, args.official_name)
    train_path, val_path = generate_dataset(
        args.env,
        dataset_type=args.dataset_type,
        episodes=args.episodes,
        seed=args.seed,
        pixels=args.pixels,
        episode_length=args.episode_length,
        workers=args.workers,
        out_dir=out,
        val_episodes=args.val_episodes,
        progress=not args.no_progress,
        shadow_size=args.shadow_size,
        format=args.format,
    )
    print(train_path)
    if os.path.exists(val_path):
        print(val_path)


if __name__ == "__main__":
    sys.exit(main())
