"""Tables and plots from benchmark run folders, in the layout of the paper's tables.

Usage::

    python -m benchmarks.report --log-folder logs --out results/ [--reps 2000] [--no-paper]
    python -m benchmarks.report logs/cfql/cube-single-singletask-task2-v0_1 --out results-run   # one run
    python -m benchmarks.report path/to/progress.csv --out curves      # SB3 csv log of one learn call
    python -m benchmarks.report path/to/tensorboard_log --out curves   # TensorBoard events (needs tensorboard)

Reads every complete run folder ``<log-folder>/<algo>/<env>_<seed>/`` (one with ``result.json``; incomplete
ones are listed and left out). The score of a run is its final success rate: the mean success over the
episodes of its last evaluation in ``evaluations.npz``. Rows are named by the run's key (the env id with its
``@tag``, which names the command-line overrides of the run). Under each table the report states the
settings (from each run's ``fingerprint.json``, or ``config.yml`` for older runs) shared by all its runs,
those that differ between algorithms and those that differ between its rows. Writes to ``--out``:

- ``per_task.md`` / ``.csv``: mean ± std over seeds of the final success rate (%) per env and algorithm,
  bold within 95% of the best mean of the row (the paper's "full offline" table); for the paper's pixel
  tasks, the paper's FQL and CFQL numbers as extra columns;
- ``per_family.md`` / ``.csv``: per family (tasks of one env family and variant tag): for each seed the mean
  over the family's tasks, then mean ± std over seeds; bold within 95% of the best; a "Normalized mean" row:
  the sum over families of an algorithm's means divided by FQL's (the paper's "aggregated" table: this
  reproduces its normalized row, e.g. 1.21 for CFQL);
- ``aggregate.md`` / ``.csv``: IQM, mean, median and optimality gap of the final success rates with 95%
  stratified-bootstrap confidence intervals (``rliable`` when installed, otherwise the same estimator in
  numpy, named in the table);
- ``learning_curves.png`` (success vs updates per env, mean ± std over seeds), ``families.png`` (bar chart
  per family), ``aggregate.png`` (IQM and mean with their intervals);
- ``summary.md``: the three tables, also printed;
- for runs with an online phase (``online_timesteps``): ``online_curves.png`` and ``online.md``, the
  offline-then-online curves with the switch marked (:mod:`benchmarks.online_report`).

Given one run folder, the same tables for that run alone, plus ``training_curves.png`` (every numeric
column of its ``progress.csv``). Given an SB3 ``progress.csv`` (or a folder holding one, as written by
``configure(folder, ["csv"])``) or a TensorBoard log (event files; read with ``tensorboard``'s
``EventAccumulator``), ``training_curves.png`` and a ``summary.md`` table of each metric's last value.

Standard deviations are over seeds (numpy's population std, ``ddof=0``).
"""

from __future__ import annotations

import argparse
import csv
import json
import re
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from benchmarks.common import (
    EVALUATIONS_FILE,
    FINGERPRINT_FILE,
    RESULT_FILE,
    flatten_dict,
    parse_run_dir,
    read_fingerprint,
    split_env_key,
)
from benchmarks.online_report import write_online_report

BOLD_FRACTION = 0.95  # bold within 95% of the best, as the paper
PAPER_ALGOS = ("fql", "cfql")  # the algorithms of the paper's tables
PROGRESS_FILE = "progress.csv"

# The paper's "full offline" table (final success %, mean over 4 seeds), FQL and Causal-FQL columns.
PAPER_PIXEL = {
    "visual-cube-single": ((81, 85), (58, 81), (73, 84), (63, 74), (49, 79)),
    "visual-cube-double": ((23, 43), (0, 2), (4, 4), (0, 1), (4, 4)),
    "visual-scene": ((98, 100), (86, 92), (22, 22), (1, 2), (0, 0)),
    "visual-puzzle-3x3": ((94, 98), (0, 1), (0, 3), (5, 8), (1, 19)),
    "visual-puzzle-4x4": ((33, 37), (1, 4), (16, 18), (2, 6), (1, 1)),
}
PAPER_RESULTS: Dict[str, Dict[str, float]] = {
    f"{family}-singletask-task{i + 1}-v0": {"fql": float(fql), "cfql": float(cfql)}
    for family, rows in PAPER_PIXEL.items()
    for i, (fql, cfql) in enumerate(rows)
}
# The paper's "aggregated" table (mean over the 5 tasks of a family).
PAPER_FAMILIES = {
    "visual-cube-single-singletask": {"fql": 65.0, "cfql": 81.0},
    "visual-cube-double-singletask": {"fql": 6.0, "cfql": 11.0},
    "visual-scene-singletask": {"fql": 41.0, "cfql": 43.0},
    "visual-puzzle-3x3-singletask": {"fql": 20.0, "cfql": 26.0},
    "visual-puzzle-4x4-singletask": {"fql": 11.0, "cfql": 13.0},
}


