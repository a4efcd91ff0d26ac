"""Does ``precision="bf16"`` learn like fp32? The same seed, data and budget in both precisions, side by side.

    python -m benchmarks.precision                          # CFQL, 4 x 512, 1500 updates, cube-single task1
    python -m benchmarks.precision --algo fql --net 3x256 --steps 3000 --threads 2

Trains on a generated cube-single play dataset (the demo's: ``demo_out/data``, generated when missing) and
prints, per precision: updates/s, the held-out losses (critic, BC flow, distillation, from the ``-val``
file, in fp32 arithmetic for both), the held-out action MSE of the one-step policy, the closest
gripper-cube distance over a few episodes and the success rate of a stochastic evaluation.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from typing import Dict, List, Optional, Sequence

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import torch as th  # noqa: E402

from sb3_cfql import ALGOS  # noqa: E402

TASK = "cube-single-singletask-task1-v0"


def held_out_losses(model, val, batches: int = 8, batch_size: int = 256, seed: int = 123) -> Dict[str, float]:
    """Mean fp32 losses of ``model`` on fixed validation batches (no gradient)."""
    from stable_baselines3.common.type_aliases import ReplayBufferSamples

    g = np.random.default_rng(seed)
    valid = val.valid_indices
    sums: Dict[str, float] = {}
    obs, actions = np.asarray(val.observations), np.asarray(val.actions)
    dones, rewards = 1.0 - np.asarray(val.masks, dtype=np.float32), np.asarray(val.rewards, dtype=np.float32)
    th.manual_seed(seed)
    with th.no_grad():
        for _ in range(batches):
            idx = valid[g.integers(0, len(valid), batch_size)]
            batch = ReplayBufferSamples(
                observations=th.as_tensor(obs[idx]),
                actions=th.as_tensor(actions[idx]),
                next_observations=th.as_tensor(obs[idx + 1]),
                dones=th.as_tensor(dones[idx]).unsqueeze(-1),
                rewards=th.as_tensor(rewards[idx]).unsqueeze(-1),
            )
            losses = model.compute_losses(batch, model.update_inputs(batch))  # eager fp32, not the training runner
            for key in model.val_loss_keys:
                if key in losses and key != "total_loss":
                    sums[key] = sums.get(key, 0.0) + float(losses[key]) / batches
    return sums


def main(argv: Optional[List[str]] = None) -> None:
    from sb3_cfql.data.cli import HelpFormatter, net_spec

    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.precision",
        description=__doc__,
        formatter_class=HelpFormatter,
        epilog="Cost of the defaults: 1500 eager updates of 4 x 512 networks per precision, after generating the demo's 30-episode dataset when it is missing; bf16 on a CPU without bf16 units runs about 10x slower than fp32 (docs/speed.md). Run from the repository's root folder.",
    )
    parser.add_argument("--algo", default="cfql", choices=list(ALGOS), help="a registered algorithm")
    parser.add_argument("--net", default="4x512", type=net_spec, help="DEPTHxWIDTH")
    parser.add_argument("--steps", type=int, default=1500)
    parser.add_argument("--precisions", nargs="*", default=["fp32", "bf16"])
    parser.add_argument("--data", default="demo_out/data", help="folder of cube-single-play-v0.npz (+ -val)")
    parser.add_argument("--episodes", type=int, default=30, help="dataset episodes when generating")
    parser.add_argument("--eval-episodes", type=int, default=10)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.threads:
        th.set_num_threads(args.threads)

    import sb3_cfql
    from sb3_cfql.data.generate import generate_dataset
    from sb3_cfql.data.ogbench_data import load_ogbench_dataset
    from sb3_cfql.demo import reach_distance

    train_file = os.path.join(args.data, "cube-single-play-v0.npz")
    if not os.path.exists(train_file):
        generate_dataset(
            "cube-single",
            episodes=args.episodes,
            seed=args.seed,
            out_dir=args.data,
            workers=min(2, os.cpu_count() or 1),
        )
    val = load_ogbench_dataset(train_file.replace(".npz", "-val.npz"), env_name=TASK)
    depth, width = (int(v) for v in args.net.split("x"))
    cls = sb3_cfql.get_algo(args.algo)
    eval_env = sb3_cfql.make_vec_env(TASK, n_envs=2)
    rows = []
    for precision in args.precisions:
        model = cls(
            "MlpPolicy",
            sb3_cfql.make_env(TASK),
            dataset=train_file,
            precision=precision,
            policy_kwargs=dict(net_arch=[width] * depth),
            seed=args.seed,
        )
        start = time.time()
        model.learn(args.steps, log_interval=0)
        rate = args.steps / (time.time() - start)
        losses = held_out_losses(model, val)
        pred = th.as_tensor(model.predict(np.asarray(val.observations), deterministic=True)[0])
        metrics = sb3_cfql.evaluate(model, eval_env, n_eval_episodes=args.eval_episodes, seed=args.seed + 1000)
        rows.append(
            (
                precision,
                rate,
                losses,
                float(((pred - th.as_tensor(val.actions)) ** 2).mean()),
                reach_distance(model, episodes=3, seed=args.seed + 2000),
                100 * metrics["success_rate"],
            )
        )
    keys = list(rows[0][2]) if rows else []
    print(
        f"\n{cls.__name__} {args.net}, {args.steps} updates, seed {args.seed}, {TASK}, threads {th.get_num_threads()}"
    )
    print(
        "| precision | updates/s | "
        + " | ".join(f"val {k}" for k in keys)
        + " | held-out action MSE | closest gripper-cube (m) | success (%) |"
    )
    print("|---|---|" + "---|" * len(keys) + "---|---|---|")
    for precision, rate, losses, mse, reach, success in rows:
        cells = " | ".join(f"{losses[k]:.4f}" for k in keys)
        print(f"| {precision} | {rate:.1f} | {cells} | {mse:.4f} | {reach:.3f} | {success:.0f} |")


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.precision``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.precision", argv)


if __name__ == "__main__":
    sys.exit(cli())
