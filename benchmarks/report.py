"""Tables and plots from benchmark run folders, in the layout of the paper's tables.

Usage::

    python -m benchmarks.report --log-folder logs --out results/ [--reps 2000] [--no-paper]

Reads every complete run folder ``<log-folder>/<algo>/<env>_<seed>/`` (one with ``result.json``; incomplete
ones are listed and left out). The score of a run is its final success rate: the mean success over the
episodes of its last evaluation in ``evaluations.npz``. Writes to ``--out``:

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
- ``summary.md``: the three tables, also printed.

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

from benchmarks.common import EVALUATIONS_FILE, RESULT_FILE, parse_run_dir, split_env_key

ALGO_ORDER = ("fql", "cfql")
ALGO_LABELS = {"fql": "FQL", "cfql": "CFQL"}
BOLD_FRACTION = 0.95  # bold within 95% of the best, as the paper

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
def load_runs(log_folder: str) -> Tuple[List[Dict[str, Any]], List[str]]:
    """Complete runs (algo, env, seed, final success, learning curve) and the incomplete run folders."""
    runs, incomplete = [], []
    for folder in sorted(Path(log_folder).glob("*/*_*")):
        if not folder.is_dir():
            continue
        try:
            algo, env_key, seed = parse_run_dir(folder)
        except ValueError:
            continue
        if not (folder / RESULT_FILE).is_file() or not (folder / EVALUATIONS_FILE).is_file():
            incomplete.append(str(folder))
            continue
        with open(folder / RESULT_FILE) as f:
            result = json.load(f)
        with np.load(folder / EVALUATIONS_FILE) as data:
            timesteps = np.asarray(data["timesteps"])
            key = "successes" if "successes" in data.files else None
            values = np.asarray(data[key], dtype=float) if key else None
        if values is None or len(timesteps) == 0:
            incomplete.append(str(folder))
            continue
        curve = values.mean(axis=1)
        runs.append(dict(algo=algo, env=env_key, seed=seed, final=float(curve[-1]), timesteps=timesteps, curve=curve,
                         result=result))
    return runs, incomplete


def family_group(env_key: str) -> str:
    """``visual-cube-single-singletask-task2-v0@tag`` -> ``visual-cube-single-singletask@tag``."""
    env_id, tag = split_env_key(env_key)
    group = re.sub(r"-task\d+-v\d+$", "", env_id)
    return f"{group}@{tag}" if tag else group


def ordered_algos(algos: Sequence[str]) -> List[str]:
    known = [a for a in ALGO_ORDER if a in algos]
    return known + sorted(a for a in set(algos) if a not in ALGO_ORDER)


def label(algo: str) -> str:
    return ALGO_LABELS.get(algo, algo.upper())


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


def task_markdown(task_table, algos, paper: bool) -> str:
    paper_cols = paper and any(env in PAPER_RESULTS for env in task_table)
    head = ["Task"] + [label(a) for a in algos] + ["seeds"]
    if paper_cols:
        head += [f"{label(a)} (paper)" for a in ("fql", "cfql")]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for env, row in task_table.items():
        bold = bold_set(row)
        seeds = sorted({v["n"] for v in row.values()})
        cells = [f"`{env}`"] + [_cell(row.get(a), a in bold) for a in algos] + ["/".join(map(str, seeds))]
        if paper_cols:
            ref = PAPER_RESULTS.get(env)
            cells += [f"{ref[a]:.0f}" if ref else "–" for a in ("fql", "cfql")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def family_markdown(family_table, algos, norm, paper: bool) -> str:
    paper_cols = paper and any(g in PAPER_FAMILIES for g in family_table)
    head = ["Family"] + [label(a) for a in algos]
    if paper_cols:
        head += [f"{label(a)} (paper)" for a in ("fql", "cfql")]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for group, row in family_table.items():
        bold = bold_set(row)
        n_tasks = max((v["n_tasks"] for v in row.values()), default=0)
        cells = [f"`{group}` ({n_tasks} task{'s' if n_tasks != 1 else ''})"] + [_cell(row.get(a), a in bold) for a in algos]
        if paper_cols:
            ref = PAPER_FAMILIES.get(group)
            cells += [f"{ref[a]:.0f}" if ref else "–" for a in ("fql", "cfql")]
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
    lines = [f"Final success rate over {len(envs)} task(s); 95% CIs: {method}.", "",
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
            color = COLORS.get(algo)
            ax.plot(steps, mean, marker="o", ms=3, color=color, label=f"{label(algo)} ({len(curves)} seeds)")
            ax.fill_between(steps, mean - std, mean + std, color=color, alpha=0.2)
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
                      color=COLORS.get(algo), label=label(algo))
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
            ax.barh(i, hi - lo, left=lo, height=0.5, color=COLORS.get(algo, "gray"), alpha=0.6)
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


# --------------------------------------------------------------------------------------------- main
def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(header)
        writer.writerows(rows)


def make_report(log_folder: str, out: str, reps: int = 2000, paper: bool = True, plots: bool = True,
                use_rliable: bool = True) -> str:
    """Write every table and plot; return the Markdown summary."""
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

    task_md = task_markdown(tasks, algos, paper)
    family_md = family_markdown(families, algos, norm, paper)
    agg_md = aggregate_markdown(agg, method, envs) if agg else "No task is shared by every algorithm."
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
    if plots:
        plot_learning_curves(runs, out_dir / "learning_curves.png")
        plot_families(families, out_dir / "families.png")
        if agg:
            plot_aggregate(agg, method, out_dir / "aggregate.png")
    n_seeds = sorted({r["seed"] for r in runs})
    summary = "\n".join([
        f"# Benchmark results ({len(runs)} runs from {log_folder}; seeds {n_seeds})",
        "",
        "Final success rate (%), mean ± std over seeds; bold: within 95% of the best of the row.",
        "",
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
    p.add_argument("--log-folder", default="logs")
    p.add_argument("--out", default="results")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap repetitions of the confidence intervals")
    p.add_argument("--no-paper", action="store_true", help="leave out the paper's numbers")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--no-rliable", action="store_true", help="use the numpy bootstrap even when rliable is installed")
    args = p.parse_args(argv)
    print(make_report(args.log_folder, args.out, reps=args.reps, paper=not args.no_paper, plots=not args.no_plots,
                      use_rliable=not args.no_rliable))


if __name__ == "__main__":
    main()
