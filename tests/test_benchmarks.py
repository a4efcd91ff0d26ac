"""The rl-zoo style benchmark: hyperparameter files, runner folders, resumable sweep, report."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import sb3_cfql
from benchmarks import common, report, run, sweep
from benchmarks.common import HyperparamsError

FAMILIES = ("cube-single", "cube-double", "scene", "puzzle-3x3", "puzzle-4x4")
STATE_ALPHA = {"cube-single": 300, "cube-double": 300, "scene": 300, "puzzle-3x3": 1000, "puzzle-4x4": 1000}
PIXEL_ALPHA = {"cube-single": 300, "cube-double": 100, "scene": 100, "puzzle-3x3": 300, "puzzle-4x4": 300}
PIXEL_TASKS = [f"visual-{f}-singletask-task{i}-v0" for f in FAMILIES for i in range(1, 6)]
STATE_TASKS = [f"{f}-singletask-task{i}-v0" for f in FAMILIES for i in range(1, 6)]
REPO = Path(__file__).resolve().parent.parent

# A tiny configuration: two 2-layer 16-unit networks, 3 generated episodes of 60 rows, short eval episodes.
TINY = {
    "n_timesteps": 40,
    "policy": "MlpPolicy",
    "policy_kwargs": "dict(net_arch=[16, 16])",
    "alpha": 300,
    "batch_size": 16,
    "flow_steps": 2,
    "dataset_episodes": 2,
    "dataset_episode_length": 60,
    "eval_freq": 20,
    "n_eval_episodes": 2,
    "n_eval_envs": 2,
    "eval_env_kwargs": {"max_episode_steps": 10},
    "log_interval": 20,
}


def tiny_conf(tmp_path, keys=("cube-single-singletask-task2-v0",), **changes):
    path = tmp_path / "tiny.yml"
    path.write_text(yaml.safe_dump({k: {**TINY, **changes} for k in keys}))
    return str(path)


# ----------------------------------------------------------------------------------- hyperparameters
@pytest.mark.parametrize("algo", ["cfql", "fql"])
def test_yaml_covers_the_25_pixel_and_25_state_tasks_with_the_alpha_of_their_family(algo):
    entries = common.read_hyperparams_file(common.hyperparams_path(algo))
    assert set(PIXEL_TASKS) | set(STATE_TASKS) <= set(entries)
    for env in PIXEL_TASKS + STATE_TASKS:
        cfg = common.load_hyperparams(algo, env)
        family = common.family_of(env)
        pixels = env.startswith("visual-")
        assert cfg["alpha"] == (PIXEL_ALPHA if pixels else STATE_ALPHA)[family], env
        assert cfg["n_timesteps"] == (500_000 if pixels else 1_000_000), env
        assert cfg["n_critics"] == 2 and cfg["batch_size"] == 256 and cfg["gamma"] == 0.99
        assert cfg["policy"] == ("CnnPolicy" if pixels else "MlpPolicy")
        assert cfg["policy_kwargs"] == {"net_arch": [512, 512, 512, 512]}
        if pixels:
            assert (cfg["frame_stack"], cfg["p_aug"], cfg["eval_freq"], cfg["n_eval_episodes"]) == (3, 0.5, 100_000, 50)
        if algo == "cfql":
            expected = 15 if env == "visual-cube-double-singletask-task1-v0" else 1
            assert cfg["disc_coef"] == expected, env
        else:
            assert "disc_coef" not in cfg


@pytest.mark.parametrize("algo", ["cfql", "fql"])
def test_cpu_suite_has_two_families_with_and_without_a_confounder_at_3x256(algo):
    entries = common.read_hyperparams_file(common.hyperparams_path(algo, "cpu"))
    assert len(entries) == 4
    families = {common.family_of(common.split_env_key(k)[0]) for k in entries}
    assert families == {"cube-single", "cube-double"}
    tagged = [k for k in entries if "@" in k]
    assert len(tagged) == 2
    for key in entries:
        cfg = common.load_hyperparams(algo, key, "cpu")
        assert cfg["policy_kwargs"] == {"net_arch": [256, 256, 256]}
        conf = common.make_confounder(cfg["confounder"])
        assert (conf is not None) == ("@" in key)
    # The cube-double confounder hides both cubes' orientation dims of the 37-dim state.
    conf = common.make_confounder(
        common.load_hyperparams(algo, "cube-double-singletask-task2-v0@hide-orientation", "cpu")["confounder"]
    )
    obs = np.ones((2, 37), dtype=np.float32)
    conf.apply_dataset(obs)
    assert np.flatnonzero(obs[0] == 0).tolist() == [22, 23, 24, 25, 26, 27, 31, 32, 33, 34, 35, 36]


def test_unknown_env_id_names_the_file_and_the_known_ids():
    with pytest.raises(HyperparamsError) as info:
        common.load_hyperparams("cfql", "cube-triple-singletask-task1-v0")
    message = str(info.value)
    assert "cfql.yml" in message and "visual-cube-single-singletask-task1-v0" in message


def test_unknown_hyperparameter_key_is_rejected(tmp_path):
    conf = tiny_conf(tmp_path, batchsize=32)
    with pytest.raises(HyperparamsError, match="batchsize"):
        common.load_hyperparams("cfql", "cube-single-singletask-task2-v0", conf)


def test_policy_kwargs_string_is_parsed_without_running_code():
    assert common.parse_policy_kwargs("dict(net_arch=[64, 64], share_features_extractor=True)") == {
        "net_arch": [64, 64],
        "share_features_extractor": True,
    }
    assert common.parse_policy_kwargs({"net_arch": [8]}) == {"net_arch": [8]}
    with pytest.raises(HyperparamsError, match="not a literal"):
        common.parse_policy_kwargs("dict(activation_fn=nn.ReLU)")
    with pytest.raises(HyperparamsError):
        common.parse_policy_kwargs("__import__('os').system('true')")


def test_small_generated_datasets_never_take_the_official_file_name(tmp_path):
    cfg = common.load_hyperparams("cfql", "cube-single-singletask-task2-v0", "cpu")
    spec = common.dataset_spec("cube-single-singletask-task2-v0", cfg, tmp_path)
    assert spec["path"] == str(tmp_path / "generated-100x1001" / "cube-single-play-v0.npz")
    full = common.dataset_spec(
        "visual-scene-singletask-task1-v0",
        common.load_hyperparams("cfql", "visual-scene-singletask-task1-v0"),
        tmp_path,
    )
    assert full["path"] == str(tmp_path / "visual-scene-play-v0.npz") and full["pixels"]


# ------------------------------------------------------------------------------------------ runner
@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """One real tiny run (generated dataset, 40 updates of 16-unit networks, 2 evaluations)."""
    tmp = tmp_path_factory.mktemp("bench")
    conf = tiny_conf(tmp)
    logs = tmp / "logs"
    results = run.main(
        [
            "--algo",
            "cfql",
            "--env",
            "cube-single-singletask-task2-v0",
            "--conf",
            conf,
            "--log-folder",
            str(logs),
            "--data-dir",
            str(tmp / "data"),
            "--quiet",
            "--data-workers",
            "1",
        ]
    )
    return dict(
        tmp=tmp,
        conf=conf,
        logs=logs,
        result=results[0],
        folder=common.run_dir(logs, "cfql", "cube-single-singletask-task2-v0", 1),
    )


def test_run_writes_the_rl_zoo_folder(tiny_run):
    folder = tiny_run["folder"]
    env = "cube-single-singletask-task2-v0"
    for name in (
        "evaluations.npz",
        f"{env}.zip",
        f"{env}/config.yml",
        f"{env}/args.yml",
        "progress.csv",
        "log.txt",
        "result.json",
    ):
        assert (folder / name).is_file(), name
    with np.load(folder / "evaluations.npz") as data:
        assert data["timesteps"].tolist() == [20, 40]
        assert data["results"].shape == data["ep_lengths"].shape == data["successes"].shape == (2, 2)
    result = json.loads((folder / "result.json").read_text())
    assert result["n_timesteps"] == 40 and result["final_eval_timestep"] == 40 and result["seed"] == 1
    assert 0.0 <= result["final_success_rate"] <= 1.0 and result["updates_per_s"] > 0
    config = yaml.safe_load((folder / env / "config.yml").read_text())
    assert config["policy_kwargs"] == {"net_arch": [16, 16]} and config["alpha"] == 300
    # A generated dataset with its validation file, in the small-dataset subfolder.
    assert (tiny_run["tmp"] / "data" / "generated-2x60" / "cube-single-play-v0-val.npz").is_file()


def test_run_evaluates_each_algorithm_as_its_reference_does(tmp_path, tiny_run, monkeypatch):
    # IQL's reference evaluates the Gaussian mean; sampling its unit-std Gaussian failed nearly every episode.
    made = []
    base = run._eval_callback_class

    def recording_class():
        cls = base()

        class Recording(cls):
            def __init__(self, *args, **kwargs):
                super().__init__(*args, **kwargs)
                made.append(self.deterministic)

        return Recording

    monkeypatch.setattr(run, "_eval_callback_class", recording_class)
    iql = {k: v for k, v in TINY.items() if k != "flow_steps"}
    conf = tmp_path / "iql.yml"
    conf.write_text(yaml.safe_dump({"cube-single-singletask-task2-v0": {**iql, "alpha": 1.0}}))
    args = [
        "--env",
        "cube-single-singletask-task2-v0",
        "--conf",
        str(conf),
        "--data-dir",
        str(tiny_run["tmp"] / "data"),
    ]
    (iql_result,) = run.main(["--algo", "iql", *args, "--log-folder", str(tmp_path / "logs"), "--quiet"])
    assert made == [True] and iql_result["eval_deterministic"] is True
    assert tiny_run["result"]["eval_deterministic"] is False  # CFQL: sampled noise, as its reference


def test_run_evaluates_at_the_last_step_when_the_budget_is_not_a_multiple_of_eval_freq(tmp_path, tiny_run):
    conf = tiny_conf(tmp_path, n_timesteps=30)
    (result,) = run.main(
        [
            "--algo",
            "fql",
            "--env",
            "cube-single-singletask-task2-v0",
            "--conf",
            conf,
            "--log-folder",
            str(tmp_path / "logs"),
            "--data-dir",
            str(tiny_run["tmp"] / "data"),
            "--quiet",
        ]
    )
    with np.load(
        common.run_dir(tmp_path / "logs", "fql", "cube-single-singletask-task2-v0", 1) / "evaluations.npz"
    ) as d:
        assert d["timesteps"].tolist() == [20, 30]
    assert result["final_eval_timestep"] == 30


def test_complete_run_is_skipped_and_incomplete_run_restarts(tiny_run):
    folder, result_file = tiny_run["folder"], tiny_run["folder"] / "result.json"
    before = result_file.stat().st_mtime_ns
    args = [
        "--algo",
        "cfql",
        "--env",
        "cube-single-singletask-task2-v0",
        "--conf",
        tiny_run["conf"],
        "--log-folder",
        str(tiny_run["logs"]),
        "--data-dir",
        str(tiny_run["tmp"] / "data"),
        "--quiet",
    ]
    (again,) = run.main(args)
    assert again.get("skipped") and result_file.stat().st_mtime_ns == before
    # An interrupted run (no result.json, a stale file) is cleared and run again.
    result_file.unlink()
    (folder / "stale.txt").write_text("left by a killed run")
    (fresh,) = run.main(args)
    assert not fresh.get("skipped") and result_file.is_file() and not (folder / "stale.txt").exists()


def test_sweep_plan_skips_exactly_the_complete_runs(tiny_run):
    same = dict(conf=tiny_run["conf"], data_dir=str(tiny_run["tmp"] / "data"))
    runs = sweep.plan_runs(["cfql", "fql"], ["cube-single-singletask-task2-v0"], [1, 2], str(tiny_run["logs"]), **same)
    assert [(r["algo"], r["seed"], r["done"]) for r in runs] == [
        ("cfql", 1, True),
        ("cfql", 2, False),
        ("fql", 1, False),
        ("fql", 2, False),
    ]
    assert not any(
        r["done"]
        for r in sweep.plan_runs(
            ["cfql"], ["cube-single-singletask-task2-v0"], [1], str(tiny_run["logs"]), force=True, **same
        )
    )


# ------------------------------------------------------------------------------------------ report
def write_synthetic_run(logs, algo, env, seed, curve, timesteps=(100, 200, 300), episodes=10):
    folder = common.run_dir(logs, algo, env, seed)
    folder.mkdir(parents=True)
    successes = np.array([[i < round(p * episodes) for i in range(episodes)] for p in curve])
    np.savez(
        folder / "evaluations.npz",
        timesteps=np.array(timesteps),
        results=-np.ones((len(curve), episodes)),
        ep_lengths=np.full((len(curve), episodes), 10),
        successes=successes,
    )
    common.write_json_atomic(folder / "result.json", {"algo": algo, "env": env, "seed": seed})
    return folder


@pytest.fixture
def synthetic_logs(tmp_path):
    logs = tmp_path / "logs"
    finals = {  # (algo, env) -> final success per seed
        ("fql", "visual-cube-single-singletask-task1-v0"): (0.8, 0.6),
        ("cfql", "visual-cube-single-singletask-task1-v0"): (0.9, 0.9),
        ("fql", "visual-cube-single-singletask-task2-v0"): (0.4, 0.6),
        ("cfql", "visual-cube-single-singletask-task2-v0"): (0.5, 0.7),
        ("fql", "cube-double-singletask-task2-v0@hide-orientation"): (0.0, 0.2),
        ("cfql", "cube-double-singletask-task2-v0@hide-orientation"): (0.3, 0.1),
    }
    for (algo, env), values in finals.items():
        for seed, final in enumerate(values, start=1):
            write_synthetic_run(logs, algo, env, seed, (0.0, final / 2, final))
    # An incomplete run: left out and listed.
    common.run_dir(logs, "cfql", "visual-cube-single-singletask-task3-v0", 1).mkdir(parents=True)
    return logs


def test_report_tables_from_synthetic_runs(synthetic_logs, tmp_path):
    out = tmp_path / "results"
    summary = report.make_report(str(synthetic_logs), str(out), reps=200)
    task_md = (out / "per_task.md").read_text()
    # Task 1: CFQL 90 ± 0 is the best; FQL 70 ± 10 is not within 95% of it.
    row = next(line for line in task_md.splitlines() if "cube-single-singletask-task1" in line)
    assert "| 70 ± 10 | **90 ± 0** |" in row
    assert row.rstrip(" |").endswith("81 | 85")  # the paper's FQL and CFQL numbers for this task
    family_csv = (out / "per_family.csv").read_text().splitlines()
    rows = {tuple(line.split(",")[:2]): line.split(",") for line in family_csv[1:]}
    # Per seed the mean over the two cube-single tasks: FQL (0.6, 0.6) -> 60 ± 0; CFQL (0.7, 0.8) -> 75 ± 5.
    assert rows[("visual-cube-single-singletask", "fql")][4:6] == ["60.00", "0.00"]
    assert rows[("visual-cube-single-singletask", "cfql")][4:6] == ["75.00", "5.00"]
    # Normalized mean: (75 + 20) / (60 + 10).
    assert float(rows[("visual-cube-single-singletask", "cfql")][7]) == pytest.approx(95 / 70, abs=1e-3)
    assert "cube-double-singletask@hide-orientation" in (out / "per_family.md").read_text()
    agg = (out / "aggregate.csv").read_text()
    assert "IQM" in agg and "cfql" in agg
    for name in ("learning_curves.png", "families.png", "aggregate.png"):
        assert (out / name).stat().st_size > 10_000, name
    assert "Incomplete runs left out (1)" in summary


def test_report_normalized_mean_reproduces_the_papers_row():
    families = {g: {a: {"mean": v} for a, v in row.items()} for g, row in report.PAPER_FAMILIES.items()}
    assert report.normalized_mean(families)["cfql"] == pytest.approx(1.21, abs=0.01)


def test_numpy_fallback_bootstrap_matches_rliable_point_estimates():
    rng = np.random.default_rng(0)
    scores = {"fql": rng.uniform(size=(4, 5)), "cfql": rng.uniform(size=(4, 5))}
    fallback, method = report.aggregate(scores, reps=300, use_rliable=False)
    assert "numpy" in method
    for algo, x in scores.items():
        low, point, high = fallback[algo]["low"], fallback[algo]["point"], fallback[algo]["high"]
        assert point[1] == pytest.approx(x.mean()) and np.all(low <= point + 1e-9) and np.all(point <= high + 1e-9)
    pytest.importorskip("rliable")
    reference, method = report.aggregate(scores, reps=300)
    assert "rliable" in method
    for algo in scores:
        np.testing.assert_allclose(fallback[algo]["point"], reference[algo]["point"], atol=1e-9)


# ------------------------------------------------------------------------------------------ sweep (Ray)
def _sweep_cmd(conf, logs, data):
    return [
        sys.executable,
        "-m",
        "benchmarks.sweep",
        "--algos",
        "cfql",
        "fql",
        "--conf",
        conf,
        "--seeds",
        "2",
        "--log-folder",
        str(logs),
        "--data-dir",
        str(data),
        "--num-cpus",
        "2",
    ]


@pytest.mark.slow
def test_ray_sweep_resumes_only_unfinished_runs(tmp_path):
    pytest.importorskip("ray")
    conf = tiny_conf(tmp_path)
    logs, data = tmp_path / "logs", tmp_path / "data"
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(REPO)}
    subprocess.run(_sweep_cmd(conf, logs, data), check=True, cwd=REPO, env=env, timeout=600)
    results = sorted(logs.glob("*/*/result.json"))
    assert len(results) == 4
    stamps = {p: p.stat().st_mtime_ns for p in results}
    removed = results[0]
    removed.unlink()
    out = subprocess.run(
        _sweep_cmd(conf, logs, data), check=True, cwd=REPO, env=env, timeout=600, capture_output=True, text=True
    ).stdout
    assert "3 complete (skipped), 1 to run" in out
    assert removed.is_file()
    assert all(p.stat().st_mtime_ns == t for p, t in stamps.items() if p != removed)


@pytest.mark.slow
def test_killed_sweep_resumes(tmp_path):
    pytest.importorskip("ray")
    conf = tiny_conf(tmp_path, n_timesteps=400, eval_freq=200)
    logs, data = tmp_path / "logs", tmp_path / "data"
    env = {**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen(
        _sweep_cmd(conf, logs, data),
        cwd=REPO,
        env=env,
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    deadline = time.time() + 300
    while time.time() < deadline and not list(logs.glob("*/*/result.json")):
        time.sleep(1)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C mid-way: some runs done, others interrupted or not started
    proc.wait(timeout=120)
    finished = {p.parent for p in logs.glob("*/*/result.json")}
    assert 1 <= len(finished) < 4
    out = subprocess.run(
        _sweep_cmd(conf, logs, data), check=True, cwd=REPO, env=env, timeout=600, capture_output=True, text=True
    ).stdout
    assert f"{len(finished)} complete (skipped), {4 - len(finished)} to run" in out
    assert len(list(logs.glob("*/*/result.json"))) == 4


def test_throughput_benchmark_prints_a_row_per_configuration_and_mode(capsys):
    from benchmarks import throughput

    throughput.main(
        [
            "--threads",
            "1",
            "--nets",
            "1x16",
            "--algos",
            "fql",
            "cfql",
            "--modes",
            "eager",
            "bf16",
            "--windows",
            "2",
            "--window-updates",
            "2",
            "--warmup",
            "1",
            "--device",
            "cpu",
        ]
    )
    rows = [line.split() for line in capsys.readouterr().out.splitlines() if line.startswith("cpu ")]
    assert [(r[2], r[4]) for r in rows] == [("fql", "eager"), ("fql", "bf16"), ("cfql", "eager"), ("cfql", "bf16")]
    assert all(float(r[6]) > 0 for r in rows)  # updates/s
    with pytest.raises(ValueError, match="mode"):
        throughput.mode_kwargs("fp8")
    assert throughput.mode_kwargs("graphs+bf16") == dict(torch_compile=dict(mode="reduce-overhead"), precision="bf16")
    assert throughput.mode_kwargs("default") == {} and throughput.mode_kwargs("default+bf16") == dict(precision="bf16")
    throughput.main(["--nets", "1x16", "--algos", "fql", "--modes", "graphs", "--device", "cpu"])
    assert "CUDA graphs need a CUDA device; skipped" in capsys.readouterr().out


@pytest.mark.parametrize("algo", list(sb3_cfql.ALGOS))
def test_zoo_yaml_matches_the_benchmark_yaml_for_the_25_state_tasks(algo):
    """The rl-zoo3 files carry the same algorithm keys as hyperparams/<algo>.yml, no runner keys, the
    task's relabelled dataset and the is_success wrapper."""
    import yaml

    from benchmarks.common import RUNNER_DEFAULTS

    bench = yaml.safe_load(open(f"benchmarks/hyperparams/{algo}.yml"))
    zoo = yaml.safe_load(open(f"benchmarks/hyperparams/zoo_{algo}.yml"))
    assert sorted(zoo) == sorted(k for k in bench if not k.startswith("visual-"))
    for env, entry in zoo.items():
        want = {
            k: v
            for k, v in bench[env].items()
            if k not in RUNNER_DEFAULTS or k in ("n_timesteps", "policy", "policy_kwargs")
        }
        got = {k: v for k, v in entry.items() if k not in ("dataset", "env_wrapper")}
        assert got == want, env
        assert entry["dataset"] == env.replace("-singletask", f"-{bench[env].get('dataset_type', 'play')}-singletask")
        assert entry["env_wrapper"] == "sb3_cfql.common.env_util.IsSuccessWrapper"
