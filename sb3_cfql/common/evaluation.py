"""Success-rate evaluation over a VecEnv: one policy call per step for all envs."""

from __future__ import annotations

import time
from typing import Any, Dict, List, Optional

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv


def evaluate(
    model: Any,
    env: Any,
    n_eval_episodes: int = 50,
    deterministic: Optional[bool] = None,
    seed: Any = None,
) -> Dict[str, Any]:
    """Run ``n_eval_episodes`` episodes and report success rate and return.

    By default each algorithm acts as its reference agent evaluates: the flow policies (FQL, CFQL) with fresh
    noise, the Gaussian ones (IQL, ReBRAC) with their mean (the model's ``eval_deterministic``). Episodes are
    spread evenly over the envs of a VecEnv (as SB3's ``evaluate_policy`` does, so that short episodes
    do not bias the result), and all envs act from one batched ``predict`` call per step.

    :param model: anything with SB3's ``predict(obs, deterministic=...)``
    :param env: a gymnasium env or a VecEnv (build it with ``sb3_cfql.make_vec_env`` to see the same
        confounder and frame stacking as the data)
    :param n_eval_episodes: number of episodes
    :param deterministic: ``predict``'s flag (``True`` feeds zero noise to the one-step policy); ``None`` takes
        the model's ``eval_deterministic`` (False when it has none)
    :param seed: seed for the env resets
    :return: dict with ``success_rate``, ``return_mean``, ``return_std``, ``length_mean``, ``successes``,
        ``returns``, ``lengths``, ``episodes_per_s``
    """
    if deterministic is None:
        deterministic = bool(getattr(model, "eval_deterministic", False))
    if isinstance(env, gym.Env):
        env = DummyVecEnv([lambda: env])
    assert isinstance(env, VecEnv)
    n_envs = env.num_envs
    targets = np.array([(n_eval_episodes + i) // n_envs for i in range(n_envs)], dtype=int)
    counts = np.zeros(n_envs, dtype=int)
    current_returns = np.zeros(n_envs)
    current_lengths = np.zeros(n_envs, dtype=int)
    returns: List[float] = []
    lengths: List[int] = []
    successes: List[float] = []
    if seed is not None:
        env.seed(seed)
    obs = env.reset()
    states = None
    episode_starts = np.ones(n_envs, dtype=bool)
    start = time.perf_counter()
    while (counts < targets).any():
        actions, states = model.predict(obs, state=states, episode_start=episode_starts, deterministic=deterministic)
        obs, rewards, dones, infos = env.step(actions)
        current_returns += rewards
        current_lengths += 1
        for i in range(n_envs):
            if counts[i] < targets[i] and dones[i]:
                info = infos[i]
                success = info.get("is_success", info.get("success", False))
                successes.append(float(bool(success)))
                returns.append(float(current_returns[i]))
                lengths.append(int(current_lengths[i]))
                counts[i] += 1
            if dones[i]:
                current_returns[i] = 0.0
                current_lengths[i] = 0
        episode_starts = dones
    elapsed = time.perf_counter() - start
    return dict(
        success_rate=float(np.mean(successes)),
        return_mean=float(np.mean(returns)),
        return_std=float(np.std(returns)),
        length_mean=float(np.mean(lengths)),
        successes=successes,
        returns=returns,
        lengths=lengths,
        episodes_per_s=len(returns) / max(elapsed, 1e-9),
    )
