"""Acting cost of every registered algorithm: ``model.predict`` calls per second on a VecEnv's batch.

    python -m benchmarks.acting                                   # all algorithms, 3x256 and 4x512, 1/8/32 envs
    python -m benchmarks.acting --algos ifql iqn value_flows --n-envs 1 32 --threads 2

The sampling policies cost more per call than the one-step ones: IFQL integrates the BC flow for
``num_samples`` (32) noises per state and scores them with the critic, IQN and Value Flows do the same with
16 samples (Value Flows also integrates its return fields to score them); FQL/CFQL run the one-step policy
once. Each call predicts the actions of all ``n`` envs at once (one batched pass of ``n * num_samples``
rows where the policy samples), as ``sb3_cfql.evaluate`` and SB3's ``evaluate_policy`` do on a VecEnv. The
models are untrained (the cost does not depend on the weights), the observations random with the
cube-single state shape; the evaluation mode (``eval_deterministic``) of each algorithm is the one timed.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from typing import List, Optional, Sequence

import numpy as np
import torch as th

from benchmarks.throughput import OBS_DIM, make_model
from sb3_cfql import ALGOS


def predict_rate(model, n_envs: int, seconds: float, windows: int) -> float:
    """Median ``predict`` calls per second over ``windows`` timed windows (after a warm-up)."""
    rng = np.random.default_rng(0)
    obs = rng.standard_normal((n_envs, OBS_DIM)).astype(np.float32)
    deterministic = bool(getattr(model, "eval_deterministic", False))
    for _ in range(5):
        model.predict(obs, deterministic=deterministic)
    rates = []
    for _ in range(windows):
        calls, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            model.predict(obs, deterministic=deterministic)
            calls += 1
        rates.append(calls / (time.perf_counter() - start))
    return statistics.median(rates)


def main(argv: Optional[List[str]] = None) -> None:
    from sb3_cfql.data.cli import HelpFormatter, net_spec

    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.acting",
        description=__doc__,
        formatter_class=HelpFormatter,
        epilog="Cost of the defaults: every algorithm x 2 network sizes x 3 env counts x 3 timed windows of 1 s (about 3 minutes of timed windows, plus building the models). Run from the repository's root folder.",
    )
    parser.add_argument("--algos", nargs="*", default=list(ALGOS), choices=list(ALGOS))
    parser.add_argument(
        "--nets", nargs="*", default=["3x256", "4x512"], type=net_spec, help="depth x width, e.g. 4x512"
    )
    parser.add_argument("--n-envs", nargs="*", type=int, default=[1, 8, 32])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seconds", type=float, default=1.0, help="length of one timed window")
    parser.add_argument("--windows", type=int, default=3)
    args = parser.parse_args(argv)
    th.set_num_threads(args.threads)
    print(
        f"predict calls/s (actions/s = calls/s x envs), CPU, {args.threads} threads, median of {args.windows} windows"
    )
    print(f"| algorithm | net | {' | '.join(f'{n} env' + ('s' if n > 1 else '') for n in args.n_envs)} |")
    print("|---|---|" + "---|" * len(args.n_envs))
    for algo in args.algos:
        for net in args.nets:
            depth, width = (int(x) for x in net.split("x"))
            model = make_model(algo, [width] * depth, pixels=False, batch_size=256, device="cpu")
            cells = []
            for n in args.n_envs:
                rate = predict_rate(model, n, args.seconds, args.windows)
                cells.append(f"{rate:.0f} ({rate * n:.0f})")
            print(f"| {type(model).__name__} | {net} | {' | '.join(cells)} |", flush=True)


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.acting``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.acting", argv)


if __name__ == "__main__":
    sys.exit(cli())
