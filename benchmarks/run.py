"""Train one algorithm on one OGBench task for one or more seeds, rl-zoo style.

Usage::

    python -m benchmarks.run --algo cfql --env cube-single-singletask-task2-v0 --seeds 2 \\
        [--conf cpu] [--n-timesteps N] [--log-folder logs] [--device auto] [--smoke]

Each seed writes ``<log-folder>/<algo>/<env>_<seed>/``:

- ``evaluations.npz``: SB3 ``EvalCallback`` format (``timesteps``, ``results``, ``ep_lengths``, ``successes``),
  evaluation on ``sb3_cfql.make_vec_env`` with the dataset's confounder, acting as the reference evaluates each
  algorithm (the model's ``eval_deterministic``: sampled noise for the flow policies, the mean for IQL and ReBRAC);
- ``<env>.zip``: the trained model; ``<env>/config.yml`` (hyperparameters used) and ``<env>/args.yml``
  (command line), as rl-zoo writes them;
- ``progress.csv`` and ``log.txt``: SB3's logger output (training losses, updates/s, evaluations);
- ``fingerprint.json``: the run's full resolved configuration and its dataset file's size and SHA-256,
  written before training (and, under ``recorded.numerics``, what the updates ran with: compiled, precision);
- ``result.json``: written last and atomically; its presence marks the run complete, and a run folder
  that has one is skipped when its fingerprint matches (``--force`` reruns it). A folder without it (an
  interrupted run) is cleared and the run starts again. A folder whose fingerprint differs stops the run
  with the differing keys (:func:`benchmarks.common.check_run_folder`).

``--hyperparams``, ``--n-timesteps`` and ``--smoke`` add a tag to the run's key
(``<env>@confounder=cube-noisy-position_1``), so their runs get folders and report rows of their own;
``--tag NAME`` names the variant instead (``--tag ''``: no tag).

With ``online_timesteps`` > 0 the model then fine-tunes online (``learn_online`` with ``online_objective``) for
that many env steps; the evaluation callback carries on, so ``evaluations.npz`` holds one curve across the
switch, and ``result.json`` records ``switch_timestep`` (``--conf o2o``: the paper's offline-to-online protocol).

The dataset (OGBench's name for the env's family) is generated on demand when missing, see
:func:`benchmarks.common.dataset_spec`.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import sys
import time
import warnings
from datetime import datetime, timezone
from typing import Any, Dict, List, Optional, Sequence

os.environ.setdefault("MUJOCO_GL", "egl")  # before anything imports mujoco

import yaml  # noqa: E402

# OGBench declares float64 observation bounds; gymnasium warns on every env made. Not ours to fix.
warnings.filterwarnings("ignore", message=".*precision lowered by casting to float32.*")

from benchmarks.common import (  # noqa: E402
    EVALUATIONS_FILE,
    RESULT_FILE,
    SMOKE_ONLINE_TIMESTEPS,
    SMOKE_OVERRIDES,
    RunConflictError,
    algo_class,
    algo_kwargs,
    algo_names,
    check_run_folder,
    confounder_label,
    dataset_spec,
    ensure_dataset,
    load_hyperparams,
    make_confounder,
    override_tag,
    parse_policy_kwargs,
    run_dir,
    run_fingerprint,
    run_key,
    split_env_key,
    validate_hyperparams,
    write_fingerprint,
    write_json_atomic,
    write_yaml,
)


def parse_overrides(items: Optional[Sequence[str]]) -> Dict[str, Any]:
    """``["batch_size=64", "policy_kwargs=dict(net_arch=[64])"]`` -> a dict (values read as YAML)."""
    out: Dict[str, Any] = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"--hyperparams expects key=value, got {item!r}")
        out[key.strip()] = yaml.safe_load(value)
    return out


def resolve_config(
    algo: str,
    env_key: str,
    conf: Optional[str] = None,
    n_timesteps: Optional[int] = None,
    smoke: bool = False,
    overrides: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]:
    """The hyperparameters of a run: the file's entry, then ``--smoke``, then ``--hyperparams``, then
    ``--n-timesteps``."""
    cfg = load_hyperparams(algo, env_key, conf)
    if smoke:
        cfg.update({k: (dict(v) if isinstance(v, dict) else v) for k, v in SMOKE_OVERRIDES.items()})
    if overrides:
        validate_hyperparams(overrides, "--hyperparams", algo)
        cfg.update(overrides)
        if "policy_kwargs" in overrides:
            cfg["policy_kwargs"] = parse_policy_kwargs(overrides["policy_kwargs"], "--hyperparams")
    if n_timesteps is not None:
        cfg["n_timesteps"] = int(n_timesteps)
    cfg["n_timesteps"] = int(float(cfg["n_timesteps"]))
    cfg["online_timesteps"] = int(float(cfg.get("online_timesteps") or 0))
    if smoke:
        cfg["online_timesteps"] = min(cfg["online_timesteps"], SMOKE_ONLINE_TIMESTEPS)
    return cfg


def _eval_callback_class():
    from stable_baselines3.common.callbacks import EvalCallback

    class BenchmarkEvalCallback(EvalCallback):
        """SB3's ``EvalCallback`` that also evaluates at the last step (when the budget is not a multiple
        of ``eval_freq``) and measures the time spent evaluating."""

        eval_time_s = 0.0

        def _on_step(self) -> bool:
            start = time.perf_counter()
            evaluating = self.eval_freq > 0 and self.n_calls % self.eval_freq == 0
            keep_going = super()._on_step()
            if evaluating:
                self.eval_time_s += time.perf_counter() - start
            return keep_going

        def _on_training_end(self) -> None:
            if not self.evaluations_timesteps or self.evaluations_timesteps[-1] != self.num_timesteps:
                # EvalCallback evaluates when n_calls is a multiple of eval_freq; 0 is one.
                n_calls, self.n_calls = self.n_calls, 0
                self._on_step()
                self.n_calls = n_calls

    return BenchmarkEvalCallback


def run_one(
    algo: str,
    env_key: str,
    seed: int,
    conf: Optional[str] = None,
    log_folder: str = "logs",
    n_timesteps: Optional[int] = None,
    device: str = "auto",
    smoke: bool = False,
    overrides: Optional[Dict[str, Any]] = None,
    data_dir: Optional[str] = None,
    num_threads: Optional[int] = 1,
    data_workers: int = 2,
    force: bool = False,
    quiet: bool = False,
    args: Optional[Dict[str, Any]] = None,
    tag: Optional[str] = None,
) -> Dict[str, Any]:
    """Train and evaluate one seed; returns the ``result.json`` content (read back when already complete).

    ``env_key`` is the hyperparameter file's key; the run's key (folder, report row) adds ``tag``, or
    when ``tag`` is None the :func:`~benchmarks.common.override_tag` of the command-line changes.
    Raises :class:`~benchmarks.common.RunConflictError` when the folder holds a run of another
    fingerprint (unless ``force``).
    """
    import json

    algo = algo.lower()
    if algo not in algo_names():
        raise SystemExit(f"unknown algo {algo!r}: expected one of {algo_names()}")
    cfg = resolve_config(algo, env_key, conf, n_timesteps, smoke, overrides)
    key = run_key(env_key, override_tag(overrides, n_timesteps, smoke) if tag is None else tag)
    folder = run_dir(log_folder, algo, key, seed)
    env_id = split_env_key(env_key)[0]
    spec = dataset_spec(env_id, cfg, data_dir)
    on_disk = os.path.isfile(os.path.expanduser(spec["path"]))
    # Checked before any generation: a complete run of the same configuration is reused as it is.
    state = check_run_folder(folder, run_fingerprint(algo, key, seed, cfg, spec["path"] if on_disk else None), force)
    if state == "complete":
        print(f"[benchmarks] {folder}: complete, same fingerprint, skipped", flush=True)
        with open(folder / RESULT_FILE) as f:
            return {**json.load(f), "skipped": True}
    dataset_path = ensure_dataset(spec, workers=data_workers, progress=not quiet)
    fingerprint = run_fingerprint(algo, key, seed, cfg, dataset_path)
    if not on_disk:  # the dataset can be compared now
        check_run_folder(folder, fingerprint, force)

    if folder.exists():  # an interrupted (or forced) run: start it again from nothing
        shutil.rmtree(folder)
    (folder / key).mkdir(parents=True)
    write_yaml(folder / key / "config.yml", cfg)
    write_yaml(folder / key / "args.yml", args or dict(algo=algo, env=env_key, seed=seed, conf=conf))
    recorded = dict(
        env_key=env_key,
        conf=conf,
        device=device,
        num_threads=num_threads,
        started_at=datetime.now(timezone.utc).isoformat(timespec="seconds"),
    )
    write_fingerprint(folder, {**fingerprint, "recorded": recorded})

    import torch as th

    if num_threads:
        th.set_num_threads(int(num_threads))
    from stable_baselines3.common.logger import configure

    import sb3_cfql

    confounder = make_confounder(cfg["confounder"])
    frame_stack = cfg.get("frame_stack")
    env_kwargs = dict(cfg.get("eval_env_kwargs") or {})
    train_env = sb3_cfql.make_env(env_id, confounder=confounder, frame_stack=frame_stack, **env_kwargs)
    eval_env = sb3_cfql.make_vec_env(
        env_id,
        n_envs=max(1, min(int(cfg["n_eval_envs"]), int(cfg["n_eval_episodes"]))),
        seed=10_000 + int(seed),
        confounder=confounder,
        frame_stack=frame_stack,
        **env_kwargs,
    )
    model = algo_class(algo)(
        cfg["policy"],
        train_env,
        dataset=dataset_path,
        confounder=confounder,
        policy_kwargs=cfg["policy_kwargs"],
        seed=int(seed),
        device=device,
        verbose=0 if quiet else 1,
        **{k: v for k, v in algo_kwargs(cfg).items() if k != "confounder"},
    )
    model.set_logger(configure(str(folder), ["csv", "log"] if quiet else ["stdout", "csv", "log"]))
    callback = _eval_callback_class()(
        eval_env,
        n_eval_episodes=int(cfg["n_eval_episodes"]),
        eval_freq=int(cfg["eval_freq"]),
        log_path=str(folder),
        # The reference's evaluation mode: sampled noise for the flow policies, the Gaussian mean for IQL and ReBRAC.
        deterministic=model.eval_deterministic,
        verbose=0 if quiet else 1,
    )
    start = time.perf_counter()
    model.learn(cfg["n_timesteps"], callback=callback, log_interval=int(cfg["log_interval"]))
    online = _online_phase(model, cfg, callback, time.perf_counter() - start)
    wall = time.perf_counter() - start
    model.save(folder / f"{key}.zip")
    eval_env.close()
    train_env.close()

    result = _result(
        algo, key, env_id, split_env_key(key)[1], seed, cfg, folder, wall, callback.eval_time_s, model, dataset_path
    )
    result["fingerprint"] = fingerprint["fingerprint"]
    result["eval_deterministic"] = callback.deterministic  # how the evaluations acted
    result.update(online)
    # What the updates ran with (compiled, precision), next to the configuration; not part of the compared fingerprint.
    write_fingerprint(folder, {**fingerprint, "recorded": {**recorded, "numerics": result["numerics"]}})
    write_json_atomic(folder / RESULT_FILE, result)  # last: marks the run complete
    print(
        f"[benchmarks] {folder}: success {100 * result['final_success_rate']:.1f}% at step "
        f"{result['final_eval_timestep']}, {result['updates_per_s']:.1f} updates/s, {wall:.0f} s",
        flush=True,
    )
    return result


def _online_phase(model: Any, cfg: Dict[str, Any], callback: Any, offline_wall: float) -> Dict[str, Any]:
    """Fine-tune online for ``cfg["online_timesteps"]`` env steps after the offline updates (none when 0).

    The evaluation callback carries on (its step count continues the offline one), so ``evaluations.npz``
    holds one curve across the switch. :return: the ``result.json`` fields of the online phase
    """
    switch = int(model.num_timesteps)
    steps = int(cfg.get("online_timesteps") or 0)
    if steps <= 0:
        return dict(online_timesteps=0, switch_timestep=None, online_objective=None)
    if not hasattr(model, "learn_online"):
        raise SystemExit(f"online_timesteps={steps}: {type(model).__name__} has no online phase (learn_online)")
    start = time.perf_counter()
    model.learn_online(steps, objective=cfg.get("online_objective"), callback=callback, log_interval=1)
    return dict(
        online_timesteps=steps,
        switch_timestep=switch,
        online_objective=model.online_objective,
        offline_wall_time_s=float(offline_wall),
        online_wall_time_s=float(time.perf_counter() - start),
        online_transitions=int(model.online_size()),
    )


def _result(algo, env_key, env_id, tag, seed, cfg, folder, wall, eval_time, model, dataset_path) -> Dict[str, Any]:
    import numpy as np
    import stable_baselines3
    import torch as th

    import sb3_cfql

    with np.load(folder / EVALUATIONS_FILE) as data:
        timesteps = data["timesteps"]
        results = data["results"]
        successes = data["successes"] if "successes" in data.files else np.full_like(results, np.nan)
    train_time = max(wall - eval_time, 1e-9)
    return dict(
        algo=algo,
        env=env_key,
        env_id=env_id,
        tag=tag,
        seed=int(seed),
        n_timesteps=int(cfg["n_timesteps"]),
        final_eval_timestep=int(timesteps[-1]),
        final_success_rate=float(np.mean(successes[-1])),
        final_return_mean=float(np.mean(results[-1])),
        best_success_rate=float(np.max(np.mean(successes, axis=1))),
        n_eval_episodes=int(cfg["n_eval_episodes"]),
        wall_time_s=float(wall),
        eval_time_s=float(eval_time),
        updates_per_s=float(model.num_timesteps / train_time),
        device=str(model.device),
        torch_threads=int(th.get_num_threads()),
        numerics=dict(getattr(model, "numerics", {}) or {}),  # what the updates ran with: compiled, precision
        alpha=float(model.alpha) if getattr(model, "alpha", None) is not None else None,  # not every algorithm has one
        confounder=confounder_label(cfg["confounder"]),
        dataset=str(dataset_path),
        versions=dict(
            sb3_cfql=sb3_cfql.__version__,
            stable_baselines3=stable_baselines3.__version__,
            torch=th.__version__,
            python=platform.python_version(),
        ),
        host=platform.node(),
        finished_at=datetime.now(timezone.utc).isoformat(timespec="seconds"),
    )


CLI_DESCRIPTION = """Train one algorithm on one OGBench task for one or more seeds, rl-zoo style.