# ------------------------------------------------------------------------------------------ loading
def load_run(folder: Path, algo: str, env_key: str, seed: int) -> Optional[Dict[str, Any]]:
    """One run: algo, env (the run key), seed, final success, learning curve, ``result.json`` (``{}`` when
    absent) and ``settings`` (:func:`run_settings`); None without a success curve in ``evaluations.npz``."""
    if not (folder / EVALUATIONS_FILE).is_file():
        return None
    result = {}
    if (folder / RESULT_FILE).is_file():
        with open(folder / RESULT_FILE) as f:
            result = json.load(f)
    with np.load(folder / EVALUATIONS_FILE) as data:
        timesteps = np.asarray(data["timesteps"])
        key = "successes" if "successes" in data.files else None
        values = np.asarray(data[key], dtype=float) if key else None
    if values is None or len(timesteps) == 0:
        return None
    curve = values.mean(axis=1)
    return dict(algo=algo, env=env_key, seed=seed, final=float(curve[-1]), timesteps=timesteps, curve=curve,
                result=result, settings=run_settings(folder), folder=str(folder))


def load_runs(log_folder: str) -> Tuple[List[Dict[str, Any]], List[str]]:
    """Complete runs (see :func:`load_run`) and the incomplete run folders."""
    runs, incomplete = [], []
    for folder in sorted(Path(log_folder).glob("*/*_*")):
        if not folder.is_dir():
            continue
        try:
            algo, env_key, seed = parse_run_dir(folder)
        except ValueError:
            continue
        run = load_run(folder, algo, env_key, seed) if (folder / RESULT_FILE).is_file() else None
        if run is None:
            incomplete.append(str(folder))
        else:
            runs.append(run)
    return runs, incomplete


def run_settings(folder: Path) -> Optional[Dict[str, Any]]:
    """The settings of a run as flat ``key: value`` (``policy_kwargs.net_arch``, ...): its resolved
    configuration from ``fingerprint.json`` (or ``<key>/config.yml`` for runs written before
    fingerprints) and its dataset as ``"<file name> (<first 12 digits of the SHA-256>)"``; None when the
    folder has neither file."""
    stored = read_fingerprint(folder)
    if stored is None:
        return None
    settings = flatten_dict(stored.get("compared", {}).get("config", {}))
    dataset = stored.get("compared", {}).get("dataset", {})
    if dataset.get("sha256"):
        name = Path(stored.get("dataset_path") or "dataset").name
        settings["dataset file"] = f"{name} ({dataset['sha256'][:12]})"
    return settings


def family_group(env_key: str) -> str:
    """``visual-cube-single-singletask-task2-v0@tag`` -> ``visual-cube-single-singletask@tag``."""
    env_id, tag = split_env_key(env_key)
    group = re.sub(r"-task\d+-v\d+$", "", env_id)
    return f"{group}@{tag}" if tag else group


def _registry() -> Dict[str, Any]:
    from sb3_cfql.registry import ALGOS

    return ALGOS


def ordered_algos(algos: Sequence[str]) -> List[str]:
    """The algorithms present, in the registry's order (``sb3_cfql.ALGOS``), unregistered ones after."""
    order = list(_registry())
    known = [a for a in order if a in algos]
    return known + sorted(a for a in set(algos) if a not in order)


def label(algo: str) -> str:
    """The registered class name (``CFQL``), else the name in capitals."""
    cls = _registry().get(algo)
    return cls.__name__ if cls is not None else algo.upper()


# ------------------------------------------------------------------------------------------- tables
def per_task(runs: Sequence[Dict[str, Any]]) -> Dict[str, Dict[str, Dict[str, Any]]]:
    """``{env: {algo: {mean, std, n, seeds}}}`` of final success rates in %."""
    table: Dict[str, Dict[str, Dict[str, Any]]] = {}
    for env in sorted({r["env"] for r in runs}):
        table[env] = {}
        for algo in ordered_algos([r["algo"] for r in runs]):
            scores = {r["seed"]: 100.0 * r["final"] for r in runs if r["env"] == env and r["algo"] == algo}
            if scores:
                values = np.array(list(scores.values()))
                table[env][algo] = dict(mean=float(values.mean()), std=float(values.std()), n=len(values),
                                        seeds=scores)
    return table


def per_family(task_table: Dict[str, Dict[str, Dict[str, Any]]]) -> Dict[str, Dict[str, Dict[str, Any]]]:
    """``{group: {algo: {mean, std, n_seeds, n_tasks}}}``: per seed the mean over the group's tasks, then
    mean ± std over seeds."""
    groups: Dict[str, List[str]] = {}
    for env in task_table:
        groups.setdefault(family_group(env), []).append(env)
    out: Dict[str, Dict[str, Dict[str, Any]]] = {}
    for group, envs in sorted(groups.items()):
        out[group] = {}
        algos = ordered_algos([a for env in envs for a in task_table[env]])
        for algo in algos:
            per_seed: Dict[int, List[float]] = {}
            for env in envs:
                for seed, score in task_table[env].get(algo, {}).get("seeds", {}).items():
                    per_seed.setdefault(seed, []).append(score)
            if not per_seed:
                continue
            seed_means = np.array([np.mean(v) for v in per_seed.values()])
            n_tasks = sum(1 for env in envs if algo in task_table[env])
            out[group][algo] = dict(mean=float(seed_means.mean()), std=float(seed_means.std()),
                                    n_seeds=len(seed_means), n_tasks=n_tasks)
    return out


