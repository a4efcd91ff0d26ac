"""Paired throughput of two versions of the package: the same update timed in each, alternately.

    python -m benchmarks.paired_trees --before f781472 --algos fql cfql --nets 3x256 --rounds 3
    python -m benchmarks.paired_trees --before /path/to/old/checkout --after . --modes eager

Each of ``--rounds`` rounds runs, for every algorithm and network, one fresh process per version (the order
alternates between rounds: before first in odd rounds, after first in even ones). A process imports the
version's own ``benchmarks.throughput.prepare`` (so each version builds and warms its model up its own way,
compilation included, outside the timing) and then times ``--windows`` windows of ``--window-updates`` updates.
A revision given to ``--before``/``--after`` is checked out into a temporary git worktree (removed at the end);
a folder is used as it is. Both run on this Python (its installed dependencies) with the version's folder first
on ``PYTHONPATH``.

Each window is timed twice: by the wall clock and by the process's CPU time. On a machine that other work
shares (a sweep on the other cores), the CPU seconds per update move far less than the wall clock, so the
table reports both: updates/s by wall time and by CPU time, and after/before as the median over rounds of the
per-round medians, with the range over rounds. A ratio within that range of 1 is noise.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from contextlib import ExitStack
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

REPO_ROOT = Path(__file__).resolve().parent.parent

#: what a measuring process runs (in the version's folder, that folder first on the path)
_CHILD = r"""
import json, os, sys, time
os.environ.setdefault("MUJOCO_GL", "egl")
import torch as th
th.set_num_threads(int(sys.argv[4]))
import sb3_cfql
from benchmarks.throughput import prepare
algo, net, mode = sys.argv[1], sys.argv[2], sys.argv[3]
windows, updates, warmup = int(sys.argv[5]), int(sys.argv[6]), int(sys.argv[7])
depth, width = (int(v) for v in net.split("x"))
run, info = prepare(algo, [width] * depth, 256, False, th.device("cpu"), warmup, mode=mode, count_flops=False)
rows = []
for _ in range(windows):
    cpu0 = time.process_time()
    wall = run(updates)
    rows.append((wall, time.process_time() - cpu0))
print("PAIRED " + json.dumps(dict(windows=rows, package=os.path.dirname(sb3_cfql.__file__),
                                  compiled=info.get("compiled"), precision=info.get("precision"))))
"""


def checkout(revision: str, stack: ExitStack) -> Path:
    """A folder holding ``revision``: the folder itself, or a temporary worktree of this repository."""
    if Path(revision).is_dir():
        return Path(revision).resolve()
    folder = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="paired-"))) / "tree"
    subprocess.run(
        ["git", "-C", str(REPO_ROOT), "worktree", "add", "--detach", "-q", str(folder), revision], check=True
    )
    stack.callback(
        subprocess.run, ["git", "-C", str(REPO_ROOT), "worktree", "remove", "--force", str(folder)], check=False
    )
    return folder


def measure(tree: Path, algo: str, net: str, mode: str, args: argparse.Namespace) -> Dict[str, Any]:
    """One process of ``tree``: its windows' (wall s, CPU s)."""
    env = dict(os.environ, PYTHONPATH=f"{tree}{os.pathsep}{os.environ.get('PYTHONPATH', '')}".rstrip(os.pathsep))
    argv = [algo, net, mode, args.threads, args.windows, args.window_updates, args.warmup]
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, *map(str, argv)], cwd=tree, env=env, capture_output=True, text=True
    )
    line = next((x for x in done.stdout.splitlines() if x.startswith("PAIRED ")), None)
    if done.returncode != 0 or line is None:
        raise SystemExit(f"{tree}: {algo} {net} {mode} failed:\n{done.stderr[-3000:]}")
    result = json.loads(line[len("PAIRED ") :])
    if Path(result["package"]).resolve() != (tree / "sb3_cfql").resolve():
        raise SystemExit(f"{tree}: the process imported sb3_cfql from {result['package']}, not from the tree")
    return result


def rates(result: Dict[str, Any], updates: int) -> Tuple[float, float]:
    """Median updates/s of one process's windows: (by wall time, by CPU time)."""
    walls = [updates / wall for wall, _ in result["windows"]]
    cpus = [updates / cpu for _, cpu in result["windows"]]
    return statistics.median(walls), statistics.median(cpus)


