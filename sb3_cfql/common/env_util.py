"""Evaluation environments that see exactly what the offline learner saw.

- :func:`make_ogbench_env` builds the single-task OGBench env, wrapped in :class:`IsSuccessWrapper`
  (``info["is_success"]`` for SB3's callbacks);
- :func:`make_env` applies to it the same confounder as the dataset, then stacks frames the way the offline
  buffer does; :func:`make_vec_env` makes a VecEnv of them, and :func:`env_from_id` is the env an algorithm
  builds from an id.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, Optional, SupportsFloat, Tuple, Union

import gymnasium as gym
from stable_baselines3.common.env_util import make_vec_env as sb3_make_vec_env
from stable_baselines3.common.vec_env import VecEnv

from sb3_cfql.common.wrappers import stack_frames
from sb3_cfql.data.confounders import ConfounderWrapper
from sb3_cfql.data.ogbench_data import (
    UnknownEnvError,
    dataset_name_of,
    is_ogbench_env,
    is_registered_env,
    ogbench_env_id,
    ogbench_env_ids,
)

__all__ = ["IsSuccessWrapper", "env_from_id", "make_env", "make_ogbench_env", "make_vec_env"]


class IsSuccessWrapper(gym.Wrapper):
    """Copy OGBench's ``info["success"]`` to ``info["is_success"]`` (bool), which SB3's callbacks read.

    Also declares ``render_mode = "rgb_array"`` and ``metadata["render_fps"]`` (one frame per control step):
    OGBench's envs render RGB arrays whatever ``render_mode`` they are given, and SB3's ``VecVideoRecorder``
    (rl-zoo3's ``record_video``) and Gymnasium's ``RecordVideo`` check both.

    :param env: the OGBench environment
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        dt = getattr(env.unwrapped, "control_timestep", None)
        dt = dt() if callable(dt) else dt
        fps = round(1.0 / dt) if isinstance(dt, (int, float)) and dt > 0 else 30
        self.metadata = {**env.metadata, "render_modes": ["rgb_array"], "render_fps": fps}

    @property
    def render_mode(self) -> str:  # type: ignore[override]  # fixed: this wrapper renders RGB arrays only
        return "rgb_array"

    def step(self, action: Any) -> Tuple[Any, SupportsFloat, bool, bool, Dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["is_success"] = bool(info.get("success", False))
        return obs, reward, terminated, truncated, info


def make_ogbench_env(name: str, success_timing: str = "post", **kwargs: Any) -> gym.Env:
    """Build an OGBench environment wrapped in :class:`IsSuccessWrapper`.

    :param name: env id (``cube-single-singletask-task1-v0``) or single-task dataset name
        (``cube-single-play-singletask-task1-v0``: the env of that task). A goal-conditioned dataset name
        (``cube-single-play-v0``, a file's name) is refused: it names no task
    :param success_timing: when success, reward and termination are computed: ``"post"`` (on the state after
        the action: ogbench 1.1 and the FQL/CFQL papers) or ``"pre"`` (before it, the registered default of
        ogbench >= 1.2's single-task envs). Use the same timing as the data (see ``sb3_cfql.data.ogbench_data``).
    :param kwargs: passed to the environment (e.g. ``max_episode_steps``)
    :return: the wrapped environment
    :raises UnknownEnvError: (a ``ValueError``) for a name that is no OGBench env id or single-task dataset name,
        naming it as typed and the closest valid ids
    """
    if success_timing not in ("pre", "post"):
        raise ValueError(f"success_timing must be 'pre' or 'post', got {success_timing!r}")
    os.environ.setdefault("MUJOCO_GL", "egl")  # pixel envs render headless (must precede the mujoco import)
    import ogbench

    if is_registered_env(name):
        env = gym.make(name, success_timing=success_timing, **kwargs)
    else:
        env_id = ogbench_env_id(name)  # names an unknown or misspelt id, with the closest valid ones
        if "singletask" not in env_id.split("-"):
            raise UnknownEnvError(_goal_conditioned_dataset_message(name, env_id))
        env = ogbench.make_env_and_datasets(name, env_only=True, success_timing=success_timing, **kwargs)
    return IsSuccessWrapper(env)


def _goal_conditioned_dataset_message(name: str, env_id: str) -> str:
    """Why a goal-conditioned dataset name (``cube-single-play-v0``) builds no evaluation env, and what to pass."""
    base = env_id[: -len("-" + env_id.split("-")[-1])]
    tasks = [i for i in ogbench_env_ids() if i.startswith(base + "-singletask-task")]
    dataset_type = name.split("-")[-2]
    examples = ", ".join(repr(i) for i in tasks[:5]) or repr(base + "-singletask-task1-v0")
    return (
        f"{name!r} is a dataset name, not an env id: it names no task (its env {env_id!r} is goal-conditioned), "
        f"so it builds no evaluation env. Pass the env id of a task ({examples}) or a single-task dataset name "
        f"({dataset_name_of(tasks[0], dataset_type) if tasks else base + '-' + dataset_type + '-singletask-task1-v0'!r})"
    )


def make_env(
    name: str,
    confounder: Any = None,
    frame_stack: Optional[int] = None,
    success_timing: str = "post",
    **env_kwargs: Any,
) -> gym.Env:
    """One OGBench evaluation env.

    :param name: OGBench env id (``visual-cube-single-singletask-task1-v0``) or single-task dataset name
        (``visual-cube-single-play-singletask-task1-v0``); a goal-conditioned dataset name (``cube-single-play-v0``)
        or an unknown id raises ``UnknownEnvError`` (a ``ValueError``) naming it and the closest valid ids
    :param confounder: the dataset's confounder (name or object), applied to every observation
    :param frame_stack: frames stacked on channels for image observations (default 3, as the reference;
        :func:`~sb3_cfql.common.wrappers.stack_frames`)
    :param success_timing: "post" (the papers' ogbench 1.1 timing) or "pre"
    :param env_kwargs: passed to the OGBench env (e.g. ``max_episode_steps``)
    """
    env = make_ogbench_env(name, success_timing=success_timing, **env_kwargs)
    if confounder is not None:
        env = ConfounderWrapper(env, confounder)
    return stack_frames(env, frame_stack)


def env_from_id(
    env_id: str, confounder: Any = None, frame_stack: Optional[int] = None, success_timing: str = "post"
) -> Union[gym.Env, str]:
    """The env an algorithm builds from an id (``CFQL("MlpPolicy", "cube-single-singletask-task1-v0")``).

    An OGBench env id or single-task dataset name gives :func:`make_env`'s env (the data's success timing,
    ``is_success``, the confounder, frame stacking), not ``gymnasium.make``'s; another registered id (e.g.
    ``"Pendulum-v1"``, or ``"module:Id"``) is returned as given, for SB3's ``gym.make``.

    :param env_id: the id the user passed
    :param confounder: the algorithm's confounder (the env then shows the learner what the data shows)
    :param frame_stack: the algorithm's frame stack
    :param success_timing: the algorithm's success timing (that of the relabelled data)
    :return: the env, or the id
    :raises UnknownEnvError: naming the id as typed and the closest valid ids
    """
    if is_registered_env(env_id) and not is_ogbench_env(env_id):
        return env_id
    if ":" in env_id and not is_registered_env(env_id):
        return env_id  # gymnasium imports the module, which registers the id
    ogbench_env_id(env_id)  # an unknown id is named as typed, with the closest registered ids
    return make_env(env_id, confounder=confounder, frame_stack=frame_stack, success_timing=success_timing)


def make_vec_env(
    name: str, n_envs: int = 1, seed: Optional[int] = None, vec_env_cls: Any = None, **kwargs: Any
) -> VecEnv:
    """``n_envs`` copies of :func:`make_env` in a VecEnv (``DummyVecEnv`` by default), each with a Monitor."""

    def factory() -> gym.Env:
        return make_env(name, **kwargs)

    env_fn: Callable[[], gym.Env] = factory
    return sb3_make_vec_env(env_fn, n_envs=n_envs, seed=seed, vec_env_cls=vec_env_cls)
