"""What the run folders show, with intervals: per cell, paired differences, all algorithms, fingerprints, and
the results page (``docs/results.md``).

A *cell* is one algorithm on one run key (``<env-id>[@variant]``: one condition), over its seeds. Per cell
(:func:`cells`): the final and the best success (the mean success of the last evaluation, and the highest
such mean over the run) as the mean over seeds with a 95% percentile-bootstrap interval over seeds
(:func:`benchmarks.report_stats.bootstrap_mean`; with one task this is "mean over seeds", not an IQM), the
number of seeds, the learning curve (mean and 95% band over seeds at each evaluation step), the updates/s and
wall time per run (``result.json``; ``progress.csv``'s last ``time/updates_per_s`` and ``time/time_elapsed``
for a run without them) and the fingerprint check: every seed of a cell must have the same configuration
(``fingerprint.json``'s ``compared.config``, less :data:`NOT_COMPARED`) and the same dataset
(``compared.dataset``'s SHA-256).

Paired differences (:func:`paired`): for each pair of :data:`PAIRS` (CFQL - FQL, Causal Value Flows - Value
Flows) in each condition both have run, the per-seed difference of final (and best) success over the seeds
both have, its 95% bootstrap interval and a verdict in words (:func:`verdict`).

:func:`write_results_page` writes the page: the commands that reproduce the runs and the page, the
confounded comparison with its intervals and verdicts, one table of all algorithms in the paper's column
order (the registry's), the fingerprint check, the paper's pixel table beside what was run here, and the
figures as PNG files in a folder next to the page (``docs/results/``), linked relatively.
"""

from __future__ import annotations

import hashlib
import json
import os
import shlex
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

from benchmarks.common import FINGERPRINT_FILE, flatten_dict, split_env_key
from benchmarks.report_curves import read_progress_csv
from benchmarks.report_paper import paper_markdown, run_timesteps
from benchmarks.report_plots import plot_final_success, plot_interval_curves, plot_paired_differences
from benchmarks.report_runs import PROGRESS_FILE, label, ordered_algos, registry_algos
from benchmarks.report_stats import (
    BOOTSTRAP_SEED,
    DEFAULT_REPS,
    Interval,
    PairedDifference,
    aggregate,
    bootstrap_curve,
    bootstrap_mean,
    paired_difference,
    score_matrices,
)

#: the (treatment, control) pairs compared per seed in the same condition
PAIRS: Tuple[Tuple[str, str], ...] = (("cfql", "fql"), ("causal_value_flows", "value_flows"))
#: configuration keys the fingerprint check leaves out: where the data lives and how often the log is written
#: change no result (the dataset itself is compared by its SHA-256)
NOT_COMPARED = ("data_dir", "log_interval")
#: the figures of the results page, in its folder
FIGURES = dict(
    comparison="comparison_curves.png",
    paired="paired_differences.png",
    final="all_algorithms_final.png",
    curves="all_algorithms_curves.png",
)


# ---------------------------------------------------------------------------------------------- cells
def run_speed(run: Dict[str, Any]) -> Tuple[Optional[float], Optional[float], str]:
    """``(updates/s, wall time in s, where they come from)`` of a run: ``result.json``'s ``updates_per_s`` and
    ``wall_time_s`` (training and evaluation; updates/s over the time not spent evaluating), else the last
    ``time/updates_per_s`` and ``time/time_elapsed`` of its ``progress.csv``; None where neither has it."""
    result = run.get("result") or {}
    rate, wall = result.get("updates_per_s"), result.get("wall_time_s")
    if rate is not None and wall is not None:
        return float(rate), float(wall), "result.json"
    progress = Path(run["folder"]) / PROGRESS_FILE
    if progress.is_file():
        try:
            scalars = read_progress_csv(progress)
        except SystemExit:
            scalars = {}
        if rate is None and "time/updates_per_s" in scalars:
            rate = float(scalars["time/updates_per_s"][1][-1])
        if wall is None and "time/time_elapsed" in scalars:
            wall = float(scalars["time/time_elapsed"][1][-1])
        return rate, wall, PROGRESS_FILE
    return (None if rate is None else float(rate)), (None if wall is None else float(wall)), "result.json"