def normalized_mean(family_table: Dict[str, Dict[str, Dict[str, Any]]], reference: str = "fql") -> Dict[str, Optional[float]]:
    """Sum over families of an algorithm's mean divided by the reference's, over families both have."""
    algos = ordered_algos([a for row in family_table.values() for a in row])
    out: Dict[str, Optional[float]] = {}
    for algo in algos:
        shared = [row for row in family_table.values() if algo in row and reference in row]
        denom = sum(row[reference]["mean"] for row in shared)
        out[algo] = (sum(row[algo]["mean"] for row in shared) / denom) if shared and denom > 0 else None
    return out


def bold_set(row: Dict[str, Dict[str, Any]]) -> set:
    """Algorithms of a row whose mean is within 95% of the row's best (all of them when the best is 0)."""
    if not row:
        return set()
    best = max(v["mean"] for v in row.values())
    return {a for a, v in row.items() if v["mean"] >= BOLD_FRACTION * best}


def _cell(v: Optional[Dict[str, Any]], bold: bool) -> str:
    if v is None:
        return "–"
    n_seeds = v.get("n", v.get("n_seeds", 2))
    # One seed has no spread to report: "55" rather than a misleading "55 ± 0".
    text = f"{v['mean']:.0f}" if n_seeds == 1 else f"{v['mean']:.0f} ± {v['std']:.0f}"
    return f"**{text}**" if bold else text


_ABSENT = "–"


def _fmt(value: Any) -> str:
    if value is _ABSENT or isinstance(value, str):
        return str(value)
    return json.dumps(value, sort_keys=True)


def settings_markdown(runs: Sequence[Dict[str, Any]], row_of, row_title: str,
                      row_order: Optional[Sequence[str]] = None) -> str:
    """What a table compares: the settings shared by all its runs, those that differ between algorithms
    (the same for all runs of each algorithm), and a table of those that differ between its rows.

    :param runs: the runs of the table (each with ``settings``, see :func:`run_settings`)
    :param row_of: the row label of a run
    :param row_title: the name of the rows' column
    :param row_order: the rows in the table's order (default: sorted)
    """
    known = [r for r in runs if r.get("settings") is not None]
    lines = []
    if len(known) < len(runs):
        lines.append(f"{len(runs) - len(known)} run(s) have neither {FINGERPRINT_FILE} nor config.yml: "
                     "their settings are unknown and not compared below.")
    if not known:
        return "\n\n".join(lines)

    def value(run, key):
        return run["settings"].get(key, _ABSENT)

    def same(group, key):
        return len({_fmt(value(r, key)) for r in group}) == 1

    keys = sorted(set().union(*(r["settings"] for r in known)))
    algos = ordered_algos([r["algo"] for r in known])
    by_algo = {a: [r for r in known if r["algo"] == a] for a in algos}
    shared = [k for k in keys if same(known, k)]
    per_algo = [k for k in keys if k not in shared and len(algos) > 1 and all(same(g, k) for g in by_algo.values())]
    per_row = [k for k in keys if k not in shared and k not in per_algo]
    lines.append(f"Settings shared by all {len(known)} runs: "
                 + (", ".join(f"`{k}={_fmt(value(known[0], k))}`" for k in shared) or "none") + ".")
    if per_algo:
        lines.append("Settings that differ between algorithms: " + "; ".join(
            f"`{k}` (" + ", ".join(f"{label(a)} {_fmt(value(g[0], k))}" for a, g in by_algo.items()) + ")"
            for k in per_algo) + ".")
    if not per_row:
        lines.append("No other setting differs between the rows.")
        return "\n\n".join(lines)
    rows: Dict[str, List[Dict[str, Any]]] = {}
    for r in known:
        rows.setdefault(row_of(r), []).append(r)
    order = list(row_order or [])
    rows = dict(sorted(rows.items(), key=lambda kv: (order.index(kv[0]) if kv[0] in order else len(order), kv[0])))
    table = ["| " + " | ".join([row_title] + [f"`{k}`" for k in per_row]) + " |", "|" + "---|" * (len(per_row) + 1)]
    for row, group in rows.items():
        cells = [f"`{row}`"]
        for k in per_row:
            if same(group, k):
                cells.append(_fmt(value(group[0], k)))
                continue
            groups = [[r for r in group if r["algo"] == a] for a in algos]
            groups = [g for g in groups if g]
            if all(same(g, k) for g in groups):  # differs between the algorithms of this row only
                cells.append("; ".join(f"{label(g[0]['algo'])}: {_fmt(value(g[0], k))}" for g in groups))
            else:  # differs between the tasks (or seeds) of this row
                cells.append(" / ".join(sorted({_fmt(value(r, k)) for r in group})))
        table.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    lines.append(f"Settings that differ between the rows ({len(per_row)}); in a cell, `a / b` lists the values of "
                 f"the row's runs (tasks, seeds) and `{label(algos[0])}: a; ...` those of its algorithms:\n\n"
                 + "\n".join(table))
    return "\n\n".join(lines)


