"""File sizes and batch-1 CPU latency of the exported acting policy (``docs/deployment.md``).

    python -m benchmarks.export_latency [--threads 1] [--calls 300]

Builds CFQL with the reference networks (4 x 512; CnnPolicy with IMPALA encoders, 3 stacked 64 x 64 frames)
on the spaces of the cube-single state and pixel envs, exports each to ONNX and TorchScript, and times one
action for one observation: SB3's ``model.predict`` (numpy in and out), the TorchScript module (torch
tensors) and an ONNX Runtime session (numpy). The latency does not depend on training, so the networks are
at their initialisation. Prints a markdown table (median and 90th percentile over ``--calls`` calls).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from typing import Callable, Dict, List, Optional, Sequence

import numpy as np


def _times(fn: Callable[[], object], calls: int, warmup: int = 20) -> List[float]:
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(calls):
        start = time.perf_counter()
        fn()
        out.append(time.perf_counter() - start)
    return out


def measure(policy: str, threads: int, calls: int, folder: str) -> List[Dict[str, object]]:
    import onnxruntime as ort
    import torch as th

    import sb3_cfql
    from sb3_cfql.common.export import export_policy

    th.set_num_threads(threads)
    env_id = "cube-single-singletask-task1-v0" if policy == "MlpPolicy" else "visual-cube-single-singletask-task1-v0"
    model = sb3_cfql.CFQL(policy, sb3_cfql.make_env(env_id), device="cpu", seed=0)
    obs = model.observation_space.sample()[None]
    obs = obs if obs.dtype == np.uint8 else obs.astype(np.float32)  # the exported graphs take float32 states
    noise = np.zeros((1, model.action_space.shape[0]), np.float32)
    rows = []
    with th.no_grad():
        rows.append(dict(runtime="SB3 predict", size=None, times=_times(lambda: model.predict(obs[0]), calls)))
    ts_path = export_policy(model, os.path.join(folder, f"{policy}.pt"))
    module = th.jit.load(ts_path)
    obs_t, noise_t = th.as_tensor(obs), th.as_tensor(noise)
    with th.no_grad():
        rows.append(
            dict(
                runtime="TorchScript",
                size=os.path.getsize(ts_path),
                times=_times(lambda: module(obs_t, noise_t), calls),
            )
        )
    onnx_path = export_policy(model, os.path.join(folder, f"{policy}.onnx"))
    options = ort.SessionOptions()
    options.intra_op_num_threads = threads
    options.inter_op_num_threads = 1
    session = ort.InferenceSession(onnx_path, options, providers=["CPUExecutionProvider"])
    feeds = {"obs": obs, "noise": noise}
    rows.append(
        dict(
            runtime="ONNX Runtime",
            size=os.path.getsize(onnx_path),
            times=_times(lambda: session.run(None, feeds), calls),
        )
    )
    n_params = sum(p.numel() for p in model.policy.actor.parameters())
    for row in rows:
        row.update(policy=policy, actor_params=n_params, obs_shape=tuple(model.observation_space.shape))
    return rows


def main(argv: Optional[List[str]] = None) -> None:
    from sb3_cfql.data.cli import HelpFormatter

    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.export_latency",
        description=__doc__,
        formatter_class=HelpFormatter,
        epilog="Needs the export extra (onnx, onnxscript, onnxruntime). Cost of the defaults: four exports and --calls timed calls of each runtime, at the reference sizes. Run from the repository's root folder.",
    )
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--calls", type=int, default=300)
    parser.add_argument(
        "--policies",
        nargs="+",
        default=["MlpPolicy", "CnnPolicy"],
        choices=["MlpPolicy", "CnnPolicy"],
        help="the policies to export and time",
    )
    args = parser.parse_args(argv)
    os.environ.setdefault("MUJOCO_GL", "egl")
    print("| policy (actor parameters, observation) | runtime | file size | median latency | p90 latency |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for policy in args.policies:
            for row in measure(policy, args.threads, args.calls, folder):
                t = np.asarray(row["times"]) * 1e3
                size = "—" if row["size"] is None else f"{row['size'] / 2**20:.2f} MiB"
                print(
                    f"| {row['policy']} ({row['actor_params'] / 1e6:.2f} M, {row['obs_shape']}) | {row['runtime']} | {size} "
                    f"| {np.median(t):.3f} ms | {np.percentile(t, 90):.3f} ms |"
                )


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.export_latency``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.export_latency", argv)


if __name__ == "__main__":
    sys.exit(cli())