def _digest(value: Any) -> str:
    return hashlib.sha256(json.dumps(value, sort_keys=True, default=str).encode()).hexdigest()[:12]


def fingerprint_check(runs: Sequence[Dict[str, Any]]) -> Dict[str, Any]:
    """Whether every run of a cell has the same configuration and dataset.

    :return: ``status`` (``"same"``; ``"differs"``: some configuration key or the dataset differs between
        seeds; ``"unverified"``: what is recorded agrees, but some seed has no ``fingerprint.json`` or no
        dataset digest), ``differences`` (``(key, {seed: value})``), ``unverified`` (the seeds that cannot be
        compared), ``config`` and ``dataset`` (12-digit digests when the same) and ``text`` (one line)
    """
    configs: Dict[int, Dict[str, Any]] = {}
    datasets: Dict[int, Optional[str]] = {}
    unverified = []
    for r in sorted(runs, key=lambda r: r["seed"]):
        stored = r.get("fingerprint")
        if stored is None:
            unverified.append(r["seed"])
            continue
        compared = stored.get("compared", {})
        config = {k: v for k, v in (compared.get("config") or {}).items() if k not in NOT_COMPARED}
        configs[r["seed"]] = flatten_dict(config)
        datasets[r["seed"]] = (compared.get("dataset") or {}).get("sha256")
        if stored.get("legacy") or datasets[r["seed"]] is None:
            unverified.append(r["seed"])
    differences: List[Tuple[str, Dict[int, Any]]] = []
    for key in sorted(set().union(*configs.values()) if configs else ()):
        values = {seed: c.get(key, "(absent)") for seed, c in configs.items()}
        if len({json.dumps(v, sort_keys=True, default=str) for v in values.values()}) > 1:
            differences.append((f"config.{key}", values))
    digests = {seed: d for seed, d in datasets.items() if d is not None}
    if len(set(digests.values())) > 1:
        differences.append(("dataset.sha256", {seed: d[:12] for seed, d in digests.items()}))
    config_digest = _digest(next(iter(configs.values()))) if configs and not differences else None
    dataset_digest = next(iter(digests.values()))[:12] if digests and len(set(digests.values())) == 1 else None
    if differences:
        status = "differs"
        text = "DIFFERS between seeds: " + "; ".join(
            f"`{k}` (" + ", ".join(f"seed {s}: {json.dumps(v, default=str)}" for s, v in vals.items()) + ")"
            for k, vals in differences
        )
    elif unverified:
        status = "unverified"
        text = (
            f"not verifiable for seed(s) {', '.join(map(str, unverified))} (no {FINGERPRINT_FILE} or no dataset "
            "digest)" + (f"; the others agree (config {config_digest})" if len(configs) > len(unverified) else "")
        )
    else:
        status = "same"
        text = f"same configuration (`{config_digest}`) and dataset (`{dataset_digest}`)"
        if len(runs) == 1:
            text += ", one seed"
    return dict(
        status=status,
        differences=differences,
        unverified=unverified,
        config=config_digest,
        dataset=dataset_digest,
        text=text,
    )


def _shared_steps(group: Sequence[Dict[str, Any]]) -> List[Dict[str, Any]]:
    """The runs of ``group`` that share the evaluation steps most of them have (first seed first on a tie)."""
    counts: Dict[Tuple[int, ...], List[Dict[str, Any]]] = {}
    for r in group:
        counts.setdefault(tuple(int(t) for t in r["timesteps"]), []).append(r)
    return max(counts.values(), key=len)


