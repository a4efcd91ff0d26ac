"""Run a grid of benchmark runs (algos x envs x seeds) as Ray tasks, resumably.

Usage::

    python -m benchmarks.sweep --algos cfql fql --envs cube-single-singletask-task2-v0 --seeds 2 \\
        [--conf cpu] [--log-folder logs] [--address auto|ray://HOST:10001] [--num-cpus N] [--smoke]

``--envs`` defaults to every key of the first algorithm's hyperparameter file (``--conf cpu``: the CPU suite).
Each task is one :func:`benchmarks.run.run_one` call in a fresh Ray worker process (``max_calls=1``) and
writes its own run folder. A run whose ``result.json`` exists and whose ``fingerprint.json`` matches the
run's configuration and dataset is skipped, so an interrupted sweep started again only redoes the runs
that had not finished (their partial folders are cleared and restarted). Before anything starts, every
folder is checked: one that holds a run of another configuration stops the sweep with the differing keys
(``--force`` reruns it, ``--tag`` or another ``--log-folder`` keeps both). ``--hyperparams``,
``--n-timesteps`` and ``--smoke`` add a tag to the runs' keys, as in :mod:`benchmarks.run`.
Datasets are generated once, in this process, before any task starts (and a lock beside each file keeps
two processes from generating the same one).

Ray: local by default (``ray.init`` starts a cluster with ``--num-cpus`` CPUs on this machine); ``--address
auto`` joins a running cluster, ``--address ray://HOST:10001`` a remote one through Ray Client (the code
is shipped as the job's working dir; the log and data folders must be on storage all nodes share).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

os.environ.setdefault("MUJOCO_GL", "egl")

from benchmarks.common import (  # noqa: E402
    HyperparamsError,
    RunConflictError,
    algo_names,
    check_run_folder,
    dataset_spec,
    ensure_dataset,
    hyperparams_path,
    override_tag,
    read_hyperparams_file,
    run_dir,
    run_fingerprint,
    run_key,
    split_env_key,
)

REPO_ROOT = Path(__file__).resolve().parent.parent


def plan_runs(
    algos: Sequence[str],
    envs: Sequence[str],
    seeds: Sequence[int],
    log_folder: str,
    force: bool = False,
    conf: Optional[str] = None,
    n_timesteps: Optional[int] = None,
    smoke: bool = False,
    overrides: Optional[Dict[str, Any]] = None,
    data_dir: Optional[str] = None,
    tag: Optional[str] = None,
) -> List[Dict[str, Any]]:
    """The grid, in order: each run with its key, folder, resolved configuration, dataset spec and
    ``state`` (:func:`benchmarks.common.check_run_folder`: ``new``, ``complete``, ``restart``, or
    ``conflict`` with the message in ``conflict``); ``done`` is True for the complete runs (skipped)."""
    from benchmarks.run import resolve_config

    runs = []
    for env_key in envs:
        for algo in algos:
            cfg = resolve_config(algo, env_key, conf, n_timesteps, smoke, overrides)
            run_tag = override_tag(overrides, n_timesteps, smoke) if tag is None else tag
            key = run_key(env_key, run_tag)
            spec = dataset_spec(split_env_key(env_key)[0], cfg, data_dir)
            dataset = spec["path"] if os.path.isfile(os.path.expanduser(spec["path"])) else None
            for seed in seeds:
                folder = run_dir(log_folder, algo, key, seed)
                try:
                    state, conflict = (
                        check_run_folder(folder, run_fingerprint(algo, key, seed, cfg, dataset), force),
                        None,
                    )
                except RunConflictError as e:
                    state, conflict = "conflict", str(e)
                runs.append(
                    dict(
                        algo=algo,
                        env=env_key,
                        key=key,
                        tag=run_tag or "",
                        seed=int(seed),
                        folder=str(folder),
                        cfg=cfg,
                        spec=spec,
                        state=state,
                        conflict=conflict,
                        done=state == "complete",
                    )
                )
    return runs


def prepare_datasets(runs: Sequence[Dict[str, Any]], workers: int) -> List[str]:
    """Generate the missing datasets of the pending runs, once each, before any task starts."""
    specs: Dict[str, Dict[str, Any]] = {}
    for run in runs:
        if not run["done"]:
            specs.setdefault(run["spec"]["path"], run["spec"])
    return [ensure_dataset(spec, workers=workers) for spec in specs.values()]


def _has_file(algo: str, conf: Optional[str]) -> bool:
    try:
        hyperparams_path(algo, conf)
    except HyperparamsError:
        return False
    return True


def _ray_task(kwargs: Dict[str, Any]) -> Dict[str, Any]:
    from benchmarks.run import run_one

    return run_one(**kwargs)


CLI_DESCRIPTION = """Run a grid of benchmark runs (algos x envs x seeds) as Ray tasks, resumably (needs the bench extra).

