"""The front door: the README (its length, what it leaves out, its links, its quick start run as a new user
would), CITATION.cff, the changelog, the command lines' --help and errors, and the documentation site."""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import sb3_cfql
from sb3_cfql.data.dataset import DatasetError

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
TASK = "cube-single-singletask-task1-v0"


# ------------------------------------------------------------------------------------------ README
def test_readme_is_short_and_in_the_order_a_newcomer_reads_it():
    assert len(README.splitlines()) <= 200
    headings = re.findall(r"^## (.+)$", README, re.M)
    assert headings == [
        "Install",
        "Quick start",
        "Algorithms",
        "The two commands",
        "Results",
        "Fidelity",
        "Speed",
        "Limitations",
        "Citing",
        "License",
    ]
    first_screen = "\n".join(README.splitlines()[:60])
    assert "pip install -e ." in first_screen and "```python" in first_screen


def test_readme_has_no_dates_machine_descriptions_commit_hashes_or_run_logs():
    assert not re.search(r"\b20\d\d-\d\d-\d\d\b", README), "a date"
    assert not re.search(r"\b(this|our) (2-core )?machine\b|\bEPYC\b|\bZen\b|AVX", README, re.I), (
        "a machine description"
    )
    code_free = re.sub(r"```.*?```", "", README, flags=re.S)
    assert not re.search(r"\b(?=[0-9a-f]*[a-f])(?=[0-9a-f]*[0-9])[0-9a-f]{7,40}\b", code_free), "a commit hash"
    run_log = (
        r"\b\d+ (tests )?passed\b|\b\d+ skipped\b|\bran (on|in)\b|\bin \d+(\.\d+)? (s|seconds|minutes)\b|\bmeasured\b"
    )
    assert not re.search(run_log, code_free, re.I), "a run log"


def test_readme_links_papers_and_files_that_exist():
    for arxiv in ("2502.02538", "2510.07650", "2410.20092", "2110.06169", "2305.09836", "1806.06923"):
        assert f"https://arxiv.org/abs/{arxiv}" in README
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", README):
        if not target.startswith("http"):
            assert (ROOT / target).exists(), target
    assert "pip install 'sb3_cfql[" not in README  # the package installs from a clone, not from an index
    assert "<!-- results table -->" in README


def test_bibtex_entries_of_the_readme_and_the_citing_page_are_the_same():
    def entries(text):
        return sorted(re.findall(r"^@\w+\{[^@]*?^\}", text, re.M | re.S))

    page = (ROOT / "docs" / "misc" / "citing.md").read_text()
    assert len(entries(README)) == 4 and entries(page) == entries(README)


# ---------------------------------------------------------------------------------- the quick start
# (what the quick start says, what the tiny run uses instead): each must be in the block, so that a change of
# the README that these no longer match fails here instead of silently running at full size.
TINY = [
    ("episodes=20, episode_length=200", "episodes=2, episode_length=30"),
    (
        'make_env("cube-single-singletask-task1-v0")',
        'make_env("cube-single-singletask-task1-v0", max_episode_steps=10)',
    ),
    ("model.learn(3_000)", "model.learn(30)"),
    ("n_envs=2, seed=0)", "n_envs=2, seed=0, max_episode_steps=10)"),
    ("n_eval_episodes=4", "n_eval_episodes=2"),
    ("learn_online(1_000,", "learn_online(20,"),
]


def readme_quickstart() -> str:
    """The Python block between the README's quick-start markers."""
    section = README.split("<!-- quickstart start -->", 1)[1].split("<!-- quickstart end -->", 1)[0]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, "the README's quick start has no python block between its markers"
    return match.group(1)


def run_fresh(code: str, folder: Path, timeout: int) -> subprocess.CompletedProcess:
    """``code`` in a new Python, in ``folder``, with an empty home folder and OGBench downloads off."""
    home = folder / "home"
    home.mkdir()
    (folder / "quickstart.py").write_text(code)
    env = {k: v for k, v in os.environ.items() if k not in ("OGBENCH_DATA_DIR", "PYTHONPATH")}
    env.update(HOME=str(home), SB3_CFQL_DOWNLOAD="0", MUJOCO_GL=os.environ.get("MUJOCO_GL", "egl"))
    return subprocess.run(
        [sys.executable, "quickstart.py"], cwd=folder, env=env, capture_output=True, text=True, timeout=timeout
    )