def condition_order(env_keys: Sequence[str]) -> List[str]:
    """Run keys by env id, the plain key before its variants."""
    return sorted(set(env_keys), key=lambda k: (split_env_key(k)[0], split_env_key(k)[1] or ""))


def cells(runs: Sequence[Dict[str, Any]], reps: int = DEFAULT_REPS, seed: int = BOOTSTRAP_SEED) -> List[Dict[str, Any]]:
    """One entry per (run key, algorithm), in condition then registry order (see the module docstring):
    ``env``, ``algo``, ``seeds``, ``finals`` and ``bests`` (per seed, fractions), ``final`` and ``best``
    (:class:`~benchmarks.report_stats.Interval`), ``steps``, ``curve_mean``, ``curve_low``, ``curve_high``,
    ``n_curve``, ``updates_per_s`` and ``wall_time_s`` (means over the seeds that have them), ``total_wall_s``,
    ``speed_source``, ``n_timesteps``, ``n_episodes`` and ``check`` (:func:`fingerprint_check`)."""
    out = []
    for env in condition_order([r["env"] for r in runs]):
        for algo in ordered_algos([r["algo"] for r in runs if r["env"] == env]):
            group = sorted((r for r in runs if r["env"] == env and r["algo"] == algo), key=lambda r: r["seed"])
            finals, bests = [r["final"] for r in group], [r["best"] for r in group]
            curve_runs = _shared_steps(group)
            mean, low, high = bootstrap_curve(np.array([r["curve"] for r in curve_runs]), reps=reps, seed=seed)
            speeds = [run_speed(r) for r in group]
            rates = [s[0] for s in speeds if s[0] is not None]
            walls = [s[1] for s in speeds if s[1] is not None]
            out.append(
                dict(
                    env=env,
                    algo=algo,
                    seeds=[r["seed"] for r in group],
                    finals=finals,
                    bests=bests,
                    final=bootstrap_mean(finals, reps=reps, seed=seed),
                    best=bootstrap_mean(bests, reps=reps, seed=seed),
                    steps=np.asarray(curve_runs[0]["timesteps"]),
                    curve_mean=mean,
                    curve_low=low,
                    curve_high=high,
                    n_curve=len(curve_runs),
                    updates_per_s=float(np.mean(rates)) if rates else None,
                    wall_time_s=float(np.mean(walls)) if walls else None,
                    total_wall_s=float(np.sum(walls)) if walls else None,
                    speed_source=sorted({s[2] for s in speeds}),
                    n_timesteps=sorted({run_timesteps(r) for r in group}),
                    n_episodes=sorted({r.get("n_episodes", 0) for r in group}),
                    check=fingerprint_check(group),
                )
            )
    return out


def fingerprint_problems(cell_list: Sequence[Dict[str, Any]]) -> List[str]:
    """One line per cell whose seeds differ in configuration or dataset, or cannot be compared."""
    return [f"{c['algo']}/{c['env']}: {c['check']['text']}" for c in cell_list if c["check"]["status"] != "same"]


# ------------------------------------------------------------------------------------ paired differences
def paired(
    cell_list: Sequence[Dict[str, Any]],
    pairs: Sequence[Tuple[str, str]] = PAIRS,
    reps: int = DEFAULT_REPS,
    seed: int = BOOTSTRAP_SEED,
) -> List[Dict[str, Any]]:
    """Per pair ``(a, b)`` of ``pairs`` and condition both have: ``env``, ``a``, ``b``, ``final`` and ``best``
    (:class:`~benchmarks.report_stats.PairedDifference` of ``a - b`` over the shared seeds, fractions) and
    ``verdict`` (:func:`verdict` of the final success); conditions whose two cells share no seed are left out."""
    by_key = {(c["env"], c["algo"]): c for c in cell_list}
    out = []
    for a, b in pairs:
        for env in condition_order([c["env"] for c in cell_list]):
            ca, cb = by_key.get((env, a)), by_key.get((env, b))
            if ca is None or cb is None or not set(ca["seeds"]) & set(cb["seeds"]):
                continue
            final = paired_difference(
                dict(zip(ca["seeds"], ca["finals"])), dict(zip(cb["seeds"], cb["finals"])), reps, seed
            )
            best = paired_difference(
                dict(zip(ca["seeds"], ca["bests"])), dict(zip(cb["seeds"], cb["bests"])), reps, seed
            )
            out.append(dict(env=env, a=a, b=b, final=final, best=best, verdict=verdict(a, b, final, scale(ca, cb))))
    return out


