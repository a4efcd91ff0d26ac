"""OGBench evaluation envs: names, success timing and SB3's is_success flag."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from sb3_cfql.common.env_util import IsSuccessWrapper, make_ogbench_env  # noqa: E402


def test_cube_single_episode_lasts_200_steps_with_is_success():
    env = make_ogbench_env("cube-single-play-singletask-task1-v0")
    assert isinstance(env, IsSuccessWrapper)
    assert env.unwrapped._success_timing == "post" and env.unwrapped._reward_task_id == 1
    env.reset(seed=0)
    env.action_space.seed(0)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        _, _, terminated, truncated, info = env.step(env.action_space.sample())
        steps += 1
        assert isinstance(info["is_success"], bool) and info["is_success"] == bool(info["success"])
    assert truncated and not terminated and steps == 200
    env.close()


def test_env_id_and_pre_timing_are_accepted():
    env = make_ogbench_env("cube-single-singletask-task3-v0", success_timing="pre")
    assert env.unwrapped._success_timing == "pre" and env.unwrapped._reward_task_id == 3
    obs, _ = env.reset(seed=0)
    assert obs.shape == (28,) and np.isfinite(obs).all()
    env.close()


def test_unknown_names_and_timings_are_rejected():
    with pytest.raises(ValueError, match="success_timing"):
        make_ogbench_env("cube-single-play-singletask-task1-v0", success_timing="during")
    with pytest.raises(ValueError, match="not registered"):
        make_ogbench_env("banana-play-singletask-task1-v0")