Run it from the repository's root folder (benchmarks/ is not installed with the package). Cost of the defaults:
every algorithm with a hyperparameter file for --conf, every env of its file, 2 seeds. With --conf None that is
the papers' grid (50 tasks x 2 seeds x each algorithm, each run 500K-1M updates of 4 x 512 networks: a GPU
cluster's job; see python -m benchmarks.run --help). --conf cpu is the CPU suite (about an hour for --algos
cfql fql --seeds 1 on 2 cores); --smoke runs each run at a few hundred updates of tiny networks, never compiled.
Rerunning the same command skips the runs that finished.
"""


def build_parser() -> argparse.ArgumentParser:
    from sb3_cfql.data.cli import HelpFormatter

    p = argparse.ArgumentParser(
        prog="python -m benchmarks.sweep", description=CLI_DESCRIPTION, formatter_class=HelpFormatter
    )
    p.add_argument(
        "--algos",
        nargs="+",
        default=None,
        choices=algo_names(),
        metavar="ALGO",
        help="registered algorithms (sb3_cfql.ALGOS); None: those with a hyperparameter file for --conf",
    )
    p.add_argument("--envs", nargs="+", default=None, help="env keys; None: every key of the hyperparameter file")
    p.add_argument("--seeds", type=int, default=2, help="number of seeds per (algo, env)")
    p.add_argument("--first-seed", type=int, default=1, help="first seed")
    p.add_argument(
        "--conf",
        default=None,
        help="configuration name (hyperparams/<algo>_<conf>.yml: cpu, o2o, o2o_cpu) or a .yml path; "
        "None: hyperparams/<algo>.yml, the papers' settings (a GPU job)",
    )
    p.add_argument("--log-folder", default="logs", help="where the run folders go")
    p.add_argument("--n-timesteps", type=int, default=None, help="override the number of updates of every run")
    p.add_argument(
        "--smoke", action="store_true", help="a few hundred updates of tiny networks per run, never compiled"
    )
    p.add_argument("--hyperparams", nargs="*", default=None, metavar="KEY=VALUE", help="override entries (YAML values)")
    p.add_argument("--data-dir", default=None, help="dataset folder (None: $OGBENCH_DATA_DIR or ~/.ogbench/data)")
    p.add_argument("--device", default="auto", help="torch device of each run (auto: CUDA when available)")
    p.add_argument("--address", default=None, help="Ray address: None (a local Ray), 'auto', or 'ray://HOST:PORT'")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray cluster (None: all)")
    p.add_argument("--cpus-per-run", type=float, default=1.0, help="Ray num_cpus of each task")
    p.add_argument("--gpus-per-run", type=float, default=0.0, help="Ray num_gpus of each task (e.g. 0.25)")
    p.add_argument("--num-threads", type=int, default=1, help="torch threads inside each run")
    p.add_argument(
        "--data-workers", type=int, default=None, help="processes generating datasets (None: --num-cpus or 2)"
    )
    p.add_argument("--force", action="store_true", help="rerun complete runs too, whatever configuration they hold")
    p.add_argument(
        "--tag",
        default=None,
        help="variant tag of every run's key (<env>@TAG); None: one naming the command-line changes",
    )
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    from benchmarks.run import parse_overrides

    overrides = parse_overrides(args.hyperparams)
    if not args.algos:
        args.algos = [a for a in algo_names() if _has_file(a, args.conf)]
        if not args.algos:
            hyperparams_path(algo_names()[0], args.conf)  # raises HyperparamsError naming the files there are
    envs = args.envs or list(read_hyperparams_file(hyperparams_path(args.algos[0], args.conf)))
    seeds = range(args.first_seed, args.first_seed + args.seeds)
    runs = plan_runs(
        args.algos,
        envs,
        seeds,
        args.log_folder,
        args.force,
        conf=args.conf,
        n_timesteps=args.n_timesteps,
        smoke=args.smoke,
        overrides=overrides,
        data_dir=args.data_dir,
        tag=args.tag,
    )
    conflicts = [r for r in runs if r["state"] == "conflict"]
    if conflicts:
        for r in conflicts:
            print(f"[sweep] {r['conflict']}", flush=True)
        print(
            f"[sweep] {len(conflicts)} run folder(s) hold runs of another configuration; nothing was started",
            flush=True,
        )
        return 2
    pending = [r for r in runs if not r["done"]]
    print(f"[sweep] {len(runs)} runs: {len(runs) - len(pending)} complete (skipped), {len(pending)} to run", flush=True)
    for r in runs:
        if r["done"]:
            print(f"[sweep]   skip {r['folder']}", flush=True)
    if not pending:
        return 0
    import importlib.util

    if importlib.util.find_spec("ray") is None:  # before generating any dataset
        raise ModuleNotFoundError("No module named 'ray'", name="ray")
    start = time.perf_counter()
    prepare_datasets(pending, args.data_workers or args.num_cpus or 2)

    import ray

    local = args.address in (None, "", "local")
    env_vars = {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    if local:
        env_vars["PYTHONPATH"] = os.pathsep.join(p for p in (str(REPO_ROOT), os.environ.get("PYTHONPATH", "")) if p)
        runtime_env: Dict[str, Any] = {"env_vars": env_vars}
    else:  # ship the code to the cluster; data and logs must be on shared storage
        runtime_env = {
            "env_vars": env_vars,
            "working_dir": str(REPO_ROOT),
            "excludes": [".git", ".venv", "logs", "results", "*.npz", "*.zip", "*.h5"],
        }
    ray.init(
        address=None if local else args.address,
        num_cpus=args.num_cpus if local else None,
        include_dashboard=False,
        runtime_env=runtime_env,
        log_to_driver=True,
    )
    task = ray.remote(max_calls=1, max_retries=0)(_ray_task).options(
        num_cpus=args.cpus_per_run, num_gpus=args.gpus_per_run
    )
    log_folder = os.path.abspath(args.log_folder)
    data_dir = os.path.abspath(os.path.expanduser(args.data_dir)) if args.data_dir else None
    refs = {}
    for r in pending:
        kwargs = dict(
            algo=r["algo"],
            env_key=r["env"],
            seed=r["seed"],
            conf=args.conf,
            log_folder=log_folder,
            n_timesteps=args.n_timesteps,
            device=args.device,
            smoke=args.smoke,
            overrides=overrides,
            data_dir=data_dir,
            num_threads=args.num_threads or None,
            data_workers=1,
            force=args.force,
            quiet=True,
            tag=r["tag"],
            args=dict(sweep=list(argv) if argv is not None else sys.argv[1:], seed=r["seed"]),
        )
        refs[task.remote(kwargs)] = r
    failures = []
    try:
        remaining = list(refs)
        while remaining:
            ready, remaining = ray.wait(remaining, num_returns=1)
            r = refs[ready[0]]
            try:
                res = ray.get(ready[0])
                print(
                    f"[sweep] done {r['folder']}: success {100 * res['final_success_rate']:.1f}% "
                    f"({len(refs) - len(remaining)}/{len(refs)}, {time.perf_counter() - start:.0f} s)",
                    flush=True,
                )
            except Exception as e:  # one failed run does not stop the others
                failures.append((r, e))
                print(f"[sweep] FAILED {r['folder']}: {type(e).__name__}: {e}", flush=True)
    finally:
        ray.shutdown()
    print(f"[sweep] finished in {time.perf_counter() - start:.0f} s; {len(failures)} failed", flush=True)
    return 1 if failures else 0


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.sweep``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.sweep", argv, errors=(HyperparamsError, RunConflictError))


if __name__ == "__main__":
    sys.exit(cli())