def scale(*cell_list: Dict[str, Any]) -> str:
    """``30,000 updates, 20 evaluation episodes`` of the cells compared."""
    steps = sorted({n for c in cell_list for n in c["n_timesteps"]})
    episodes = sorted({n for c in cell_list for n in c["n_episodes"]})
    return (
        f"{'/'.join(f'{n:,}' for n in steps)} updates, {'/'.join(map(str, episodes))} evaluation episodes per "
        "evaluation"
    )


def verdict(a: str, b: str, diff: PairedDifference, at: str = "") -> str:
    """The plain-language reading of the interval of ``a - b`` (percentage points): "no measurable difference
    at this scale" when it contains 0, otherwise which is higher and by how much; one paired seed has no
    interval and gets no conclusion.

    :param at: the scale, said after "at this scale" (:func:`scale`)
    """
    iv = diff.interval
    d, lo, hi, n = 100 * iv.point, 100 * iv.low, 100 * iv.high, iv.n
    name_a, name_b = label(a), label(b)
    where = f" ({at})" if at else ""
    if n < 2:
        return (
            f"One paired seed only ({name_a} − {name_b} = {d:+.1f} points): no interval, so no conclusion about "
            "a difference."
        )
    ci = f"95% CI [{lo:+.1f}, {hi:+.1f}] points over {n} paired seeds"
    if iv.contains(0.0):
        return f"No measurable difference at this scale{where}: {name_a} − {name_b} = {d:+.1f} points, {ci}."
    if lo > 0:
        return f"{name_a} is higher than {name_b} by {d:.1f} points at this scale{where}: {ci}."
    return f"{name_b} is higher than {name_a} by {-d:.1f} points at this scale{where}: {ci} ({name_a} − {name_b})."


# ------------------------------------------------------------------------------------------- markdown
def interval_text(iv: Interval) -> str:
    """``55 [40, 70]`` (%), ``55 (1 seed)`` without an interval."""
    if iv.n < 2:
        return f"{100 * iv.point:.0f} (1 seed)"
    return f"{100 * iv.point:.1f} [{100 * iv.low:.1f}, {100 * iv.high:.1f}]"


def duration(seconds: Optional[float]) -> str:
    """``42 min`` or ``3.5 h``; ``–`` when unknown."""
    if seconds is None:
        return "–"
    return f"{seconds / 60:.0f} min" if seconds < 2 * 3600 else f"{seconds / 3600:.1f} h"


def rate_text(rate: Optional[float]) -> str:
    return "–" if rate is None else f"{rate:.1f}"


