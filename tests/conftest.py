"""Shared test setup: headless rendering and tiny OGBench-format files."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import pytest  # noqa: E402

from tests.helpers import make_ogbench_npz  # noqa: E402


def pytest_configure(config):
    """Under pytest-xdist (``make test`` runs ``TEST_JOBS`` processes) each worker's torch runs on one thread:
    the workers share the machine's cores, and two threads per process on a 2-core machine only add contention."""
    if os.environ.get("PYTEST_XDIST_WORKER"):
        import torch as th

        th.set_num_threads(1)


@pytest.fixture(autouse=True)
def _cpu_unless_marked_gpu(request, monkeypatch):
    """The suite builds its batches on the CPU: on a CUDA machine, ``device="auto"`` stays on the CPU
    except in the tests marked ``gpu``."""
    if request.node.get_closest_marker("gpu") is None:
        import torch as th

        monkeypatch.setattr(th.cuda, "is_available", lambda: False)


@pytest.fixture
def one_thread():
    """Run a test on one torch thread (the training tests are small; two threads on a shared 2-core
    machine only add contention)."""
    import torch as th

    threads = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(threads)


STATE_NAME = "cube-single-play-singletask-task1-v0"
PIXEL_NAME = "visual-cube-single-play-singletask-task1-v0"


@pytest.fixture(scope="session")
def cube_env():
    """The single-task cube-single task1 state env (shared: building one takes about a second)."""
    import ogbench

    env = ogbench.make_env_and_datasets(STATE_NAME, env_only=True)
    yield env
    env.close()


@pytest.fixture(scope="session")
def visual_env():
    """The single-task visual cube-single task1 env (shared: building and resetting one takes seconds)."""
    import ogbench

    env = ogbench.make_env_and_datasets(PIXEL_NAME, env_only=True)
    yield env
    env.close()


@pytest.fixture
def state_npz(tmp_path):
    """``cube-single-play-v0.npz`` (+ ``-val``) in ``tmp_path``: 3 episodes x 20 rows of real env states."""
    return make_ogbench_npz(tmp_path / "cube-single-play-v0.npz", n_episodes=3, ep_len=20)


@pytest.fixture
def pixel_npz(tmp_path):
    """``visual-cube-single-play-v0.npz`` (+ ``-val``) in ``tmp_path``: 2 episodes x 10 rows of random frames."""
    return make_ogbench_npz(tmp_path / "visual-cube-single-play-v0.npz", n_episodes=2, ep_len=10, pixels=True)