def check_quickstart_outputs(folder: Path, result: subprocess.CompletedProcess, timesteps: int) -> None:
    assert result.returncode == 0, result.stderr[-3000:]
    assert "success_rate" in result.stdout  # the evaluation's dict was printed
    assert sorted(p.name for p in (folder / "quickstart_data").iterdir()) == [
        "cube-single-play-v0-val.npz",
        "cube-single-play-v0.npz",
    ]
    assert list((folder / "home").iterdir()) == []  # nothing written to the home folder (no OGBench folder)
    model = sb3_cfql.CFQL.load(folder / "cfql_quickstart.zip")
    assert model.online_objective == "fql" and model.num_timesteps == timesteps


def test_readme_quickstart_runs_at_a_tiny_scale(tmp_path):
    code = readme_quickstart()
    for full, tiny in TINY:
        assert full in code, f"the quick start no longer contains {full!r}: update TINY in this test"
        code = code.replace(full, tiny)
    check_quickstart_outputs(tmp_path, run_fresh(code, tmp_path, timeout=500), timesteps=30 + 20)


@pytest.mark.slow
def test_readme_quickstart_runs_as_written(tmp_path):
    check_quickstart_outputs(tmp_path, run_fresh(readme_quickstart(), tmp_path, timeout=1200), timesteps=3_000 + 1_000)


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    from sb3_cfql.data.generate import generate_dataset

    folder = tmp_path_factory.mktemp("data")
    train, _ = generate_dataset("cube-single", episodes=2, episode_length=30, out_dir=str(folder), progress=False)
    return train


def small_cfql(data, env):
    return sb3_cfql.CFQL("MlpPolicy", env, dataset=data, policy_kwargs=dict(net_arch=[16]), batch_size=8, seed=0)


def test_a_loaded_model_fine_tunes_with_the_data_given_to_load(tiny_data, tmp_path):
    env = sb3_cfql.make_env(TASK, max_episode_steps=10)
    model = small_cfql(tiny_data, env)
    model.learn(5)
    model.save(tmp_path / "model")
    loaded = sb3_cfql.CFQL.load(tmp_path / "model", env=env, dataset=tiny_data)
    loaded.learn_online(6, objective="fql")
    assert loaded.num_timesteps == 11 and loaded.online_size() == 6
    assert loaded.offline_buffer.size() == model.offline_buffer.size()


def test_a_loaded_model_without_data_says_how_to_give_it_instead_of_downloading(tiny_data, tmp_path, monkeypatch):
    monkeypatch.setenv("OGBENCH_DATA_DIR", str(tmp_path / "empty-ogbench-folder"))  # no file of the task there
    monkeypatch.setenv("SB3_CFQL_DOWNLOAD", "1")  # downloads allowed: learn_online must still not start one

    def no_download(*args, **kwargs):
        raise AssertionError("learn_online started a download")

    monkeypatch.setattr("sb3_cfql.data.ogbench_data.download_dataset", no_download)
    env = sb3_cfql.make_env(TASK, max_episode_steps=10)
    model = small_cfql(tiny_data, env)
    model.learn(3)
    model.save(tmp_path / "model")
    loaded = sb3_cfql.CFQL.load(tmp_path / "model", env=env)
    with pytest.raises(
        DatasetError, match=r"learn_online\(objective='fql'\).*CFQL\.load\(path, env=env, dataset=PATH\)"
    ):
        loaded.learn_online(5, objective="fql")
    assert loaded.num_timesteps == 3 and loaded.replay_buffer is None  # nothing ran
    loaded.set_dataset(tiny_data)  # the other way to give it
    loaded.learn_online(4)
    assert loaded.online_size() == 4


def test_a_loaded_model_without_an_env_names_load_s_env_argument(tiny_data, tmp_path):
    small_cfql(tiny_data, sb3_cfql.make_env(TASK)).save(tmp_path / "model")
    with pytest.raises(ValueError, match=r"CFQL\.load\(path, env=env\)"):
        sb3_cfql.CFQL.load(tmp_path / "model").learn_online(5)