def summary(pairs: List[Tuple[Tuple[float, float], Tuple[float, float]]]) -> Dict[str, float]:
    """Medians over rounds of each side's rates and of the per-round after/before ratios (wall and CPU)."""
    out: Dict[str, float] = {}
    for k, name in enumerate(("wall", "cpu")):
        ratios = [after[k] / before[k] for before, after in pairs]
        out[f"before_{name}"] = statistics.median(before[k] for before, _ in pairs)
        out[f"after_{name}"] = statistics.median(after[k] for _, after in pairs)
        out[f"ratio_{name}"] = statistics.median(ratios)
        out[f"ratio_{name}_min"] = min(ratios)
        out[f"ratio_{name}_max"] = max(ratios)
    return out


def main(argv: Optional[Sequence[str]] = None) -> int:
    from sb3_cfql.data.cli import HelpFormatter, net_spec

    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.paired_trees",
        description=__doc__,
        formatter_class=HelpFormatter,
        epilog="Cost: rounds x algorithms x networks x 2 processes; in the default mode each process compiles its "
        "update first (150-200 s cold on 2 cores, 10-25 s from inductor's disk cache in later rounds). "
        "Run from the repository's root folder.",
    )
    parser.add_argument("--before", required=True, help="a git revision of this repository, or a folder")
    parser.add_argument("--after", default=str(REPO_ROOT), help="a git revision or a folder")
    parser.add_argument("--algos", nargs="+", default=["fql", "cfql"])
    parser.add_argument("--nets", nargs="+", default=["3x256"], type=net_spec)
    parser.add_argument("--modes", nargs="+", default=["default"], help="throughput modes (benchmarks.throughput)")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--threads", type=int, default=1, help="torch threads of each process")
    parser.add_argument("--windows", type=int, default=5)
    parser.add_argument("--window-updates", type=int, default=20)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--json", default=None, help="also write the windows and the summary to this file")
    args = parser.parse_args(argv)
    if args.rounds < 1 or args.windows < 1 or args.window_updates < 1:
        raise SystemExit("--rounds, --windows and --window-updates must be at least 1")

    with ExitStack() as stack:
        trees = {"before": checkout(args.before, stack), "after": checkout(args.after, stack)}
        print(f"before: {args.before} ({trees['before']})\nafter:  {args.after} ({trees['after']})")
        print(
            f"torch threads {args.threads}, {args.windows} windows of {args.window_updates} updates, {args.rounds} rounds"
        )
        record: Dict[str, Any] = dict(args=vars(args), configs={})
        print(
            f"\n{'algo':6} {'net':6} {'mode':8} {'before upd/s':>12} {'after upd/s':>11} {'after/before':>12} {'(range)':>13}"
            f"  {'CPU: before':>11} {'after':>7} {'after/before':>12} {'(range)':>13}"
        )
        for mode in args.modes:
            for net in args.nets:
                for algo in args.algos:
                    pairs = []
                    raw: List[Dict[str, Any]] = []
                    for k in range(args.rounds):
                        order = ("before", "after") if k % 2 == 0 else ("after", "before")
                        got = {side: measure(trees[side], algo, net, mode, args) for side in order}
                        raw.append(got)
                        pairs.append(
                            (rates(got["before"], args.window_updates), rates(got["after"], args.window_updates))
                        )
                    s = summary(pairs)
                    wall_range = f"[{s['ratio_wall_min']:.3f}, {s['ratio_wall_max']:.3f}]"
                    cpu_range = f"[{s['ratio_cpu_min']:.3f}, {s['ratio_cpu_max']:.3f}]"
                    record["configs"][f"{algo} {net} {mode}"] = dict(summary=s, rounds=raw)
                    print(
                        f"{algo:6} {net:6} {mode:8} {s['before_wall']:12.1f} {s['after_wall']:11.1f} "
                        f"{s['ratio_wall']:12.3f} {wall_range:>13}"
                        f"  {s['before_cpu']:11.1f} {s['after_cpu']:7.1f} {s['ratio_cpu']:12.3f} "
                        f"{cpu_range:>13}",
                        flush=True,
                    )
        if args.json:
            Path(args.json).write_text(json.dumps(record, indent=1))
    return 0


if __name__ == "__main__":
    from sb3_cfql.data.cli import run_cli

    sys.exit(run_cli(main, "python -m benchmarks.paired_trees"))
