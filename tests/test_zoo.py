"""The registered algorithms through rl-zoo3's own train, enjoy, record_video and push_to_hub (``benchmarks.zoo``)."""

import os

import numpy as np
import pytest
import yaml

pytest.importorskip("rl_zoo3")

import sb3_cfql  # noqa: E402
from tests.helpers import make_ogbench_npz  # noqa: E402

ENV = "cube-single-singletask-task1-v0"


@pytest.fixture
def zoo_dir(tmp_path, monkeypatch):
    """A working folder with a small cube-single dataset that the zoo's ``dataset`` key finds."""
    (tmp_path / "data").mkdir()
    make_ogbench_npz(tmp_path / "data" / "cube-single-play-v0.npz", n_episodes=3, ep_len=20)
    monkeypatch.setenv("OGBENCH_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_register_adds_every_algorithm_of_the_package_registry():
    import rl_zoo3

    from benchmarks import zoo

    assert zoo.register() == list(sb3_cfql.ALGOS)
    for name, cls in sb3_cfql.ALGOS.items():
        assert rl_zoo3.ALGOS[name] is cls


@pytest.mark.parametrize("algo", ["cfql", "fql"])
def test_rl_zoo_trains_saves_and_evaluates_with_success_rate(algo, zoo_dir, one_thread):
    """The shipped zoo hyperparameter files, cut down to 20 updates."""
    from benchmarks import zoo

    entry = yaml.safe_load(
        open(os.path.join(os.path.dirname(__file__), "..", "benchmarks", "hyperparams", f"zoo_{algo}.yml"))
    )[ENV]
    entry.update(n_timesteps=20, policy_kwargs="dict(net_arch=[16, 16])", batch_size=8)
    conf = zoo_dir / "conf.yml"
    conf.write_text(yaml.safe_dump({ENV: entry}))
    zoo.main(
        [
            "--algo",
            algo,
            "--env",
            ENV,
            "-conf",
            str(conf),
            "-f",
            "logs",
            "--seed",
            "0",
            "--eval-freq",
            "10",
            "--eval-episodes",
            "1",
            "--n-eval-envs",
            "1",
            "--verbose",
            "0",
        ]
    )

    run = zoo_dir / "logs" / algo / f"{ENV}_1"
    model = sb3_cfql.ALGOS[algo].load(run / f"{ENV}.zip")
    assert model.num_timesteps == 20 and model.causal == (algo == "cfql")
    assert model.predict(model.observation_space.sample())[0].shape == (5,)
    evals = np.load(run / "evaluations.npz")
    assert list(evals["timesteps"]) == [10, 20]
    assert evals["successes"].shape == (2, 1)  # is_success reached EvalCallback
    assert (run / ENV / "config.yml").exists()


def fake_hub(monkeypatch):
    """``huggingface_hub.HfApi`` without network: the repo is created empty, the upload records the folder."""
    from huggingface_hub import HfApi

    uploads = []
    monkeypatch.setattr(HfApi, "create_repo", lambda self, repo_id, **kw: f"https://hub.invalid/{repo_id}")
    monkeypatch.setattr(
        HfApi, "snapshot_download", lambda self, repo_id, local_dir, **kw: os.makedirs(local_dir, exist_ok=True)
    )

    def upload_folder(self, repo_id, folder_path, commit_message, **kw):
        files = sorted(
            os.path.relpath(os.path.join(d, f), folder_path) for d, _, names in os.walk(folder_path) for f in names
        )
        uploads.append(dict(repo_id=repo_id, folder=str(folder_path), files=files, message=commit_message))

    monkeypatch.setattr(HfApi, "upload_folder", upload_folder)
    return uploads


def read_video(path):
    import imageio.v2 as imageio

    reader = imageio.get_reader(str(path), format="FFMPEG")
    try:
        return np.stack([np.asarray(f) for f in reader])
    finally:
        reader.close()


@pytest.mark.slow  # about 35 s per algorithm on 2 cores (four rl-zoo runs, each building its envs)
@pytest.mark.parametrize("algo", list(sb3_cfql.ALGOS))
def test_every_registered_algorithm_trains_enjoys_records_and_pushes_through_rl_zoo(
    algo, zoo_dir, monkeypatch, capsys, one_thread
):
    """Hyperparameters every algorithm takes; episodes of 6 steps, rendered at 64 x 64."""
    pytest.importorskip("imageio_ffmpeg")
    from benchmarks import zoo

    conf = zoo_dir / "conf.yml"
    conf.write_text(
        yaml.safe_dump(
            {
                ENV: dict(
                    n_timesteps=10,
                    policy="MlpPolicy",
                    policy_kwargs="dict(net_arch=[16, 16])",
                    batch_size=8,
                    dataset="cube-single-play-singletask-task1-v0",
                    env_wrapper="sb3_cfql.common.env_util.IsSuccessWrapper",
                )
            }
        )
    )
    env_kwargs = ["--env-kwargs", "max_episode_steps:6", "width:64", "height:64"]
    common = ["--algo", algo, "--env", ENV, "-f", "logs", "--seed", "0"]
    zoo.main(["train", *common, "-conf", str(conf), "--eval-freq", "-1", "--verbose", "0", *env_kwargs])
    run = zoo_dir / "logs" / algo / f"{ENV}_1"
    assert sb3_cfql.ALGOS[algo].load(run / f"{ENV}.zip").num_timesteps == 10

    capsys.readouterr()
    zoo.main(["enjoy", *common, "--no-render", "-n", "12"])  # env kwargs come back from the run's args.yml
    out = capsys.readouterr().out
    assert "2 Episodes" in out and "Mean episode length: 6.00" in out and "Success rate:" in out

    zoo.main(["record_video", *common, "-n", "8"])
    videos = list((run / "videos").glob("*.mp4"))
    assert len(videos) == 1
    assert read_video(videos[0]).shape == (9, 64, 64, 3)  # the reset frame and one per step, at the run's render size

    uploads = fake_hub(monkeypatch)
    zoo.main(["push_to_hub", *common, "-n", "6", "-orga", "someone", "-m", "test upload"])
    assert len(uploads) == 1
    upload = uploads[0]
    assert upload["repo_id"] == f"someone/{algo}-{ENV}" and upload["message"] == "test upload"
    for name in (
        f"{algo}-{ENV}.zip",
        "README.md",
        "config.yml",
        "args.yml",
        "env_kwargs.yml",
        "results.json",
        "replay.mp4",
    ):
        assert name in upload["files"], name
    card = open(os.path.join(upload["folder"], "README.md")).read()
    assert sb3_cfql.ALGOS[algo].__name__ in card and ENV in card
    assert read_video(os.path.join(upload["folder"], "replay.mp4")).shape[1:] == (64, 64, 3)


def test_unknown_command_names_the_known_ones():
    from benchmarks import zoo

    with pytest.raises(ValueError, match="train, enjoy, record_video, push_to_hub"):
        zoo.run("plot", [])
