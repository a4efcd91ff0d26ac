"""Tables and plots from benchmark run folders, in the layout of the paper's tables.

Usage::

    python -m benchmarks.report --log-folder logs --out results/ [--reps 2000] [--no-paper] [--docs docs/results.md] [--strict]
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
  tasks, the paper's numbers of the algorithms present as extra columns;
- ``per_family.md`` / ``.csv``: per family (tasks of one env family and variant tag): for each seed the mean
  over the family's tasks, then mean ± std over seeds; bold within 95% of the best; a "Normalized mean" row:
  the sum over families of an algorithm's means divided by FQL's (the paper's "aggregated" table: this
  reproduces its normalized row, e.g. 1.21 for CFQL);
- ``aggregate.md`` / ``.csv``: IQM, mean, median and optimality gap of the final success rates with 95%
  stratified-bootstrap confidence intervals (``rliable`` when installed, otherwise the same estimator in
  numpy, named in the table);
- ``cells.md`` / ``.csv``: per algorithm and run key, the final and best success as the mean over seeds
  with a 95% percentile-bootstrap interval, the seeds, updates/s, wall time and the fingerprint check (every
  seed of a cell has the same configuration and dataset); ``paired.md`` / ``.csv``: CFQL - FQL and Causal
  Value Flows - Value Flows per seed in each condition both have run, with the interval of the mean
  difference and a verdict in words (:mod:`benchmarks.report_results`); ``curves.csv``: each cell's learning
  curve, the mean over seeds and its 95% band at every evaluation step;
- ``paper_pixel.md``: the paper's 25-task pixel table (all seven columns) and its aggregated table, with
  what has been run here per task and the command that runs it on a GPU (:mod:`benchmarks.report_paper`);
- ``learning_curves.png`` (success vs updates per env, mean ± std over seeds), ``families.png`` (bar chart
  per family), ``aggregate.png`` (IQM and mean with their intervals);
- ``summary.md``: the tables, also printed;
- for runs with an online phase (``online_timesteps``): ``online_curves.png`` and ``online.md``, the
  offline-then-online curves with the switch marked (:mod:`benchmarks.report_online`).

``--docs docs/results.md`` also writes the results page (:func:`benchmarks.report_results.write_results_page`):
the commands that reproduce the runs, the confounded comparison with its intervals and verdicts, all
algorithms in one table, the figures in ``docs/results/`` and the paper's table beside this package's runs;
with no finished run it says so. ``--strict`` fails (before writing anything) when the seeds of a cell differ
in configuration or dataset, or cannot be compared.

Given one run folder, the same tables for that run alone, plus ``training_curves.png`` (every numeric
column of its ``progress.csv``). Given an SB3 ``progress.csv`` (or a folder holding one, as written by
``configure(folder, ["csv"])``) or a TensorBoard log (event files; read with ``tensorboard``'s
``EventAccumulator``), ``training_curves.png`` and a ``summary.md`` table of each metric's last value.

The report's parts live in their own modules: :mod:`benchmarks.report_runs` (reading run folders),
:mod:`benchmarks.report_stats` (bootstrap intervals, aggregates), :mod:`benchmarks.report_tables` (the
paper-layout tables), :mod:`benchmarks.report_paper` (the paper's numbers), :mod:`benchmarks.report_plots`,
:mod:`benchmarks.report_curves` (``progress.csv`` and TensorBoard logs), :mod:`benchmarks.report_online` and
:mod:`benchmarks.report_results` (cells, paired differences, the results page). This module is the command line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import List, Optional, Sequence

from benchmarks.report_curves import curves_report, plot_scalars, read_progress_csv, read_tensorboard, scalars_markdown
from benchmarks.report_online import write_online_report
from benchmarks.report_paper import PAPER_COLUMNS, PAPER_FAMILIES, PAPER_RESULTS, PAPER_TABLE, paper_markdown
from benchmarks.report_plots import plot_aggregate, plot_families, plot_learning_curves
from benchmarks.report_results import (
    cells,
    cells_markdown,
    fingerprint_problems,
    paired,
    paired_markdown,
    write_results_page,
)
from benchmarks.report_runs import (
    PROGRESS_FILE,
    family_group,
    label,
    load_run,
    load_runs,
    ordered_algos,
    single_run,
    source_kind,
)
from benchmarks.report_stats import AGGREGATE_METRICS, DEFAULT_REPS, aggregate, aggregate_runs, score_matrices
from benchmarks.report_tables import (
    aggregate_markdown,
    bold_set,
    family_markdown,
    normalized_mean,
    per_family,
    per_task,
    settings_markdown,
    task_markdown,
    write_csv,
)

__all__ = [
    "PAPER_COLUMNS",
    "PAPER_FAMILIES",
    "PAPER_RESULTS",
    "PAPER_TABLE",
    "aggregate",
    "load_run",
    "load_runs",
    "main",
    "make_report",
    "normalized_mean",
    "per_family",
    "per_task",
    "read_progress_csv",
    "read_tensorboard",
    "score_matrices",
]


def make_report(
    log_folder: str,
    out: str,
    reps: int = DEFAULT_REPS,
    paper: bool = True,
    plots: bool = True,
    use_rliable: bool = True,
    docs: Optional[str] = None,
    strict: bool = False,
) -> str:
    """Write every table and plot; return the Markdown summary.

    :param log_folder: a log folder (``<algo>/<env>_<seed>/`` inside), one run folder, an SB3
        ``progress.csv`` (or a folder with one) or a TensorBoard log (see
        :func:`benchmarks.report_runs.source_kind`)
    :param reps: bootstrap resamples of every interval
    :param paper: print the paper's numbers beside the runs'
    :param plots: write the figures
    :param use_rliable: the aggregate's intervals with rliable when it is installed
    :param docs: also write the results page there (``docs/results.md``), its figures in the folder of the same
        name without ``.md``
    :param strict: fail, before writing anything, when the seeds of a cell differ in configuration or dataset
        or cannot be compared (``fingerprint.json``)
    """
    kind = source_kind(log_folder)
    if kind in ("csv", "tensorboard"):
        return curves_report(log_folder, out, kind, plots=plots)
    incomplete: List[str] = []
    if kind == "run":
        runs = [single_run(Path(log_folder))]
    else:
        runs, incomplete = load_runs(log_folder)
    if not runs:
        if docs:
            write_results_page(runs, incomplete, docs, log_folder, out, reps=reps, use_rliable=use_rliable, plots=plots)
            return f"No complete run folders (<algo>/<env>_<seed>/result.json) under {log_folder}; {docs} says so."
        raise SystemExit(
            f"no complete run folders (<algo>/<env>_<seed>/result.json) under {log_folder}"
            + (f"; incomplete: {incomplete}" if incomplete else "")
        )
    cell_list = cells(runs, reps=reps)
    problems = fingerprint_problems(cell_list)
    if strict and problems:
        raise SystemExit(
            "--strict: the seeds of these cells do not share one configuration and dataset "
            "(fingerprint.json), nothing was written:\n  " + "\n  ".join(problems)
        )
    pair_list = paired(cell_list, reps=reps)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    algos = ordered_algos([r["algo"] for r in runs])
    tasks = per_task(runs)
    families = per_family(tasks)
    norm = normalized_mean(families)
    scores, envs = score_matrices(runs)
    agg, method = aggregate(scores, reps=reps, use_rliable=use_rliable) if scores else ({}, "none")

    task_md = task_markdown(tasks, algos, paper) + "\n\n" + settings_markdown(runs, lambda r: r["env"], "Task")
    family_md = (
        family_markdown(families, algos, norm, paper)
        + "\n\n"
        + settings_markdown(runs, lambda r: family_group(r["env"]), "Family")
    )
    agg_md = (
        (
            aggregate_markdown(agg, method, envs)
            + "\n\n"
            + settings_markdown(
                aggregate_runs(runs, envs, list(agg)), lambda r: label(r["algo"]), "Algorithm", [label(a) for a in agg]
            )
        )
        if agg
        else "No task is shared by every algorithm."
    )
    cells_md = cells_markdown(cell_list)
    paired_md = paired_markdown(pair_list)
    (out_dir / "per_task.md").write_text(task_md + "\n")
    (out_dir / "per_family.md").write_text(family_md + "\n")
    (out_dir / "aggregate.md").write_text(agg_md + "\n")
    (out_dir / "cells.md").write_text(cells_md + "\n")
    (out_dir / "paired.md").write_text(paired_md + "\n")
    if paper:
        (out_dir / "paper_pixel.md").write_text(paper_markdown(runs, log_folder) + "\n")
    write_csv(
        out_dir / "per_task.csv",
        ["task", "family", "algo", "n_seeds", "mean", "std", "bold"],
        [
            [env, family_group(env), a, v["n"], f"{v['mean']:.2f}", f"{v['std']:.2f}", int(a in bold_set(row))]
            for env, row in tasks.items()
            for a, v in row.items()
        ],
    )
    write_csv(
        out_dir / "per_family.csv",
        ["family", "algo", "n_tasks", "n_seeds", "mean", "std", "bold", "normalized_mean"],
        [
            [
                g,
                a,
                v["n_tasks"],
                v["n_seeds"],
                f"{v['mean']:.2f}",
                f"{v['std']:.2f}",
                int(a in bold_set(row)),
                "" if norm.get(a) is None else f"{norm[a]:.3f}",
            ]
            for g, row in families.items()
            for a, v in row.items()
        ],
    )
    write_csv(
        out_dir / "aggregate.csv",
        ["algo", "metric", "point", "ci_low", "ci_high", "n_runs", "n_tasks", "method"],
        [
            [
                a,
                m,
                f"{v['point'][j]:.4f}",
                f"{v['low'][j]:.4f}",
                f"{v['high'][j]:.4f}",
                v["n_runs"],
                v["n_tasks"],
                method,
            ]
            for a, v in agg.items()
            for j, m in enumerate(AGGREGATE_METRICS)
        ],
    )
    write_csv(
        out_dir / "cells.csv",
        [
            "condition",
            "algo",
            "seeds",
            "final",
            "final_low",
            "final_high",
            "best",
            "best_low",
            "best_high",
            "updates_per_s",
            "wall_time_s",
            "fingerprints",
        ],
        [
            [
                c["env"],
                c["algo"],
                " ".join(map(str, c["seeds"])),
                *_interval_row(c["final"]),
                *_interval_row(c["best"]),
                "" if c["updates_per_s"] is None else f"{c['updates_per_s']:.2f}",
                "" if c["wall_time_s"] is None else f"{c['wall_time_s']:.0f}",
                c["check"]["status"],
            ]
            for c in cell_list
        ],
    )
    write_csv(
        out_dir / "curves.csv",
        ["condition", "algo", "step", "mean", "ci_low", "ci_high", "n_seeds"],
        [
            [c["env"], c["algo"], int(step), f"{m:.4f}", f"{lo:.4f}", f"{hi:.4f}", c["n_curve"]]
            for c in cell_list
            for step, m, lo, hi in zip(c["steps"], c["curve_mean"], c["curve_low"], c["curve_high"])
        ],
    )
    write_csv(
        out_dir / "paired.csv",
        ["condition", "a", "b", "seeds", "differences", "mean", "ci_low", "ci_high", "verdict"],
        [
            [
                p["env"],
                p["a"],
                p["b"],
                " ".join(map(str, p["final"].seeds)),
                " ".join(f"{d:.4f}" for d in p["final"].differences),
                *_interval_row(p["final"].interval),
                p["verdict"],
            ]
            for p in pair_list
        ],
    )
    online_md = write_online_report(runs, out_dir, plots)  # offline-then-online runs: the switch marked
    if plots:
        plot_learning_curves(runs, out_dir / "learning_curves.png")
        plot_families(families, out_dir / "families.png")
        if agg:
            plot_aggregate(agg, method, out_dir / "aggregate.png")
    extra: List[str] = []
    if kind == "run":
        run = runs[0]
        state = "complete" if run["result"] else "not finished (no result.json yet)"
        extra = [f"One run folder, {state}: success {100 * run['final']:.0f}% at step {int(run['timesteps'][-1])}.", ""]
        if (Path(log_folder) / PROGRESS_FILE).is_file():
            scalars = read_progress_csv(Path(log_folder) / PROGRESS_FILE)
            if plots:
                plot_scalars(scalars, out_dir / "training_curves.png", f"{run['algo']}/{run['env']} seed {run['seed']}")
            extra += ["## Training log (progress.csv)", "", scalars_markdown(scalars), ""]
    if docs:
        write_results_page(runs, incomplete, docs, log_folder, out, reps=reps, use_rliable=use_rliable, plots=plots)
    n_seeds = sorted({r["seed"] for r in runs})
    summary = "\n".join(
        [
            f"# Benchmark results ({len(runs)} runs from {log_folder}; seeds {n_seeds})",
            "",
            "Final success rate (%), mean ± std over seeds; bold: within 95% of the best of the row.",
            "",
        ]
        + extra
        + online_md
        + [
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
            "## Cells: mean over seeds with 95% bootstrap intervals",
            "",
            cells_md,
            "",
            "## Paired differences",
            "",
            paired_md,
            "",
        ]
        + ([f"Fingerprint check: {len(problems)} cell(s) not verified: " + "; ".join(problems), ""] if problems else [])
        + ([f"Incomplete runs left out ({len(incomplete)}): " + ", ".join(incomplete), ""] if incomplete else [])
        + ([f"Results page: {docs}", ""] if docs else [])
    )
    (out_dir / "summary.md").write_text(summary)
    return summary


def _interval_row(iv) -> List[str]:
    return [f"{iv.point:.4f}", f"{iv.low:.4f}", f"{iv.high:.4f}"]


def main(argv: Optional[Sequence[str]] = None) -> None:
    from sb3_cfql.data.cli import HelpFormatter

    p = argparse.ArgumentParser(
        prog="python -m benchmarks.report",
        formatter_class=HelpFormatter,
        description=__doc__.split("\n")[0]
        + "\n\nRun it from the repository's root folder (benchmarks/ is not installed "
        "with the package).\nThe plots need matplotlib (the bench or test extra), TensorBoard logs the tensorboard "
        "package (bench).",
        epilog="Cost: the confidence intervals' bootstrap (--reps repetitions per table) grows with the number of "
        "runs; --reps 200 for a quick look.",
    )
    p.add_argument(
        "source",
        nargs="?",
        default=None,
        help="a log folder, one run folder, an SB3 progress.csv or a TensorBoard log (None: --log-folder)",
    )
    p.add_argument("--log-folder", default="logs", help="the runs' folder (as given to benchmarks.run / sweep)")
    p.add_argument("--out", default="results", help="where the tables and plots go")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap repetitions of the confidence intervals")
    p.add_argument("--no-paper", action="store_true", help="leave out the paper's numbers")
    p.add_argument("--no-plots", action="store_true", help="tables only")
    p.add_argument("--no-rliable", action="store_true", help="use the numpy bootstrap even when rliable is installed")
    p.add_argument(
        "--docs",
        default=None,
        metavar="PAGE.md",
        help="also write the results page there (docs/results.md; its figures in docs/results/)",
    )
    p.add_argument(
        "--strict",
        action="store_true",
        help="fail when the seeds of a cell differ in configuration or dataset (fingerprint.json)",
    )
    args = p.parse_args(argv)
    print(
        make_report(
            args.source or args.log_folder,
            args.out,
            reps=args.reps,
            paper=not args.no_paper,
            plots=not args.no_plots,
            use_rliable=not args.no_rliable,
            docs=args.docs,
            strict=args.strict,
        )
    )


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.report``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.report", argv)


if __name__ == "__main__":
    sys.exit(cli())
