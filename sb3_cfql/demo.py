"""The main job end to end on an embedded default: ``python -m sb3_cfql.demo`` (``make demo``).

1. Generate a small cube-single "play" dataset with OGBench's own scripted expert (OGBench format,
   plus its ``-val`` file) into ``demo_out/data``.
2. Train CFQL and FQL offline on it (task 1), a short budget with 3 x 256 networks.
3. Evaluate each policy in the single-task env (stochastic, as the reference) and print a table:
   success rate, return, closest gripper-cube distance, and the held-out action error.

Everything here is real (MuJoCo env, OGBench oracles, SB3 save/load); the budget is tiny so it runs on a
laptop CPU in a few minutes, which is far too little training to solve the task: expect success near 0 and
look at the other columns. Paper-scale runs (1M updates) are a GPU job: see ``benchmarks/``.
"""

from __future__ import annotations

import argparse
import os
import time
import warnings
from typing import Dict, Optional, Sequence

os.environ.setdefault("MUJOCO_GL", "egl")
# OGBench's float64 Box bounds make gymnasium warn on every env built; nothing is lost (obs are float32 data).
warnings.filterwarnings("ignore", message=".*precision lowered by casting.*")

import numpy as np  # noqa: E402
import torch as th  # noqa: E402

TASK = "cube-single-singletask-task1-v0"


def reach_distance(model, episodes: int, seed: int) -> float:
    """Mean over episodes of the closest distance between the gripper and the cube (m)."""
    import sb3_cfql

    env = sb3_cfql.make_env(TASK)
    action_space = env.action_space  # (one object: the env may build a new space on each access)
    action_space.seed(seed)  # the random policy's actions (model None) follow the seed too
    closest = []
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        best = np.inf
        done = False
        while not done:
            action = model.predict(obs)[0] if model is not None else action_space.sample()
            obs, _, terminated, truncated, info = env.step(action)
            cube = np.asarray(info["privileged/block_0_pos"])
            best = min(best, float(np.linalg.norm(np.asarray(info["proprio/effector_pos"]) - cube)))
            done = terminated or truncated
        closest.append(best)
    env.close()
    return float(np.mean(closest))


def main(argv: Optional[Sequence[str]] = None) -> Dict[str, Dict[str, float]]:
    from sb3_cfql.data.cli import HelpFormatter

    parser = argparse.ArgumentParser(
        prog="python -m sb3_cfql.demo",
        description=__doc__,
        formatter_class=HelpFormatter,
        epilog="Cost of the defaults: a few minutes on 2 CPU cores (generating 30 x 1001 rows, then 3,000 eager updates "
        "of 3 x 256 networks per algorithm); --steps 30000 trains ten times longer.",
    )
    parser.add_argument("--out", default="demo_out", help="folder for the dataset, models and logs")
    parser.add_argument("--episodes", type=int, default=30, help="dataset episodes (1001 rows each)")
    parser.add_argument("--steps", type=int, default=3000, help="offline gradient steps per algorithm")
    parser.add_argument("--eval-episodes", type=int, default=10, help="evaluation episodes per algorithm")
    parser.add_argument("--threads", type=int, default=None, help="torch threads; None: torch's default (all cores)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the data, the models and the evaluation")
    args = parser.parse_args(argv)
    for name in ("episodes", "steps", "eval_episodes"):
        if getattr(args, name) < 1:
            parser.error(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    if args.threads:
        th.set_num_threads(args.threads)

    import sb3_cfql
    from sb3_cfql.data.generate import generate_dataset
    from sb3_cfql.data.ogbench_data import load_ogbench_dataset

    data_dir = os.path.join(args.out, "data")
    train_file = os.path.join(data_dir, "cube-single-play-v0.npz")
    t0 = time.time()
    if os.path.exists(train_file):
        print(f"[1/3] dataset: reusing {train_file}")
    else:
        print(f"[1/3] dataset: {args.episodes} episodes of OGBench's cube-single play expert -> {data_dir}")
        generate_dataset(
            "cube-single", episodes=args.episodes, seed=args.seed, out_dir=data_dir, workers=min(2, os.cpu_count() or 1)
        )
    val = load_ogbench_dataset(train_file.replace(".npz", "-val.npz"), env_name=TASK)
    print(f"      done in {time.time() - t0:.0f} s")

    results: Dict[str, Dict[str, float]] = {}
    eval_env = sb3_cfql.make_vec_env(TASK, n_envs=2)
    for algo in ("CFQL", "FQL"):
        cls = getattr(sb3_cfql, algo)
        model = cls(
            "MlpPolicy",
            sb3_cfql.make_env(TASK),
            dataset=train_file,
            policy_kwargs=dict(net_arch=[256, 256, 256]),
            seed=args.seed,
        )
        print(f"[2/3] {algo}: {args.steps} offline updates (alpha={model.alpha:g}, 3 x 256, batch {model.batch_size})")
        t0 = time.time()
        model.learn(args.steps, log_interval=0, progress_bar=False)
        train_s = time.time() - t0
        path = os.path.join(args.out, f"{algo.lower()}_cube_single_task1.zip")
        model.save(path)
        model = cls.load(path)  # evaluate the saved model, as a user would
        print(f"[3/3] {algo}: evaluating {args.eval_episodes} episodes (stochastic policy)")
        metrics = sb3_cfql.evaluate(model, eval_env, n_eval_episodes=args.eval_episodes, seed=args.seed + 1000)
        with th.no_grad():
            pred = model.policy._predict(th.as_tensor(np.asarray(val.observations)), deterministic=True)
        results[algo] = dict(
            success=100.0 * metrics["success_rate"],
            ret=metrics["return_mean"],
            reach=reach_distance(model, episodes=3, seed=args.seed + 2000),
            val_mse=float(((pred - th.as_tensor(val.actions)) ** 2).mean()),
            updates_per_s=args.steps / train_s,
        )
    val_zero = float((val.actions**2).mean())
    random_reach = reach_distance(None, episodes=3, seed=args.seed + 2000)

    print(
        f"\nResult: {TASK}, {args.episodes}-episode generated play dataset, {args.steps} offline updates, seed {args.seed}"
    )
    print("| agent | success (%) | return | closest gripper-cube (m) | held-out action MSE | updates/s |")
    print("|---|---|---|---|---|---|")
    for algo, r in results.items():
        print(
            f"| {algo} | {r['success']:.0f} | {r['ret']:.1f} | {r['reach']:.3f} | {r['val_mse']:.3f} | {r['updates_per_s']:.1f} |"
        )
    print(f"| random policy | - | - | {random_reach:.3f} | {val_zero:.3f} (zero action) | - |")
    print(f"Models saved in {args.out}/. A short budget on CPU: expect low success; see benchmarks/ for real runs.")
    return results


if __name__ == "__main__":
    import sys

    from sb3_cfql.data.cli import run_cli

    sys.exit(run_cli(main, "python -m sb3_cfql.demo"))
