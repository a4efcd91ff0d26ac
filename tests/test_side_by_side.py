"""``benchmarks.throughput --jax``: the JAX update (``benchmarks/jax_fql.py``, in its own process) and ours
alternate round by round and end in one table with the ratios."""

import pytest

from benchmarks import throughput

pytestmark = pytest.mark.usefixtures("one_thread")


def test_side_by_side_table_has_every_round_and_the_ratio_of_the_medians(monkeypatch, capsys):
    calls = []

    def fake_jax(python, algo, net, threads, windows, window_updates, warmup):
        calls.append((algo, net))
        return dict(updates_per_s=10.0 * len(calls), first_update_s=1.0, jax="0.0")

    monkeypatch.setattr(throughput, "jax_measure", fake_jax)
    throughput.main(["--jax", "--threads", "2", "--nets", "1x16", "--algos", "fql", "cfql", "--modes", "eager",
                     "--rounds", "2", "--windows", "1", "--window-updates", "2", "--warmup", "1"])
    out = capsys.readouterr().out
    assert "threads 2," in out.splitlines()[0]  # ours runs on the thread count JAX is given
    assert calls == [("fql", "1x16"), ("cfql", "1x16")] * 2  # alternating rounds, JAX before ours each time
    rows = [line for line in out.splitlines() if line.startswith("| fql") or line.startswith("| cfql")]
    assert len(rows) == 2
    cells = [c.strip() for c in rows[0].split("|")[1:-1]]
    assert cells[:3] == ["fql", "1x16", "10.0 / 30.0"]
    ours = [float(v) for v in cells[3].split(" / ")]
    assert len(ours) == 2
    assert float(cells[4].rstrip("x")) == pytest.approx(sum(ours) / 2 / 20.0, abs=0.01)  # medians of two: means


def test_side_by_side_refuses_algorithms_without_a_jax_update():
    with pytest.raises(SystemExit, match="compares fql, cfql only"):
        throughput.main(["--jax", "--algos", "iql", "--nets", "1x16"])