# Each algorithm page's example, at a tiny scale on the module's small dataset (the lines it replaces must be there).
PAGE_TINY = [
    (
        'data, _ = generate_dataset("cube-single", episodes=20, episode_length=200, out_dir="quickstart_data")',
        "data = DATA",
    ),
    (
        'make_env("cube-single-singletask-task1-v0")',
        'make_env("cube-single-singletask-task1-v0", max_episode_steps=10)',
    ),
    ("net_arch=[64, 64]), batch_size=64", "net_arch=[16]), batch_size=8"),
    ("model.learn(3_000)", "model.learn(10)"),
    ("n_envs=2, seed=0)", "n_envs=2, seed=0, max_episode_steps=5)"),
    ("n_eval_episodes=4", "n_eval_episodes=2"),
    ("model.learn_online(1_000)", "model.learn_online(12)"),
]


def page_example(name: str) -> str:
    page = (ROOT / "docs" / "modules" / f"{name}.md").read_text()
    return re.search(r"## Example\n.*?```python\n(.*?)```", page, re.S).group(1)


def test_the_algorithm_pages_share_one_example():
    """Each page's example is CFQL's with its own class and name, so running one covers the code of all."""
    reference = page_example("cfql")
    for name, cls in sb3_cfql.ALGOS.items():
        assert page_example(name) == reference.replace("CFQL", cls.__name__).replace(
            "cfql_cube_single", f"{name}_cube_single"
        )


@pytest.fixture(scope="module")
def tiny_offline(tiny_data):
    """``tiny_data`` loaded and relabelled for the task once (each load of a file builds an env)."""
    from sb3_cfql.data.resolve import load_any

    return load_any(str(tiny_data), TASK)[0]


@pytest.mark.parametrize(
    "name", [pytest.param(n, marks=() if n == "cfql" else pytest.mark.slow) for n in sb3_cfql.ALGOS]
)
def test_each_algorithm_page_s_example_runs_at_a_tiny_scale(name, tiny_offline, tmp_path, monkeypatch, capsys):
    code = page_example(name)
    for full, tiny in PAGE_TINY:
        assert full in code, f"docs/modules/{name}.md no longer contains {full!r}: update PAGE_TINY"
        code = code.replace(full, tiny)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, f"docs/modules/{name}.md", "exec"), {"DATA": tiny_offline})
    assert "success_rate" in capsys.readouterr().out
    loaded = sb3_cfql.ALGOS[name].load(tmp_path / f"{name}_cube_single.zip")
    assert loaded.num_timesteps == 10


# ----------------------------------------------------------------------- CITATION.cff and CHANGELOG
def test_citation_file_describes_this_version_and_cites_the_papers():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert str(cff["version"]) == sb3_cfql.__version__ and cff["license"] == "MIT"
    titles = [ref["title"] for ref in cff["references"]]
    assert "Causal Flow Q-Learning for Robust Offline Reinforcement Learning" in titles
    assert {"Flow Q-Learning", "Value Flows", "OGBench: Benchmarking Offline Goal-Conditioned RL"} <= set(titles)


def test_changelog_opens_with_this_version():
    releases = re.findall(r"^## (\d+\.\d+\.\d+)$", (ROOT / "CHANGELOG.md").read_text(), re.M)
    assert releases[0] == sb3_cfql.__version__ and "0.1.0" in releases


# ------------------------------------------------------------------------------------ command lines
CLIS = [
    "run",
    "sweep",
    "report",
    "throughput",
    "memory",
    "precision",
    "export_latency",
    "acting",
    "jax_fql",
    "jax_reference",
]


@pytest.mark.parametrize("name", CLIS + ["generate", "demo"])
def test_every_help_shows_the_defaults_and_their_cost(name, capsys):
    if name == "generate":
        from sb3_cfql.data import generate as module
    elif name == "demo":
        from sb3_cfql import demo as module
    else:
        module = importlib.import_module(f"benchmarks.{name}")
    with pytest.raises(SystemExit) as exit_:
        module.main(["--help"])
    assert exit_.value.code == 0
    text = capsys.readouterr().out
    options = [line for line in text.splitlines() if re.match(r"^  --(?!help)", line)]
    assert options and text.count("(default:") >= len(options) - text.count("required") - 2, text
    assert "Cost" in text, "the help does not say what the defaults cost"


