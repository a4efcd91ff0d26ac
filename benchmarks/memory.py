"""Peak memory of loading a pixel OGBench file and sampling frame-stacked batches from it, and of an online
pixel replay buffer after N environment steps.

Usage::

    python -m benchmarks.memory --frames 300000 [--sample-batches 200] [--batch-size 256] [--frame-stack 3]
    python -m benchmarks.memory --online-steps 100000 [--episode-length 200] [--sample-batches 200]

Writes a synthetic OGBench-format pixel file (uint8 ``(N, 64, 64, 3)`` frames, 1001-row episodes, real
keys and dtypes) into a temporary folder, then, in a fresh subprocess, loads it with the project's loader,
builds :class:`~sb3_cfql.data.buffer.OfflineReplayBuffer` and samples batches. It prints the frame bytes,
the peak resident memory (``ru_maxrss``) after each stage and its ratio to the frame bytes
(1.0 means the frames are held once and nothing else counts). The file is deleted afterwards.

File formats are pluggable: add a writer to ``WRITERS`` and a loader to ``LOADERS``.

``--online-steps N`` measures the online store instead: in a fresh subprocess, the buffer ``learn_online``
creates for a pixel agent (:func:`sb3_cfql.data.online_buffer.make_online_buffer`, 3 stacked 64 x 64 RGB
frames, ``buffer_size=N``) receives N transitions through its ``add()``, as SB3's loop passes them (stacked
channel-first observation, next observation, action, reward, done, infos), built from synthetic random
frames in episodes of ``--episode-length`` steps ending by truncation, without rendering an env. It prints
the frame bytes held, the peak RSS before and after filling and sampling, and the ratio of the growth to
the frame bytes (1.0: every frame once, nothing else), beside what SB3's ``ReplayBuffer`` would hold.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Callable, Dict, Optional, Sequence

import numpy as np

DATASET_NAME = "visual-cube-single-play-singletask-task1-v0"
FILE_STEM = "visual-cube-single-play-v0"
FRAME_SHAPE = (64, 64, 3)
EPISODE_LENGTH = 1001  # OGBench's rows per episode
ACTION_DIM = 5
QPOS_DIM = 21  # cube-single
CHUNK_FRAMES = 8192


def _small_arrays(n_frames: int, seed: int) -> Dict[str, np.ndarray]:
    """The non-frame keys of an OGBench cube-single file (cube resting at its start, never solved)."""
    rng = np.random.default_rng(seed)
    terminals = np.zeros(n_frames, dtype=np.float32)
    terminals[EPISODE_LENGTH - 1 :: EPISODE_LENGTH] = 1.0
    terminals[-1] = 1.0
    qpos = np.zeros((n_frames, QPOS_DIM), dtype=np.float32)
    qpos[:, 14:17] = (0.425, 0.1, 0.02)
    return {
        "actions": rng.uniform(-1, 1, (n_frames, ACTION_DIM)).astype(np.float32),
        "terminals": terminals,
        "qpos": qpos,
        "qvel": np.zeros((n_frames, QPOS_DIM - 1), dtype=np.float32),
    }


def write_npz(path: Path, n_frames: int, seed: int = 0) -> Path:
    """Write an uncompressed ``.npz`` as ``np.savez`` does, streaming the frames (the writer never holds them)."""
    path = path.with_suffix(".npz")
    rng = np.random.default_rng(seed)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as archive:
        with archive.open("observations.npy", "w", force_zip64=True) as member:
            header = {
                "descr": np.lib.format.dtype_to_descr(np.dtype(np.uint8)),
                "fortran_order": False,
                "shape": (n_frames, *FRAME_SHAPE),
            }
            np.lib.format.write_array_header_2_0(member, header)
            for start in range(0, n_frames, CHUNK_FRAMES):
                count = min(CHUNK_FRAMES, n_frames - start)
                member.write(rng.integers(0, 256, (count, *FRAME_SHAPE), dtype=np.uint8).tobytes())
        for key, array in _small_arrays(n_frames, seed).items():
            with archive.open(f"{key}.npy", "w", force_zip64=True) as member:
                np.lib.format.write_array(member, array, allow_pickle=False)
    return path


def load_npz(path: Path, env):
    """Load with the project's OGBench loader (the env checks the observations and relabels rewards)."""
    from sb3_cfql.data.ogbench_data import load_ogbench_dataset

    return load_ogbench_dataset(path, env=env, env_name=DATASET_NAME)


def write_h5(path: Path, n_frames: int, seed: int = 0) -> Path:
    """Write the npz, then convert it (streaming) to an uncompressed chunked ``.h5`` and delete the npz."""
    from sb3_cfql.data.hdf5 import convert_npz_to_h5

    npz = write_npz(path, n_frames, seed)
    h5 = convert_npz_to_h5(npz)
    npz.unlink()
    return h5


def load_h5(path: Path, env):
    """Load with the HDF5 loader: frames stay on disk (``LazyH5Array``), small keys are read into RAM."""
    from sb3_cfql.data.hdf5 import load_h5_dataset

    return load_h5_dataset(path, env=env, env_name=DATASET_NAME)