Run it from the repository's root folder (benchmarks/ is not installed with the package). Cost of the defaults:
--conf None reads hyperparams/<algo>.yml, the papers' settings: 500K updates of 4 x 512 networks on pixels,
1M on states, a GPU job (the pixel agent runs 0.5-0.8 updates/s on 2 CPU cores, docs/speed.md: more than a
week for 500K), and a dataset missing from the OGBench folder is generated at OGBench's size (1000
episodes: about half an hour for states, days for pixels; download the files first to skip that).
--conf cpu is the CPU suite (30K updates of 3 x 256 networks, compiled, on generated 100-episode datasets;
about an hour for --algo cfql and fql over its four tasks); --smoke runs a few hundred updates of tiny
networks on a tiny generated dataset, never compiled (a minute or so).
"""


def build_parser() -> argparse.ArgumentParser:
    from sb3_cfql.data.cli import HelpFormatter

    p = argparse.ArgumentParser(
        prog="python -m benchmarks.run", description=CLI_DESCRIPTION, formatter_class=HelpFormatter
    )
    p.add_argument("--algo", required=True, choices=algo_names(), help="a registered algorithm (sb3_cfql.ALGOS)")
    p.add_argument("--env", required=True, help="env id (a key of the hyperparameter file, optionally with @tag)")
    p.add_argument("--seeds", type=int, default=1, help="number of seeds (run folders <env>_<seed>)")
    p.add_argument("--first-seed", type=int, default=1, help="first seed (rl-zoo's first run id)")
    p.add_argument(
        "--conf",
        default=None,
        help="configuration name (hyperparams/<algo>_<conf>.yml: cpu, o2o, o2o_cpu) or a .yml path; "
        "None: hyperparams/<algo>.yml, the papers' settings (a GPU job)",
    )
    p.add_argument("--n-timesteps", type=int, default=None, help="override the number of updates (None: the file's)")
    p.add_argument("--log-folder", default="logs", help="where the run folders go")
    p.add_argument("--device", default="auto", help="torch device (auto: CUDA when available)")
    p.add_argument(
        "--smoke",
        action="store_true",
        help="a few hundred updates of tiny networks on a tiny generated dataset, never compiled",
    )
    p.add_argument("--hyperparams", nargs="*", default=None, metavar="KEY=VALUE", help="override entries (YAML values)")
    p.add_argument("--data-dir", default=None, help="dataset folder (None: $OGBENCH_DATA_DIR or ~/.ogbench/data)")
    p.add_argument("--data-workers", type=int, default=2, help="worker processes when a dataset is generated")
    p.add_argument("--num-threads", type=int, default=1, help="torch threads (0: leave torch's default)")
    p.add_argument(
        "--force",
        action="store_true",
        help="rerun seeds whose folder exists, complete or not, whatever configuration it holds",
    )
    p.add_argument(
        "--tag",
        default=None,
        help="variant tag of the run's key (<env>@TAG); None: one naming the command-line changes",
    )
    p.add_argument("--quiet", action="store_true", help="no stdout log table (log.txt and progress.csv are kept)")
    return p


def main(argv: Optional[Sequence[str]] = None) -> List[Dict[str, Any]]:
    args = build_parser().parse_args(argv)
    overrides = parse_overrides(args.hyperparams)
    results = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        try:
            results.append(
                run_one(
                    args.algo,
                    args.env,
                    seed,
                    conf=args.conf,
                    log_folder=args.log_folder,
                    n_timesteps=args.n_timesteps,
                    device=args.device,
                    smoke=args.smoke,
                    overrides=overrides,
                    data_dir=args.data_dir,
                    num_threads=args.num_threads or None,
                    data_workers=args.data_workers,
                    force=args.force,
                    quiet=args.quiet,
                    args={**vars(args), "seed": seed, "argv": list(argv) if argv is not None else sys.argv[1:]},
                    tag=args.tag,
                )
            )
        except RunConflictError as e:
            raise SystemExit(f"[benchmarks] {e}") from e
    return results


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.run``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from benchmarks.common import HyperparamsError
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.run", argv, errors=(HyperparamsError, RunConflictError))


if __name__ == "__main__":
    sys.exit(cli())