def cells_markdown(cell_list: Sequence[Dict[str, Any]]) -> str:
    """One row per cell: seeds, final and best success with their intervals, updates/s, wall time per run and
    in all, and the fingerprint check."""
    lines = [
        "| Condition | Algorithm | seeds | final success (%) | best success (%) | updates/s | wall time / run | "
        "cell total | fingerprints |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for c in cell_list:
        lines.append(
            f"| `{c['env']}` | {label(c['algo'])} | {len(c['seeds'])} | {interval_text(c['final'])} | "
            f"{interval_text(c['best'])} | {rate_text(c['updates_per_s'])} | {duration(c['wall_time_s'])} | "
            f"{duration(c['total_wall_s'])} | {c['check']['status']} |"
        )
    return "\n".join(lines)


def per_seed_markdown(cell_list: Sequence[Dict[str, Any]]) -> str:
    """The final success of every seed of every cell (%), the numbers the intervals are computed from."""
    lines = ["| Condition | Algorithm | final success per seed (%) | best success per seed (%) |", "|---|---|---|---|"]
    for c in cell_list:
        finals = ", ".join(f"{s}: {100 * v:.0f}" for s, v in zip(c["seeds"], c["finals"]))
        bests = ", ".join(f"{s}: {100 * v:.0f}" for s, v in zip(c["seeds"], c["bests"]))
        lines.append(f"| `{c['env']}` | {label(c['algo'])} | {finals} | {bests} |")
    return "\n".join(lines)


def paired_markdown(pair_list: Sequence[Dict[str, Any]]) -> str:
    """One row per compared condition: the per-seed differences, their mean with its interval (final and best
    success, percentage points); then the verdicts."""
    if not pair_list:
        return (
            "No condition has runs of both algorithms of a pair ("
            + ", ".join(f"{label(a)} and {label(b)}" for a, b in PAIRS)
            + ") with a shared seed yet."
        )
    lines = [
        "| Condition | difference | seeds | per seed (final, points) | final success: mean [95% CI] | "
        "best success: mean [95% CI] |",
        "|---|---|---|---|---|---|",
    ]
    for p in pair_list:
        f, b = p["final"], p["best"]
        per_seed = ", ".join(f"{s}: {100 * d:+.0f}" for s, d in zip(f.seeds, f.differences))
        lines.append(
            f"| `{p['env']}` | {label(p['a'])} − {label(p['b'])} | {len(f.seeds)} | {per_seed} | "
            f"{signed_interval(f.interval)} | {signed_interval(b.interval)} |"
        )
    lines += [""] + [f"- `{p['env']}`: {p['verdict']}" for p in pair_list]
    return "\n".join(lines)


def signed_interval(iv: Interval) -> str:
    if iv.n < 2:
        return f"{100 * iv.point:+.1f} (1 seed)"
    return f"{100 * iv.point:+.1f} [{100 * iv.low:+.1f}, {100 * iv.high:+.1f}]"


def table_algos(cell_list: Sequence[Dict[str, Any]]) -> List[str]:
    """Every registered algorithm in the registry's order (the paper's columns, then Value Flows and Causal
    Value Flows), then any other algorithm that has runs."""
    return list(registry_algos()) + [
        a for a in ordered_algos([c["algo"] for c in cell_list]) if a not in registry_algos()
    ]


def all_algorithms_markdown(cell_list: Sequence[Dict[str, Any]]) -> str:
    """One table, the algorithms as columns in the paper's order: per condition the final and best success
    with their intervals, the seeds, the updates/s and the wall time per run ("–": not run)."""
    algos = table_algos(cell_list)
    by_key = {(c["env"], c["algo"]): c for c in cell_list}
    lines = ["| Condition | | " + " | ".join(label(a) for a in algos) + " |", "|---|---|" + "---|" * len(algos)]
    rows = (
        ("final success (%)", lambda c: interval_text(c["final"])),
        ("best success (%)", lambda c: interval_text(c["best"])),
        ("seeds", lambda c: str(len(c["seeds"]))),
        ("updates/s", lambda c: rate_text(c["updates_per_s"])),
        ("wall time / run", lambda c: duration(c["wall_time_s"])),
    )
    for env in condition_order([c["env"] for c in cell_list]):
        for i, (name, text) in enumerate(rows):
            cells_text = [text(by_key[(env, a)]) if (env, a) in by_key else "–" for a in algos]
            lines.append(
                f"| {f'`{env}`' if i == 0 else ''} | {name} | ".replace("|  |", "| |") + " | ".join(cells_text) + " |"
            )
    return "\n".join(lines)


def fingerprints_markdown(cell_list: Sequence[Dict[str, Any]]) -> str:
    """Per cell the fingerprint check (:func:`fingerprint_check`)."""
    lines = ["| Condition | Algorithm | seeds | check |", "|---|---|---|---|"]
    for c in cell_list:
        lines.append(
            f"| `{c['env']}` | {label(c['algo'])} | {', '.join(map(str, c['seeds']))} | {c['check']['text']} |"
        )
    return "\n".join(lines)


def aggregate_section(runs: Sequence[Dict[str, Any]], reps: int, use_rliable: bool) -> str:
    """IQM (rliable's, with its stratified bootstrap) over the plain tasks (no variant tag) that several
    algorithms share, when there are at least two; otherwise a sentence saying why there is none."""
    plain = [r for r in runs if split_env_key(r["env"])[1] is None]
    scores, envs = score_matrices(plain)
    if len(envs) < 2:
        return (
            "One task per condition: the intervals above are of the mean over seeds (percentile bootstrap); an "
            "IQM over tasks needs runs on several tasks."
        )
    agg, method = aggregate(scores, reps=reps, use_rliable=use_rliable)
    lines = [
        f"Over the {len(envs)} tasks without a variant tag that every algorithm has run ("
        + ", ".join(f"`{e}`" for e in envs)
        + f"); 95% CIs: {method}.",
        "",
        "| Algorithm | runs x tasks | IQM (%) | mean (%) |",
        "|---|---|---|---|",
    ]
    for algo, v in agg.items():
        lines.append(
            f"| {label(algo)} | {v['n_runs']} x {v['n_tasks']} | {100 * v['point'][0]:.1f} "
            f"[{100 * v['low'][0]:.1f}, {100 * v['high'][0]:.1f}] | {100 * v['point'][1]:.1f} "
            f"[{100 * v['low'][1]:.1f}, {100 * v['high'][1]:.1f}] |"
        )
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------- commands
def _normalized_argv(argv: Sequence[str], log_folder: str) -> List[str]:
    """A recorded command line with ``--log-folder`` set to the report's and ``--data-dir`` left out (the
    dataset is identified by its digest, not by where it was)."""
    out: List[str] = []
    skip = False
    for arg in argv:
        if skip:
            skip = False
            continue
        name = arg.split("=", 1)[0]
        if name == "--data-dir":
            skip = "=" not in arg
            continue
        if name == "--log-folder":
            out += ["--log-folder", log_folder]
            skip = "=" not in arg
            continue
        out.append(str(arg))
    return out


def reproduce_commands(runs: Sequence[Dict[str, Any]], log_folder: str) -> List[str]:
    """The commands that made the runs, as each run folder recorded them (``<key>/args.yml``: the sweep's or
    the runner's command line), each once, ``--log-folder`` set to ``log_folder``; for a run without them, the
    runner's command rebuilt from its fingerprint (one per algorithm, file key and configuration)."""
    commands: List[str] = []
    rebuilt: Dict[Tuple[str, str, Optional[str]], List[int]] = {}
    for r in sorted(runs, key=lambda r: (r["algo"], r["env"], r["seed"])):
        args = r.get("args") or {}
        if isinstance(args.get("sweep"), list):
            command = "python -m benchmarks.sweep " + shlex.join(_normalized_argv(args["sweep"], log_folder))
        elif isinstance(args.get("argv"), list):
            command = "python -m benchmarks.run " + shlex.join(_normalized_argv(args["argv"], log_folder))
        else:
            recorded = (r.get("fingerprint") or {}).get("recorded", {})
            rebuilt.setdefault((r["algo"], recorded.get("env_key") or r["env"], recorded.get("conf")), []).append(
                r["seed"]
            )
            continue
        if command not in commands:
            commands.append(command)
    for (algo, env_key, conf), seeds in rebuilt.items():
        for start, count in _seed_ranges(seeds):
            args = ["--algo", algo, "--env", env_key, "--first-seed", str(start), "--seeds", str(count)]
            args += ["--conf", conf] if conf else []
            commands.append("python -m benchmarks.run " + shlex.join(args + ["--log-folder", log_folder]))
    return commands


def _seed_ranges(seeds: Sequence[int]) -> List[Tuple[int, int]]:
    """Consecutive runs of seeds as ``(first, count)``."""
    out: List[Tuple[int, int]] = []
    for s in sorted(set(seeds)):
        if out and out[-1][0] + out[-1][1] == s:
            out[-1] = (out[-1][0], out[-1][1] + 1)
        else:
            out.append((s, 1))
    return out


def report_command(log_folder: str, out: str, docs: str, reps: int) -> str:
    args = ["python", "-m", "benchmarks.report", "--log-folder", log_folder, "--out", out, "--docs", docs]
    return shlex.join(args + (["--reps", str(reps)] if reps != DEFAULT_REPS else []))


# ------------------------------------------------------------------------------------------------ page
def write_results_page(
    runs: Sequence[Dict[str, Any]],
    incomplete: Sequence[str],
    docs: str,
    log_folder: str,
    out: str,
    reps: int = DEFAULT_REPS,
    use_rliable: bool = True,
    plots: bool = True,
) -> str:
    """Write the results page ``docs`` (markdown) and its figures (``<docs without .md>/*.png``); every number
    comes from ``runs``, and with none the page says so.

    :param runs: the complete runs (:func:`benchmarks.report_runs.load_runs`)
    :param incomplete: the run folders left out (no ``result.json``)
    :param docs: the page's path (``docs/results.md``)
    :param log_folder: the log folder as the reader should type it (commands, paper table)
    :param out: the report's other outputs (named in the command that regenerates the page)
    :return: the page
    """
    page = Path(docs)
    figures = page.with_suffix("")
    page.parent.mkdir(parents=True, exist_ok=True)
    cell_list = cells(runs, reps=reps)
    pair_list = paired(cell_list, reps=reps)
    link = os.path.relpath(figures, page.parent)
    lines = ["# Results", ""]
    if not runs:
        lines += [
            f"No run folder under `{log_folder}` has finished (a finished run has `result.json`), so this page "
            "has no result of this package yet"
            + (f"; {len(incomplete)} run folder(s) are still running or were interrupted." if incomplete else "."),
            "",
            "To produce runs and then this page:",
            "",
            "```bash",
            "python -m benchmarks.sweep --algos cfql fql --conf cpu --seeds 4 --num-cpus 2 --num-threads 1 "
            f"--envs cube-single-singletask-task2-v0 cube-single-singletask-task2-v0@hide-orientation "
            f"--log-folder {shlex.quote(log_folder)}",
            report_command(log_folder, out, docs, reps),
            "```",
            "",
        ]
    else:
        n_seeds = sorted({r["seed"] for r in runs})
        lines += (
            [
                f"Every number on this page comes from the {len(runs)} finished run folders under `{log_folder}` "
                f"(seeds {', '.join(map(str, n_seeds))}"
                + (f"; {len(incomplete)} unfinished folder(s) left out" if incomplete else "")
                + "), as "
                "`python -m benchmarks.report` reads them. Success is the fraction of evaluation episodes that "
                "solve the task: *final* at the last evaluation, *best* the highest over the run. Intervals are 95% "
                f"percentile-bootstrap intervals over seeds ({reps} resamples, generator seed {BOOTSTRAP_SEED}) of "
                "the mean over seeds; with a handful of seeds they are, if anything, narrower than the true "
                "uncertainty.",
                "",
                "## Reproduce",
                "",
                "The commands that made these runs (as their folders recorded them; a run that "
                "is complete with the same fingerprint is skipped, so they also resume), then this page:",
                "",
                "```bash",
            ]
            + reproduce_commands(runs, log_folder)
            + [report_command(log_folder, out, docs, reps), "```", ""]
        )
        pair_algos = {a for p in PAIRS for a in p}
        pair_envs = {p["env"] for p in pair_list}
        compared = [c for c in cell_list if c["env"] in pair_envs and c["algo"] in pair_algos]
        lines += [
            "## The confounded comparison",
            "",
            "Each causal algorithm against its base in the same condition (run key: the task, and after `@` "
            "the confounder applied to the data and the evaluation env alike), seeds matched.",
            "",
        ]
        if compared:
            lines += [
                cells_markdown(compared),
                "",
                "Paired difference per seed (percentage points):",
                "",
                paired_markdown(pair_list),
                "",
            ]
            if plots:
                plot_paired_differences(pair_list, _figure(figures, "paired"))
                plot_interval_curves(
                    compared,
                    _figure(figures, "comparison"),
                    "Success during training: mean over seeds, 95% bootstrap band",
                )
                lines += [
                    f"![Paired differences]({link}/{FIGURES['paired']})",
                    "",
                    f"![Learning curves of the compared cells]({link}/{FIGURES['comparison']})",
                    "",
                ]
        else:
            lines += [paired_markdown(pair_list), ""]
        lines += [
            "## All algorithms",
            "",
            "The paper's column order (IQL, ReBRAC, FBRAC, IQN, IFQL, FQL, CFQL), then "
            "Value Flows and Causal Value Flows. Final and best success: mean over seeds [95% CI] (%); "
            "updates/s over the training time (evaluation excluded, compilation included) and wall time per "
            'run, means over seeds; "–": not run.',
            "",
            all_algorithms_markdown(cell_list),
            "",
            aggregate_section(runs, reps, use_rliable),
            "",
        ]
        if plots:
            algos = [a for a in table_algos(cell_list) if a in {c["algo"] for c in cell_list}]
            plot_final_success(cell_list, _figure(figures, "final"), algos)
            plot_interval_curves(
                cell_list, _figure(figures, "curves"), "Success during training: mean over seeds, 95% bootstrap band"
            )
            lines += [
                f"![Final success of every algorithm]({link}/{FIGURES['final']})",
                "",
                f"![Learning curves of every algorithm]({link}/{FIGURES['curves']})",
                "",
            ]
        lines += [
            "Per seed:",
            "",
            per_seed_markdown(cell_list),
            "",
            "## Fingerprints",
            "",
            f"Every seed of a cell must have the same configuration ({FINGERPRINT_FILE}: "
            "`compared.config`, less " + ", ".join(f"`{k}`" for k in NOT_COMPARED) + ") and the same dataset "
            "(`compared.dataset`, its SHA-256); the digests are their first 12 hex digits. "
            "`python -m benchmarks.report --strict` fails on a cell where they differ or cannot be compared. "
            "A generated dataset's bytes depend on the machine's floating point (MuJoCo's physics): the same "
            "generator command can give another SHA-256 elsewhere, and runs on that file are then another cell's "
            "(a run folder refuses to be resumed on it).",
            "",
            fingerprints_markdown(cell_list),
            "",
        ]
    lines += [
        "## The paper's pixel table beside this package's runs",
        "",
        "The paper's 25 visual tasks need a GPU (500K updates of IMPALA encoders on 64 x 64 x 3 frames). The "
        "command in each row runs the paper's seven algorithms on that task with the paper's settings "
        "(`benchmarks/hyperparams/<algo>.yml`, the files the sweep reads without `--conf`); it needs "
        "OGBench's pixel datasets in `$OGBENCH_DATA_DIR` (generating them would take days on CPU).",
        "",
        paper_markdown(runs, log_folder),
        "",
    ]
    text = "\n".join(lines)
    page.write_text(text)
    return text


def _figure(folder: Path, name: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    return folder / FIGURES[name]
