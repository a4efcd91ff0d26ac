"""CFQL and FQL trained through rl-zoo3's own ``train.py`` (registered by ``benchmarks.zoo``)."""

import numpy as np
import pytest
import yaml

pytest.importorskip("rl_zoo3")

from sb3_cfql import CFQL  # noqa: E402
from tests.helpers import make_ogbench_npz  # noqa: E402

ENV = "cube-single-singletask-task1-v0"


@pytest.mark.parametrize("algo", ["cfql", "fql"])
def test_rl_zoo_trains_saves_and_evaluates_with_success_rate(algo, tmp_path, monkeypatch, one_thread):
    from benchmarks import zoo

    (tmp_path / "data").mkdir()
    make_ogbench_npz(tmp_path / "data" / "cube-single-play-v0.npz", n_episodes=3, ep_len=20)
    monkeypatch.setenv("OGBENCH_DATA_DIR", str(tmp_path / "data"))
    entry = yaml.safe_load(open(f"benchmarks/hyperparams/zoo_{algo}.yml"))[ENV]
    entry.update(n_timesteps=20, policy_kwargs="dict(net_arch=[16, 16])", batch_size=8)
    conf = tmp_path / "conf.yml"
    conf.write_text(yaml.safe_dump({ENV: entry}))
    monkeypatch.chdir(tmp_path)
    zoo.main(["--algo", algo, "--env", ENV, "-conf", str(conf), "-f", "logs", "--seed", "0",
              "--eval-freq", "10", "--eval-episodes", "1", "--n-eval-envs", "1", "--verbose", "0"])

    run = tmp_path / "logs" / algo / f"{ENV}_1"
    model = CFQL.load(run / f"{ENV}.zip")
    assert model.num_timesteps == 20 and model.causal == (algo == "cfql")
    assert model.predict(model.observation_space.sample())[0].shape == (5,)
    evals = np.load(run / "evaluations.npz")
    assert list(evals["timesteps"]) == [10, 20]
    assert evals["successes"].shape == (2, 1)  # is_success reached EvalCallback
    assert (run / ENV / "config.yml").exists()