def task_markdown(task_table, algos, paper: bool) -> str:
    paper_cols = paper and any(env in PAPER_RESULTS for env in task_table)
    head = ["Task"] + [label(a) for a in algos] + ["seeds"]
    if paper_cols:
        head += [f"{label(a)} (paper)" for a in PAPER_ALGOS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for env, row in task_table.items():
        bold = bold_set(row)
        seeds = sorted({v["n"] for v in row.values()})
        cells = [f"`{env}`"] + [_cell(row.get(a), a in bold) for a in algos] + ["/".join(map(str, seeds))]
        if paper_cols:
            ref = PAPER_RESULTS.get(env)
            cells += [f"{ref[a]:.0f}" if ref else "–" for a in PAPER_ALGOS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def family_markdown(family_table, algos, norm, paper: bool) -> str:
    paper_cols = paper and any(g in PAPER_FAMILIES for g in family_table)
    head = ["Family"] + [label(a) for a in algos]
    if paper_cols:
        head += [f"{label(a)} (paper)" for a in PAPER_ALGOS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for group, row in family_table.items():
        bold = bold_set(row)
        n_tasks = max((v["n_tasks"] for v in row.values()), default=0)
        cells = [f"`{group}` ({n_tasks} task{'s' if n_tasks != 1 else ''})"] + [_cell(row.get(a), a in bold) for a in algos]
        if paper_cols:
            ref = PAPER_FAMILIES.get(group)
            cells += [f"{ref[a]:.0f}" if ref else "–" for a in PAPER_ALGOS]
        lines.append("| " + " | ".join(cells) + " |")
    best = max((v for v in norm.values() if v is not None), default=None)
    cells = ["**Normalized mean** (vs FQL)"]
    for a in algos:
        v = norm.get(a)
        text = "–" if v is None else f"{v:.2f}"
        cells.append(f"**{text}**" if v is not None and best is not None and v >= BOLD_FRACTION * best and len(algos) > 1 else text)
    if paper_cols:
        cells += ["1.00", "1.21"]
    lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------- aggregate
AGGREGATE_METRICS = ("IQM", "Mean", "Median", "Optimality gap")


def _iqm(x: np.ndarray) -> float:
    # scipy.stats.trim_mean(x, 0.25) on the flattened scores, as rliable's aggregate_iqm.
    flat = np.sort(np.asarray(x, dtype=float).ravel())
    cut = int(0.25 * flat.size)
    return float(flat[cut: flat.size - cut].mean())


def _metrics_numpy(x: np.ndarray) -> np.ndarray:
    # As rliable: IQM and mean over all runs x tasks, median of the per-task means, optimality gap to 1.
    return np.array([_iqm(x), x.mean(), np.median(x.mean(axis=0)), np.mean(np.maximum(1.0 - x, 0.0))])


def score_matrices(runs: Sequence[Dict[str, Any]]) -> Tuple[Dict[str, np.ndarray], List[str]]:
    """Per algorithm a ``(n_seeds, n_tasks)`` matrix of final success rates in [0, 1], over the envs every
    algorithm has and the seeds every one of those (algo, env) has."""
    algos = ordered_algos([r["algo"] for r in runs])
    envs = sorted(set.intersection(*[{r["env"] for r in runs if r["algo"] == a} for a in algos])) if algos else []
    out = {}
    for algo in algos:
        seed_sets = [{r["seed"] for r in runs if r["algo"] == algo and r["env"] == e} for e in envs]
        seeds = sorted(set.intersection(*seed_sets)) if seed_sets else []
        if not seeds:
            continue
        lookup = {(r["env"], r["seed"]): r["final"] for r in runs if r["algo"] == algo}
        out[algo] = np.array([[lookup[(e, s)] for e in envs] for s in seeds])
    return out, envs


def aggregate(scores: Dict[str, np.ndarray], reps: int = 2000, seed: int = 0, use_rliable: bool = True) -> Tuple[Dict[str, Any], str]:
    """Point estimates and 95% stratified-bootstrap intervals of :data:`AGGREGATE_METRICS` per algorithm."""
    why = "rliable not installed"
    if use_rliable:
        try:
            from rliable import library as rly
            from rliable import metrics
        except Exception as e:  # absent, or broken by its own dependencies (arch vs pandas 3)
            why = f"rliable unavailable: {type(e).__name__}"
        else:

            def func(x):
                return np.array([metrics.aggregate_iqm(x), metrics.aggregate_mean(x), metrics.aggregate_median(x),
                                 metrics.aggregate_optimality_gap(x)])

            np.random.seed(seed)  # rliable's bootstrap draws from numpy's global generator
            points, intervals = rly.get_interval_estimates(scores, func, reps=reps)
            out = {a: dict(point=np.asarray(points[a]), low=np.asarray(intervals[a])[0], high=np.asarray(intervals[a])[1],
                           n_runs=scores[a].shape[0], n_tasks=scores[a].shape[1]) for a in scores}
            return out, f"rliable stratified bootstrap, {reps} reps"
    else:
        why = "rliable not used"
    rng = np.random.default_rng(seed)
    out = {}
    for algo, x in scores.items():
        n_runs, n_tasks = x.shape
        samples = np.empty((reps, len(AGGREGATE_METRICS)))
        for i in range(reps):
            # Stratified: resample the runs of each task independently.
            idx = rng.integers(0, n_runs, size=(n_runs, n_tasks))
            samples[i] = _metrics_numpy(np.take_along_axis(x, idx, axis=0))
        low, high = np.percentile(samples, [2.5, 97.5], axis=0)
        out[algo] = dict(point=_metrics_numpy(x), low=low, high=high, n_runs=n_runs, n_tasks=n_tasks)
    return out, f"numpy stratified bootstrap ({why}), {reps} reps"


def aggregate_markdown(agg: Dict[str, Any], method: str, envs: Sequence[str]) -> str:
    head = ["Algorithm", "runs x tasks"] + [f"{m} (%)" for m in AGGREGATE_METRICS]
    lines = [f"Final success rate over {len(envs)} task(s) ({', '.join(f'`{e}`' for e in envs)}); 95% CIs: {method}.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for algo, v in agg.items():
        cells = [label(algo), f"{v['n_runs']} x {v['n_tasks']}"]
        cells += [f"{100 * p:.1f} [{100 * lo:.1f}, {100 * hi:.1f}]" for p, lo, hi in zip(v["point"], v["low"], v["high"])]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


# -------------------------------------------------------------------------------------------- plots
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


COLORS = {"fql": "#1f77b4", "cfql": "#d62728"}


def color(algo: str) -> str:
    """The paper's colours for FQL and CFQL, matplotlib's cycle (from its third colour) for the others."""
    order = list(_registry())
    return COLORS.get(algo) or f"C{(order.index(algo) + 2 if algo in order else len(order) + 2) % 10}"


def plot_learning_curves(runs: Sequence[Dict[str, Any]], path: Path) -> None:
    plt = _plt()
    envs = sorted({r["env"] for r in runs})
    algos = ordered_algos([r["algo"] for r in runs])
    ncols = min(4, len(envs))
    nrows = int(np.ceil(len(envs) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(4.2 * ncols, 3.2 * nrows), squeeze=False)
    for ax, env in zip(axes.flat, envs):
        for algo in algos:
            group = [r for r in runs if r["env"] == env and r["algo"] == algo]
            if not group:
                continue
            steps = group[0]["timesteps"]
            curves = np.array([100 * r["curve"] for r in group if np.array_equal(r["timesteps"], steps)])
            mean, std = curves.mean(axis=0), curves.std(axis=0)
            algo_color = color(algo)
            ax.plot(steps, mean, marker="o", ms=3, color=algo_color, label=f"{label(algo)} ({len(curves)} seeds)")
            ax.fill_between(steps, mean - std, mean + std, color=algo_color, alpha=0.2)
        ax.set_title(env.replace("-singletask", ""), fontsize=9)
        ax.set_ylim(-3, 103)
        ax.set_xlabel("updates")
        ax.set_ylabel("success (%)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper left")
    for ax in list(axes.flat)[len(envs):]:
        ax.set_visible(False)
    fig.suptitle("Success rate during training (mean ± std over seeds)", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_families(family_table: Dict[str, Dict[str, Dict[str, Any]]], path: Path) -> None:
    plt = _plt()
    groups = list(family_table)
    algos = ordered_algos([a for row in family_table.values() for a in row])
    width = 0.8 / max(len(algos), 1)
    fig, ax = plt.subplots(figsize=(max(5.0, 1.6 * len(groups) + 2), 4.2))
    x = np.arange(len(groups))
    for i, algo in enumerate(algos):
        means = [family_table[g].get(algo, {}).get("mean", np.nan) for g in groups]
        stds = [family_table[g].get(algo, {}).get("std", 0.0) for g in groups]
        bars = ax.bar(x + (i - (len(algos) - 1) / 2) * width, means, width, yerr=stds, capsize=3,
                      color=color(algo), label=label(algo))
        for bar, m, sd in zip(bars, means, stds):
            if np.isfinite(m):  # above the error bar
                ax.annotate(f"{m:.0f}", (bar.get_x() + bar.get_width() / 2, m + sd), ha="center", va="bottom", fontsize=8,
                            xytext=(0, 2), textcoords="offset points")
    ax.set_xticks(x)
    ax.set_xticklabels([g.replace("-singletask", "").replace("@", "\n@") for g in groups], fontsize=8)
    ax.set_ylabel("final success (%)")
    ax.set_ylim(0, 105)
    ax.set_title("Final success per family (mean ± std over seeds)", fontsize=11)
    ax.legend()
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_aggregate(agg: Dict[str, Any], method: str, path: Path) -> None:
    plt = _plt()
    metrics = ("IQM", "Mean")
    fig, axes = plt.subplots(1, len(metrics), figsize=(4.0 * len(metrics), 0.6 * len(agg) + 1.6), squeeze=False)
    algos = list(agg)
    for ax, metric in zip(axes.flat, metrics):
        j = AGGREGATE_METRICS.index(metric)
        for i, algo in enumerate(algos):
            v = agg[algo]
            lo, hi, p = 100 * v["low"][j], 100 * v["high"][j], 100 * v["point"][j]
            ax.barh(i, hi - lo, left=lo, height=0.5, color=color(algo), alpha=0.6)
            ax.plot([p, p], [i - 0.25, i + 0.25], color="black")
        ax.set_yticks(range(len(algos)))
        ax.set_yticklabels([label(a) for a in algos])
        ax.set_xlabel(f"{metric} success (%)")
        ax.set_xlim(-2, 102)
        ax.grid(axis="x", alpha=0.3)
    fig.suptitle(f"95% CIs ({method.split(',')[0]})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ------------------------------------------------------------------------------ one run, one learn call
def source_kind(path: str) -> str:
    """What ``path`` is: ``"run"`` (a run folder: ``evaluations.npz``, ``result.json`` or
    ``fingerprint.json`` in it), ``"logs"`` (a log folder of ``<algo>/<env>_<seed>/`` run folders),
    ``"csv"`` (an SB3 ``progress.csv``, or a folder whose only log is one) or ``"tensorboard"`` (event
    files ``events.out.tfevents.*``, in the folder or below it)."""
    p = Path(path)
    if p.is_file():
        if p.suffix == ".csv":
            return "csv"
        if p.name.startswith("events.out.tfevents"):
            return "tensorboard"
        raise SystemExit(f"{path}: expected a folder, a progress.csv or a TensorBoard event file")
    if not p.is_dir():
        raise SystemExit(f"{path}: no such folder or file")
    if any((p / name).is_file() for name in (EVALUATIONS_FILE, RESULT_FILE, FINGERPRINT_FILE)):
        return "run"
    if any(q.is_dir() for q in p.glob("*/*_*")):
        return "logs"
    if (p / PROGRESS_FILE).is_file():
        return "csv"
    if next(p.rglob("events.out.tfevents.*"), None) is not None:
        return "tensorboard"
    raise SystemExit(f"{path}: neither run folders (<algo>/<env>_<seed>/), a run folder ({EVALUATIONS_FILE}), "
                     f"a {PROGRESS_FILE} nor TensorBoard event files")


def single_run(folder: Path) -> Dict[str, Any]:
    """The run of one run folder (complete or still running); named as :func:`parse_run_dir` reads its
    path, or ``run/<folder name>`` for another folder with an ``evaluations.npz``."""
    try:
        algo, env_key, seed = parse_run_dir(folder.resolve())
    except ValueError:
        algo, env_key, seed = "run", folder.resolve().name, 0
    run = load_run(folder, algo, env_key, seed)
    if run is None:
        raise SystemExit(f"{folder}: no success curve yet ({EVALUATIONS_FILE} missing, empty or without "
                         f"'successes'); its {PROGRESS_FILE} alone: python -m benchmarks.report {folder / PROGRESS_FILE}")
    return run


Scalars = Dict[str, Tuple[np.ndarray, np.ndarray]]


def read_progress_csv(path: Path) -> Scalars:
    """Every numeric column of an SB3 ``progress.csv`` as ``name -> (steps, values)``, over the rows where it
    has a value; steps from ``time/total_timesteps`` (the row number when absent)."""
    path = Path(path)
    if path.is_dir():
        path = path / PROGRESS_FILE
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"{path}: no rows (SB3 writes one per log_interval)")

    def number(text: Optional[str]) -> float:
        try:
            return float(text) if text not in (None, "") else np.nan
        except ValueError:
            return np.nan

    columns = {name: np.array([number(r.get(name)) for r in rows]) for name in rows[0]}
    steps = columns.get("time/total_timesteps", np.arange(1, len(rows) + 1, dtype=float))
    out: Scalars = {}
    for name, values in columns.items():
        keep = np.isfinite(values) & np.isfinite(steps)
        if name != "time/total_timesteps" and keep.any():
            out[name] = (steps[keep], values[keep])
    if not out:
        raise SystemExit(f"{path}: no numeric column")
    return out


def read_tensorboard(path: Path) -> Scalars:
    """The scalars of a TensorBoard log of one ``learn`` call (an event file, or the one folder holding event
    files at or below ``path``), with ``tensorboard``'s ``EventAccumulator``."""
    try:
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    except ImportError as e:
        raise SystemExit(f"{path}: reading TensorBoard event files needs the tensorboard package "
                         "(pip install tensorboard), or give the run's progress.csv instead") from e
    path = Path(path)
    if path.is_dir():
        folders = sorted({f.parent for f in path.rglob("events.out.tfevents.*")})
        if len(folders) != 1:
            raise SystemExit(f"{path}: {len(folders)} folders with event files ({', '.join(map(str, folders))}); "
                             "give the one of the learn call to plot")
        path = folders[0]
    acc = EventAccumulator(str(path), size_guidance={"scalars": 0})
    acc.Reload()
    out: Scalars = {}
    for tag in acc.Tags().get("scalars", []):
        events = acc.Scalars(tag)
        out[tag] = (np.array([e.step for e in events], dtype=float), np.array([e.value for e in events], dtype=float))
    if not out:
        raise SystemExit(f"{path}: no scalar in the event files")
    return out


def _metric_order(name: str) -> Tuple[int, str]:
    prefix = name.split("/")[0]
    return ({"eval": 0, "rollout": 1, "train": 2}.get(prefix, 3), name)


def scalars_markdown(scalars: Scalars) -> str:
    """One row per metric: points, last step, last value, min and max."""
    lines = ["| metric | points | last step | last | min | max |", "|---|---|---|---|---|---|"]
    for name in sorted(scalars, key=_metric_order):
        steps, values = scalars[name]
        lines.append(f"| `{name}` | {len(values)} | {steps[-1]:.0f} | {values[-1]:.4g} | {values.min():.4g} | "
                     f"{values.max():.4g} |")
    return "\n".join(lines)


def plot_scalars(scalars: Scalars, path: Path, title: str, max_panels: int = 24) -> None:
    """One panel per metric (eval, rollout and train first), value against steps."""
    plt = _plt()
    names = sorted(scalars, key=_metric_order)[:max_panels]
    ncols = min(4, len(names))
    nrows = int(np.ceil(len(names) / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.6 * ncols, 2.6 * nrows), squeeze=False)
    for ax, name in zip(axes.flat, names):
        steps, values = scalars[name]
        ax.plot(steps, values, marker="o" if len(values) < 30 else None, ms=3)
        ax.set_title(name, fontsize=8)
        ax.set_xlabel("steps", fontsize=7)
        ax.tick_params(labelsize=7)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def curves_report(source: str, out: str, kind: str, plots: bool = True) -> str:
    """``training_curves.png`` and ``summary.md`` of an SB3 ``progress.csv`` or a TensorBoard log."""
    scalars = read_progress_csv(Path(source)) if kind == "csv" else read_tensorboard(Path(source))
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    if plots:
        plot_scalars(scalars, out_dir / "training_curves.png", str(source))
    origin = "SB3 progress.csv" if kind == "csv" else "TensorBoard log"
    summary = "\n".join([f"# Training curves ({origin}: {source})", "", f"{len(scalars)} metrics"
                         + ("; plotted in training_curves.png." if plots else "."), "", scalars_markdown(scalars), ""])
    (out_dir / "summary.md").write_text(summary)
    return summary


def aggregate_runs(runs: Sequence[Dict[str, Any]], envs: Sequence[str], algos: Sequence[str]) -> List[Dict[str, Any]]:
    """The runs :func:`score_matrices` uses: the shared envs, and per algorithm the seeds all of them have."""
    out = []
    for algo in algos:
        seed_sets = [{r["seed"] for r in runs if r["algo"] == algo and r["env"] == e} for e in envs]
        seeds = set.intersection(*seed_sets) if seed_sets else set()
        out += [r for r in runs if r["algo"] == algo and r["env"] in envs and r["seed"] in seeds]
    return out


# --------------------------------------------------------------------------------------------- main
def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def make_report(log_folder: str, out: str, reps: int = 2000, paper: bool = True, plots: bool = True,
                use_rliable: bool = True) -> str:
    """Write every table and plot; return the Markdown summary.

    :param log_folder: a log folder (``<algo>/<env>_<seed>/`` inside), one run folder, an SB3
        ``progress.csv`` (or a folder with one) or a TensorBoard log (see :func:`source_kind`)
    """
    kind = source_kind(log_folder)
    if kind in ("csv", "tensorboard"):
        return curves_report(log_folder, out, kind, plots=plots)
    if kind == "run":
        runs, incomplete = [single_run(Path(log_folder))], []
    else:
        runs, incomplete = load_runs(log_folder)
    if not runs:
        raise SystemExit(f"no complete run folders (<algo>/<env>_<seed>/result.json) under {log_folder}"
                         + (f"; incomplete: {incomplete}" if incomplete else ""))
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    algos = ordered_algos([r["algo"] for r in runs])
    tasks = per_task(runs)
    families = per_family(tasks)
    norm = normalized_mean(families)
    scores, envs = score_matrices(runs)
    agg, method = aggregate(scores, reps=reps, use_rliable=use_rliable) if scores else ({}, "none")

    task_md = task_markdown(tasks, algos, paper) + "\n\n" + settings_markdown(runs, lambda r: r["env"], "Task")
    family_md = family_markdown(families, algos, norm, paper) + "\n\n" + settings_markdown(
        runs, lambda r: family_group(r["env"]), "Family")
    agg_md = (aggregate_markdown(agg, method, envs) + "\n\n" + settings_markdown(
        aggregate_runs(runs, envs, list(agg)), lambda r: label(r["algo"]), "Algorithm", [label(a) for a in agg])) if agg else \
        "No task is shared by every algorithm."
    (out_dir / "per_task.md").write_text(task_md + "\n")
    (out_dir / "per_family.md").write_text(family_md + "\n")
    (out_dir / "aggregate.md").write_text(agg_md + "\n")
    _write_csv(out_dir / "per_task.csv", ["task", "family", "algo", "n_seeds", "mean", "std", "bold"],
               [[env, family_group(env), a, v["n"], f"{v['mean']:.2f}", f"{v['std']:.2f}", int(a in bold_set(row))]
                for env, row in tasks.items() for a, v in row.items()])
    _write_csv(out_dir / "per_family.csv", ["family", "algo", "n_tasks", "n_seeds", "mean", "std", "bold", "normalized_mean"],
               [[g, a, v["n_tasks"], v["n_seeds"], f"{v['mean']:.2f}", f"{v['std']:.2f}", int(a in bold_set(row)),
                 "" if norm.get(a) is None else f"{norm[a]:.3f}"] for g, row in families.items() for a, v in row.items()])
    _write_csv(out_dir / "aggregate.csv", ["algo", "metric", "point", "ci_low", "ci_high", "n_runs", "n_tasks", "method"],
               [[a, m, f"{v['point'][j]:.4f}", f"{v['low'][j]:.4f}", f"{v['high'][j]:.4f}", v["n_runs"], v["n_tasks"], method]
                for a, v in agg.items() for j, m in enumerate(AGGREGATE_METRICS)])
    online_md = write_online_report(runs, out_dir, plots)  # offline-then-online runs: the switch marked
    if plots:
        plot_learning_curves(runs, out_dir / "learning_curves.png")
        plot_families(families, out_dir / "families.png")
        if agg:
            plot_aggregate(agg, method, out_dir / "aggregate.png")
    extra = []
    if kind == "run":
        run = runs[0]
        state = "complete" if run["result"] else "not finished (no result.json yet)"
        extra = [f"One run folder, {state}: success {100 * run['final']:.0f}% at step {int(run['timesteps'][-1])}.", ""]
        if (Path(log_folder) / PROGRESS_FILE).is_file():
            scalars = read_progress_csv(Path(log_folder) / PROGRESS_FILE)
            if plots:
                plot_scalars(scalars, out_dir / "training_curves.png", f"{run['algo']}/{run['env']} seed {run['seed']}")
            extra += ["## Training log (progress.csv)", "", scalars_markdown(scalars), ""]
    n_seeds = sorted({r["seed"] for r in runs})
    summary = "\n".join([
        f"# Benchmark results ({len(runs)} runs from {log_folder}; seeds {n_seeds})",
        "",
        "Final success rate (%), mean ± std over seeds; bold: within 95% of the best of the row.",
        "",
    ] + extra + online_md + [
        "## Per family",
        "",
        family_md,
        "",
        "## Per task",
        "",
        task_md,
        "",
        "## Aggregate",
        "",
        agg_md,
        "",
    ] + ([f"Incomplete runs left out ({len(incomplete)}): " + ", ".join(incomplete), ""] if incomplete else []))
    (out_dir / "summary.md").write_text(summary)
    return summary


def main(argv: Optional[Sequence[str]] = None) -> None:
    p = argparse.ArgumentParser(prog="python -m benchmarks.report", description=__doc__.split("\n")[0])
    p.add_argument("source", nargs="?", default=None,
                   help="a log folder, one run folder, an SB3 progress.csv or a TensorBoard log (default: --log-folder)")
    p.add_argument("--log-folder", default="logs")
    p.add_argument("--out", default="results")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap repetitions of the confidence intervals")
    p.add_argument("--no-paper", action="store_true", help="leave out the paper's numbers")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--no-rliable", action="store_true", help="use the numpy bootstrap even when rliable is installed")
    args = p.parse_args(argv)
    print(make_report(args.source or args.log_folder, args.out, reps=args.reps, paper=not args.no_paper, plots=not args.no_plots,
                      use_rliable=not args.no_rliable))


if __name__ == "__main__":
    main()