WRITERS: Dict[str, Callable[[Path, int], Path]] = {"npz": write_npz, "h5": write_h5}
LOADERS: Dict[str, Callable[[Path, object], object]] = {"npz": load_npz, "h5": load_h5}


def _peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux reports KiB


def _current_rss_bytes() -> int:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def child(path: Path, file_format: str, frame_stack: int, batch_size: int, sample_batches: int) -> dict:
    """Load, build the buffer and sample in this (fresh) process; return the measurements."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    import ogbench  # noqa: F401
    import torch as th
    from gymnasium import spaces

    from sb3_cfql.data.buffer import OfflineReplayBuffer
    from sb3_cfql.data.ogbench_data import make_single_task_env

    th.set_num_threads(1)
    result = {"rss_after_imports": _current_rss_bytes()}
    env = make_single_task_env(DATASET_NAME)  # the rendering env is a fixed cost, measured apart from the data
    env.reset(seed=0)
    result["peak_after_env"] = _peak_rss_bytes()
    start = time.perf_counter()
    dataset = LOADERS[file_format](path, env)
    result["load_s"] = time.perf_counter() - start
    result["peak_after_load"] = _peak_rss_bytes()
    frames = dataset.observations
    result["frame_bytes"] = int(np.prod(frames.shape)) * np.dtype(frames.dtype).itemsize
    height, width, channels = frames.shape[1:]
    buffer = OfflineReplayBuffer(
        dataset,
        spaces.Box(0, 255, (channels * frame_stack, height, width), np.uint8),
        spaces.Box(-1, 1, (ACTION_DIM,), np.float32),
        device="cpu",
        frame_stack=frame_stack,
    )
    result["peak_after_buffer"] = _peak_rss_bytes()
    start = time.perf_counter()
    for _ in range(sample_batches):
        batch = buffer.sample(batch_size)
    result["sample_ms_per_batch"] = 1000 * (time.perf_counter() - start) / max(sample_batches, 1)
    result["batch_shape"] = list(batch.observations.shape)
    result["peak_after_sampling"] = _peak_rss_bytes()
    return result


def online_child(steps: int, frame_stack: int, episode_length: int, batch_size: int, sample_batches: int) -> dict:
    """Fill the online pixel buffer with ``steps`` synthetic transitions in this (fresh) process."""
    import torch as th
    from gymnasium import spaces

    from sb3_cfql.data.online_buffer import make_online_buffer

    th.set_num_threads(1)
    height, width, channels = FRAME_SHAPE
    observation_space = spaces.Box(0, 255, (channels * frame_stack, height, width), np.uint8)
    buffer = make_online_buffer(
        steps, observation_space, spaces.Box(-1, 1, (ACTION_DIM,), np.float32), device="cpu", frame_stack=frame_stack
    )
    result = {
        "buffer_class": type(buffer).__name__,
        "rss_before_fill": _current_rss_bytes(),
        "peak_before_fill": _peak_rss_bytes(),
    }
    rng = np.random.default_rng(0)
    new_frame = lambda: rng.integers(0, 256, (1, channels, height, width), dtype=np.uint8)  # noqa: E731
    action, reward = np.zeros((1, ACTION_DIM), np.float32), np.zeros(1, np.float32)
    start = time.perf_counter()
    obs, t = None, 0
    for _ in range(steps):
        if obs is None:  # reset: the first frame repeated, as FrameStackChannels does
            obs, t = np.concatenate([new_frame()] * frame_stack, axis=1), 0
        t += 1
        next_obs = np.concatenate([obs[:, channels:], new_frame()], axis=1)
        done = np.array([t == episode_length])
        buffer.add(obs, next_obs, action, reward, done, [{"TimeLimit.truncated": bool(done[0])}])
        obs = None if done[0] else next_obs
    result["fill_s"] = time.perf_counter() - start
    result["frame_bytes"] = buffer.frame_bytes()
    result["size"] = buffer.size()
    result["peak_after_fill"] = _peak_rss_bytes()
    start = time.perf_counter()
    for _ in range(sample_batches):
        batch = buffer.sample(batch_size)
    result["sample_ms_per_batch"] = 1000 * (time.perf_counter() - start) / max(sample_batches, 1)
    result["batch_shape"] = list(batch.observations.shape)
    result["peak_after_sampling"] = _peak_rss_bytes()
    result["sb3_replay_buffer_bytes"] = 2 * steps * int(np.prod(observation_space.shape))  # obs + next_obs
    return result


def _online(args) -> int:
    command = [
        sys.executable,
        "-m",
        "benchmarks.memory",
        "--online-steps",
        str(args.online_steps),
        "--online-child",
        "--frame-stack",
        str(args.frame_stack),
        "--batch-size",
        str(args.batch_size),
        "--sample-batches",
        str(args.sample_batches),
        "--episode-length",
        str(args.episode_length),
    ]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        sys.stderr.write(done.stderr)
        return done.returncode
    result = json.loads(done.stdout.strip().splitlines()[-1])
    gib = 1024**3
    frame_bytes, base = result["frame_bytes"], result["peak_before_fill"]
    print(
        f"online {result['buffer_class']}: {args.online_steps} steps of {args.frame_stack} x {FRAME_SHAPE} uint8 "
        f"frames, episodes of {args.episode_length} steps (synthetic frames through add(); filled in {result['fill_s']:.1f} s)"
    )
    print(
        f"frame bytes held         {frame_bytes / gib:8.2f} GiB   (SB3's ReplayBuffer: {result['sb3_replay_buffer_bytes'] / gib:.2f} GiB)"
    )
    print(f"peak RSS before filling  {base / gib:8.2f} GiB   (imports and the empty buffer: the fixed overhead)")
    for stage in ("after_fill", "after_sampling"):
        peak = result[f"peak_{stage}"]
        print(f"peak RSS {stage:<15} {peak / gib:8.2f} GiB   growth / frame bytes {(peak - base) / frame_bytes:5.3f}")
    print(
        f"sampling {result['sample_ms_per_batch']:.1f} ms per batch of {args.batch_size} {tuple(result['batch_shape'])} "
        f"({args.sample_batches} batches); {result['size']} transitions sampleable"
    )
    return 0


def main(argv=None) -> int:
    from sb3_cfql.data.cli import HelpFormatter

    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.memory",
        description=__doc__,
        formatter_class=HelpFormatter,
        epilog="Cost: --frames N writes N x 12 KiB of frames to --tmp-dir and holds about as much in memory (a full pixel file, --frames 1001000, is 11.5 GiB of frames; docs/datasets.md). Run from the repository's root folder.",
    )
    parser.add_argument("--frames", type=int, default=None, help="rows (frames) in the synthetic file")
    parser.add_argument(
        "--online-steps", type=int, default=None, help="measure the online pixel buffer after this many steps"
    )
    parser.add_argument("--episode-length", type=int, default=200, help="online: steps per synthetic episode")
    parser.add_argument("--online-child", action="store_true", help=argparse.SUPPRESS)  # internal
    parser.add_argument("--sample-batches", type=int, default=200)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--frame-stack", type=int, default=3)
    parser.add_argument("--format", default="npz", choices=sorted(WRITERS))
    parser.add_argument("--tmp-dir", default=None, help="where the file is written (default: the system temp dir)")
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)  # internal: measure this file
    args = parser.parse_args(argv)

    if args.online_steps is not None:
        if args.online_child:
            print(
                json.dumps(
                    online_child(
                        args.online_steps, args.frame_stack, args.episode_length, args.batch_size, args.sample_batches
                    )
                )
            )
            return 0
        return _online(args)
    if args.frames is None:
        parser.error("give --frames (offline file) or --online-steps (online buffer)")
    if args.child is not None:
        print(json.dumps(child(Path(args.child), args.format, args.frame_stack, args.batch_size, args.sample_batches)))
        return 0

    folder = Path(tempfile.mkdtemp(prefix="sb3_cfql_memory_", dir=args.tmp_dir))
    try:
        start = time.perf_counter()
        path = WRITERS[args.format](folder / FILE_STEM, args.frames)
        write_s = time.perf_counter() - start
        command = [
            sys.executable,
            "-m",
            "benchmarks.memory",
            "--frames",
            str(args.frames),
            "--format",
            args.format,
            "--child",
            str(path),
            "--frame-stack",
            str(args.frame_stack),
            "--batch-size",
            str(args.batch_size),
            "--sample-batches",
            str(args.sample_batches),
        ]
        done = subprocess.run(command, capture_output=True, text=True)
        if done.returncode != 0:
            sys.stderr.write(done.stderr)
            return done.returncode
        result = json.loads(done.stdout.strip().splitlines()[-1])
    finally:
        shutil.rmtree(folder, ignore_errors=True)

    gib = 1024**3
    frame_bytes = result["frame_bytes"]
    print(f"format {args.format}, {args.frames} frames {FRAME_SHAPE} uint8 (file written in {write_s:.1f} s)")
    print(f"frame bytes              {frame_bytes / gib:8.2f} GiB")
    print(f"RSS after imports        {result['rss_after_imports'] / gib:8.2f} GiB")
    print(f"peak RSS after env       {result['peak_after_env'] / gib:8.2f} GiB   (visual env built and reset)")
    for stage in ("after_load", "after_buffer", "after_sampling"):
        peak = result[f"peak_{stage}"]
        data = peak - result["peak_after_env"]
        print(
            f"peak RSS {stage:<15} {peak / gib:8.2f} GiB   ratio to frames {peak / frame_bytes:5.2f} "
            f"(above the env: {data / gib:.2f} GiB, ratio {data / frame_bytes:4.2f})"
        )
    print(
        f"load {result['load_s']:.1f} s; sampling {result['sample_ms_per_batch']:.1f} ms per batch of "
        f"{args.batch_size} {tuple(result['batch_shape'])} ({args.sample_batches} batches)"
    )
    return 0


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.memory``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.memory", argv)


if __name__ == "__main__":
    sys.exit(cli())
