"""benchmarks/paired_trees.py: the ratios it reports, and one real (tiny) paired run of a folder against itself."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from benchmarks.paired_trees import rates, summary

ROOT = Path(__file__).resolve().parent.parent


def test_rates_are_medians_of_wall_and_cpu_time():
    result = {"windows": [(1.0, 2.0), (2.0, 4.0), (4.0, 1.0)]}
    assert rates(result, 10) == (5.0, 5.0)


def test_summary_takes_the_median_of_per_round_ratios():
    pairs = [((10.0, 20.0), (11.0, 20.0)), ((10.0, 20.0), (9.0, 22.0)), ((20.0, 40.0), (24.0, 40.0))]
    s = summary(pairs)
    assert s["ratio_wall"] == pytest.approx(1.1) and s["ratio_wall_min"] == pytest.approx(0.9)
    assert s["ratio_wall_max"] == pytest.approx(1.2)
    assert s["ratio_cpu"] == pytest.approx(1.0) and s["ratio_cpu_max"] == pytest.approx(1.1)
    assert s["before_wall"] == 10.0 and s["after_cpu"] == 22.0


def test_a_tiny_paired_run_of_the_tree_against_itself(tmp_path):
    out = tmp_path / "paired.json"
    argv = ["--before", str(ROOT), "--after", str(ROOT), "--algos", "fql", "--nets", "2x16", "--modes", "eager"]
    argv += ["--rounds", "2", "--windows", "2", "--window-updates", "2", "--warmup", "2", "--json", str(out)]
    done = subprocess.run(
        [sys.executable, "-m", "benchmarks.paired_trees", *argv], cwd=ROOT, capture_output=True, text=True, timeout=600
    )
    assert done.returncode == 0, done.stderr[-2000:]
    record = json.loads(out.read_text())
    config = record["configs"]["fql 2x16 eager"]
    assert len(config["rounds"]) == 2
    for got in config["rounds"]:
        for side in ("before", "after"):
            assert len(got[side]["windows"]) == 2 and all(w > 0 and c > 0 for w, c in got[side]["windows"])
            assert got[side]["compiled"] is False
    assert config["summary"]["ratio_wall"] > 0
    assert "fql    2x16   eager" in done.stdout


def test_a_missing_revision_is_one_error_line():
    done = subprocess.run(
        [sys.executable, "-m", "benchmarks.paired_trees", "--before", "no-such-revision-xyz", "--rounds", "1"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert done.returncode != 0 and "no-such-revision-xyz" in done.stderr
