"""OGBench evaluation environments for SB3: single-task env construction and the ``is_success`` flag."""

from __future__ import annotations

import os
from typing import Any, Dict, SupportsFloat, Tuple

import gymnasium

from sb3_cfql.data.ogbench_data import _is_registered_env, ogbench_env_id


class IsSuccessWrapper(gymnasium.Wrapper):
    """Copy OGBench's ``info["success"]`` to ``info["is_success"]`` (bool), which SB3's callbacks read.

    Also declares ``render_mode = "rgb_array"`` and ``metadata["render_fps"]`` (one frame per control step):
    OGBench's envs render RGB arrays whatever ``render_mode`` they are given, and SB3's ``VecVideoRecorder``
    (rl-zoo3's ``record_video``) and Gymnasium's ``RecordVideo`` check both.

    :param env: the OGBench environment
    """

    def __init__(self, env: gymnasium.Env):
        super().__init__(env)
        dt = getattr(env.unwrapped, "control_timestep", None)
        dt = dt() if callable(dt) else dt
        fps = round(1.0 / dt) if isinstance(dt, (int, float)) and dt > 0 else 30
        self.metadata = {**env.metadata, "render_modes": ["rgb_array"], "render_fps": fps}

    @property
    def render_mode(self) -> str:
        return "rgb_array"

    def step(self, action: Any) -> Tuple[Any, SupportsFloat, bool, bool, Dict[str, Any]]:
        obs, reward, terminated, truncated, info = self.env.step(action)
        info["is_success"] = bool(info.get("success", False))
        return obs, reward, terminated, truncated, info


def make_ogbench_env(name: str, success_timing: str = "post", **kwargs: Any) -> gymnasium.Env:
    """Build an OGBench environment wrapped in :class:`IsSuccessWrapper`.

    :param name: dataset name (``cube-single-play-singletask-task1-v0``: the env of that task) or env id
        (``cube-single-singletask-task1-v0``)
    :param success_timing: when success, reward and termination are computed: ``"post"`` (on the state after
        the action: ogbench 1.1 and the FQL/CFQL papers) or ``"pre"`` (before it, the registered default of
        ogbench >= 1.2's single-task envs). Use the same timing as the data (see ``sb3_cfql.data.ogbench_data``).
    :param kwargs: passed to the environment (e.g. ``max_episode_steps``)
    :return: the wrapped environment
    """
    if success_timing not in ("pre", "post"):
        raise ValueError(f"success_timing must be 'pre' or 'post', got {success_timing!r}")
    os.environ.setdefault("MUJOCO_GL", "egl")  # pixel envs render headless (must precede the mujoco import)
    import ogbench

    if _is_registered_env(name):
        env = gymnasium.make(name, success_timing=success_timing, **kwargs)
    else:
        ogbench_env_id(name)  # clear error for unknown names
        env = ogbench.make_env_and_datasets(name, env_only=True, success_timing=success_timing, **kwargs)
    return IsSuccessWrapper(env)