@pytest.mark.parametrize(
    "name,argv,says",
    [
        ("run", ["--algo", "cfql", "--env", "nope-v0", "--conf", "cpu"], "has no entry"),
        ("run", ["--algo", "cfql", "--env", "cube-single-singletask-task2-v0", "--conf", "nope"], "not found"),
        ("run", ["--algo", "cfql", "--env", "cube-single-singletask-task2-v0", "--hyperparams", "alpha"], "key=value"),
        ("sweep", ["--conf", "nope"], "not found"),
        ("report", ["/no/such/folder"], "no such"),
    ],
)
def test_a_broken_configuration_is_one_error_line_and_status_2(name, argv, says, capsys):
    module = importlib.import_module(f"benchmarks.{name}")
    assert module.cli(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"python -m benchmarks.{name}: error: ") and says in lines[0], lines


def test_a_missing_package_names_its_extra(capsys):
    from sb3_cfql.data.cli import run_cli

    def needs_ray(argv):
        raise ModuleNotFoundError("No module named 'ray'", name="ray")

    assert run_cli(needs_ray, "prog") == 2
    assert capsys.readouterr().err.strip() == (
        "prog: error: the 'ray' package is not installed: install the 'bench' extra, "
        "pip install -e '.[bench]' in the repository's folder"
    )


def test_the_module_entry_point_exits_with_status_2_and_no_traceback():
    result = subprocess.run(
        [sys.executable, "-m", "benchmarks.run", "--algo", "cfql", "--env", "nope-v0", "--conf", "cpu"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1].startswith("python -m benchmarks.run: error: ")


def test_smoke_runs_never_compile():
    from benchmarks.common import algo_names
    from benchmarks.run import resolve_config

    for algo in algo_names():
        cfg = resolve_config(algo, "cube-single-singletask-task2-v0", conf="cpu", smoke=True)
        assert cfg["torch_compile"] is False, algo


def test_the_generator_keeps_a_small_file_out_of_the_ogbench_folder(tmp_path, monkeypatch, capsys):
    from sb3_cfql.data.generate import main, output_folder

    ogbench = tmp_path / "ogbench"
    monkeypatch.setenv("OGBENCH_DATA_DIR", str(ogbench))
    assert output_folder(None, 1000, 1001) == str(ogbench)
    assert output_folder(None, 100, 1001) == str(ogbench / "generated-100x1001")
    assert output_folder(None, 100, 1001, official_name=True) == str(ogbench)
    assert output_folder(str(tmp_path / "mine"), 3, 10) == str(tmp_path / "mine")
    # Asked to write a small file into the OGBench folder itself: one error line, status 2, nothing written.
    assert main(["--env", "cube-single", "--episodes", "1", "--episode-length", "10", "--out", str(ogbench)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sb3-cfql-generate: error: ") and "--official-name" in err[0]
    assert not ogbench.exists()
    assert main(["--env", "cube-sngle", "--episodes", "1"]) == 2
    assert "Unknown environment family 'cube-sngle'" in capsys.readouterr().err
    # Without --out, the small file goes to its own subfolder.
    assert main(["--env", "cube-single", "--episodes", "1", "--episode-length", "10", "--no-progress"]) == 0
    assert sorted(os.listdir(ogbench)) == ["generated-1x10"]


# ----------------------------------------------------------------------------------- the docs site
def test_every_page_is_in_the_site_and_every_algorithm_has_one():
    docs = ROOT / "docs"
    index = (docs / "index.md").read_text()
    pages = {str(p.relative_to(docs).with_suffix("")) for p in docs.rglob("*.md")}
    listed = set(re.findall(r"^([\w/]+)$", index, re.M))
    assert pages - {"index"} <= listed, pages - {"index"} - listed
    assert {f"modules/{name}" for name in sb3_cfql.ALGOS} <= pages
    for name in sb3_cfql.ALGOS:
        page = (docs / "modules" / f"{name}.md").read_text()
        for section in (
            "## Notes",
            "## Can I use?",
            "## Example",
            "## Results",
            "## How to replicate",
            "## Parameters",
        ):
            assert section in page, (name, section)


def test_the_docs_build_with_warnings_as_errors(tmp_path):
    """The site as ``make docs`` builds it (skipped where the ``docs`` extra is not installed; CI runs ``make docs``)."""
    pytest.importorskip("sphinx")
    pytest.importorskip("myst_parser")
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "sphinx",
            "-W",
            "--keep-going",
            "-b",
            "html",
            "-q",
            str(ROOT / "docs"),
            str(tmp_path / "html"),
        ],
        capture_output=True,
        text=True,
        timeout=1200,
    )
    assert result.returncode == 0, result.stderr[-5000:]
    assert (tmp_path / "html" / "modules" / "cfql.html").is_file()
