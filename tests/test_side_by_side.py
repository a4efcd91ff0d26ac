"""``benchmarks.throughput --jax``: the JAX update (in its own process: ``benchmarks/jax_fql.py`` for FQL and
CFQL, the authors' agents through ``benchmarks/jax_reference.py`` for the baselines) and ours alternate round
by round and end in one table with the ratios. The JAX side is faked here: these tests need no jax."""

import json
import subprocess

import pytest

from benchmarks import throughput
from sb3_cfql import ALGOS

pytestmark = pytest.mark.usefixtures("one_thread")

TINY = ["--nets", "1x16", "--modes", "eager", "--windows", "1", "--window-updates", "2", "--warmup", "1"]


def fake_jax_recording(calls):
    def fake_jax(python, algo, net, threads, windows, window_updates, warmup, ref_agents=None):
        calls.append((algo, net, ref_agents))
        return dict(updates_per_s=10.0 * len(calls), first_update_s=1.0, jax="0.0")

    return fake_jax


def fake_ours(algo, net_arch, batch_size, pixels, device, windows, window_updates, warmup, mode="eager", **kwargs):
    return dict(updates_per_s=5.0, first_update_s=0.5, compiled=False)


def table_rows(out):
    rows = [line for line in out.splitlines() if line.startswith("| ") and not line.startswith("| algo")]
    return [[c.strip() for c in row.split("|")[1:-1]] for row in rows]


def test_side_by_side_table_has_every_round_and_the_ratio_of_the_medians(monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(throughput, "jax_measure", fake_jax_recording(calls))
    throughput.main(["--jax", "--threads", "2", "--algos", "fql", "cfql", "--rounds", "2", *TINY])
    out = capsys.readouterr().out
    assert "threads 2," in out.splitlines()[0]  # ours runs on the thread count JAX is given
    assert calls == [("fql", "1x16", None), ("cfql", "1x16", None)] * 2  # alternating rounds, JAX before ours
    rows = table_rows(out)
    assert [row[0] for row in rows] == ["fql", "cfql"]
    cells = rows[0]
    assert cells[:4] == ["fql", "1x16", "ours in JAX (jax_fql.py)", "10.0 / 30.0"]
    ours = [float(v) for v in cells[4].split(" / ")]
    assert len(ours) == 2
    assert float(cells[5].rstrip("x")) == pytest.approx(sum(ours) / 2 / 20.0, abs=0.01)  # medians of two: means


def test_side_by_side_refuses_a_baseline_without_the_reference_agents(monkeypatch):
    monkeypatch.setattr(throughput, "jax_measure", fake_jax_recording([]))
    with pytest.raises(SystemExit, match="iql.*--ref-agents DIR"):
        throughput.main(["--jax", "--algos", "fql", "iql", "--nets", "1x16"])


def test_fql_and_cfql_use_our_jax_update_and_baselines_the_authors_agents():
    fql = throughput.jax_command("py", "cfql", "3x256", 2, 7, 20, 5, ref_agents="/vf")
    assert fql[:3] == ["py", "-m", "benchmarks.jax_fql"] and "--agents-dir" not in fql
    iql = throughput.jax_command("py", "iql", "3x256", 2, 7, 20, 5, ref_agents="/vf")
    assert iql[:5] == ["py", "-m", "benchmarks.jax_reference", "--agents-dir", "/vf"]
    for flag, value in (("--nets", "3x256"), ("--algos", "iql"), ("--threads", "2"), ("--windows", "7"),
                        ("--window-updates", "20"), ("--warmup", "5")):
        assert iql[iql.index(flag) + 1] == value
    assert "--json" in iql
    # the script maps causal_value_flows to the reference Value Flows agent itself
    causal = throughput.jax_command("py", "causal_value_flows", "3x256", None, 7, 20, 5, ref_agents="/vf")
    assert causal[causal.index("--algos") + 1] == "causal_value_flows" and "--threads" not in causal


def test_every_registered_algorithm_has_a_jax_side():
    for algo in ALGOS:
        assert throughput.jax_script(algo, "/vf")[1] in ("benchmarks.jax_fql", "benchmarks.jax_reference")
    assert throughput.REFERENCE_AGENTS["causal_value_flows"] == "value_flows"


def test_baseline_rows_name_the_authors_agent_and_the_stand_in(monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(throughput, "jax_measure", fake_jax_recording(calls))
    monkeypatch.setattr(throughput, "measure", fake_ours)
    throughput.main(["--jax", "--ref-agents", "/vf", "--algos", "fql", "iql", "causal_value_flows", "--rounds", "1", *TINY])
    out = capsys.readouterr().out
    assert calls == [("fql", "1x16", "/vf"), ("iql", "1x16", "/vf"), ("causal_value_flows", "1x16", "/vf")]
    rows = {row[0]: row for row in table_rows(out)}
    assert rows["fql"][2] == "ours in JAX (jax_fql.py)"
    assert rows["iql"][2] == "authors' agents/iql.py"
    assert rows["causal_value_flows"][2] == "authors' agents/value_flows.py, value_flows (ref)"
    assert rows["iql"][3:] == ["20.0", "5.0", "0.25x"]
    assert "authors' agents: /vf" in out.splitlines()[0]
    assert "'(ref)' marks a stand-in" in out


def test_without_algos_jax_compares_what_it_has_a_jax_side_for(monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(throughput, "jax_measure", fake_jax_recording(calls))
    monkeypatch.setattr(throughput, "measure", fake_ours)
    throughput.main(["--jax", "--rounds", "1", *TINY])
    assert [c[0] for c in calls] == ["fql", "cfql"]
    calls.clear()
    throughput.main(["--jax", "--ref-agents", "/vf", "--rounds", "1", *TINY])
    assert [c[0] for c in calls] == list(ALGOS)


def test_jax_measure_reads_the_last_json_line_and_names_the_failing_script(monkeypatch):
    seen = []

    def fake_run(command, cwd, capture_output, text, check):
        seen.append(command)
        stdout = "jax warming up\n" + json.dumps(dict(updates_per_s=42.0)) + "\n"
        return subprocess.CompletedProcess(command, 0, stdout=stdout, stderr="")

    monkeypatch.setattr(throughput.subprocess, "run", fake_run)
    assert throughput.jax_measure("py", "iqn", "2x64", 1, 1, 3, 1, ref_agents="/vf")["updates_per_s"] == 42.0
    assert seen[0][2] == "benchmarks.jax_reference"

    def failing_run(command, cwd, capture_output, text, check):
        return subprocess.CompletedProcess(command, 1, stdout="", stderr="ModuleNotFoundError: No module named 'distrax'")

    monkeypatch.setattr(throughput.subprocess, "run", failing_run)
    with pytest.raises(SystemExit, match="(?s)benchmarks.jax_reference failed.*distrax"):
        throughput.jax_measure("py", "iqn", "2x64", 1, 1, 3, 1, ref_agents="/vf")
