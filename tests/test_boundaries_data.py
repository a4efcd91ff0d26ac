"""Envs, observations and data at the boundary, one test per rule (over ``ALGOS`` where the rule is for every
algorithm; ``docs/datasets.md``, "Checks at the boundary", and ``docs/deployment.md``, "Non-finite observations"):

- an env given by its id is the env ``sb3_cfql.make_env`` builds (the data's success timing, ``is_success``);
- ``predict`` refuses an observation holding NaN or inf, naming the positions, unless told otherwise;
- every array of a dataset is type- and finiteness-checked where it enters;
- an unknown dataset name is a ``DatasetError``; an unknown env id names the id as typed and the closest valid
  ones; ``make_env`` refuses a goal-conditioned dataset name;
- a confounder or a dataset that does not fit the env fails at construction (nothing is loaded there), and
  ``set_dataset`` checks the same way.
"""

import gymnasium
import numpy as np
import pytest

import sb3_cfql
from sb3_cfql.common.env_util import IsSuccessWrapper, make_ogbench_env, make_vec_env
from sb3_cfql.common.policies import NonFiniteObservationError
from sb3_cfql.common.validation import HyperparameterError
from sb3_cfql.data import resolve
from sb3_cfql.data.checks import write_h5
from sb3_cfql.data.confounders import StateConfounder
from sb3_cfql.data.dataset import DatasetError, OfflineDataset
from sb3_cfql.data.ogbench_data import UnknownEnvError, load_ogbench, load_ogbench_dataset
from sb3_cfql.data.resolve import load_any
from tests.helpers import make_ogbench_npz

pytestmark = pytest.mark.usefixtures("one_thread")  # see tests/conftest.py

ENV_ID = "cube-single-singletask-task1-v0"
NAMES = list(sb3_cfql.ALGOS)
TINY = dict(policy_kwargs=dict(net_arch=[8]), batch_size=4, buffer_size=100, seed=0)


def _build(name, env, **kwargs):
    return sb3_cfql.ALGOS[name]("MlpPolicy", env, **{**TINY, **kwargs})


@pytest.fixture(scope="module")
def env():
    env = sb3_cfql.make_env(ENV_ID, max_episode_steps=10)
    yield env
    env.close()


@pytest.fixture(scope="module")
def npz(tmp_path_factory):
    """A tiny cube-single file (+ ``-val``): 2 episodes x 10 rows of real env states."""
    return make_ogbench_npz(tmp_path_factory.mktemp("ogb") / "cube-single-play-v0.npz", n_episodes=2, ep_len=10)


@pytest.fixture(scope="module")
def raw(npz):
    return dict(np.load(npz))


def _write(path, arrays):
    np.savez(path, **arrays)
    return str(path)


# ----------------------------------------------------------------------------------------- envs by id
@pytest.mark.parametrize("name", NAMES)
def test_an_env_given_by_its_id_is_the_env_make_env_builds(name):
    """``ALGO("MlpPolicy", id)`` scores success on the state after the action, as the relabelled data does (not
    one step earlier, as ``gymnasium.make``'s registered default), and reports ``is_success`` for SB3's logs."""
    model = _build(name, "cube-single-singletask-task2-v0")
    inner = model.env.envs[0]
    chain = [inner]
    while hasattr(chain[-1], "env"):
        chain.append(chain[-1].env)
    assert any(isinstance(wrapper, IsSuccessWrapper) for wrapper in chain)
    assert inner.unwrapped._success_timing == model.success_timing == "post"
    assert gymnasium.make("cube-single-singletask-task2-v0").unwrapped._success_timing == "pre"  # what SB3 built
    assert inner.unwrapped._reward_task_id == 2 and model.task_name == "cube-single-singletask-task2-v0"
    model.env.reset()
    _, _, _, infos = model.env.step(np.zeros((1, 5), np.float32))
    assert "is_success" in infos[0]


def test_an_id_of_another_registered_env_goes_to_gym_make():
    model = sb3_cfql.IQL("MlpPolicy", "Pendulum-v1", **TINY)
    assert model.env.envs[0].unwrapped.spec.id == "Pendulum-v1"


# ------------------------------------------------------------------------------------ observations
@pytest.mark.parametrize("name", NAMES)
def test_predict_refuses_a_non_finite_observation_naming_the_positions(name, env):
    model = _build(name, env)
    obs = np.zeros(env.observation_space.shape)
    bad = obs.copy()
    bad[3] = np.nan
    with pytest.raises(NonFiniteObservationError, match=r"NaN at \[3\]") as error:
        model.predict(bad)
    assert isinstance(error.value, ValueError) and "check_finite_observations" in str(error.value)
    batch = np.zeros((2, *env.observation_space.shape), np.float32)
    batch[0, 0], batch[1, 5] = -np.inf, np.inf
    with pytest.raises(NonFiniteObservationError, match=r"-inf at \[0, 0\], inf at \[1, 5\]"):
        model.policy.predict(batch, deterministic=True)
    actions, _ = model.predict(obs)  # finite: acts
    assert np.isfinite(actions).all()
    model.policy.check_finite_observations = False  # the documented opt-out
    assert model.predict(bad)[0].shape == env.action_space.shape


# -------------------------------------------------------------------------------------------- data
def _gen(**changes):
    arrays = dict(
        observations=np.zeros((6, 28), np.float32),
        actions=np.zeros((6, 5), np.float32),
        rewards=np.zeros(6, np.float32),
        terminals=np.array([0, 0, 1, 0, 0, 1]),
    )
    arrays.update(changes)
    return arrays


def _with(raw, key, value):
    out = dict(raw)
    out[key] = value
    return out


def _nan_at(array, row):
    array = np.array(array, copy=True)
    array[row, 0] = np.nan
    return array


#: (how the data enters, what is wrong, the message)
ARRAY_CASES = {
    "ogbench-qpos-nan": (
        "ogbench",
        lambda raw: _with(raw, "qpos", _nan_at(raw["qpos"], 3)),
        r"key 'qpos' has NaN or inf values \(first at row 3\)",
    ),
    "ogbench-qvel-nan": (
        "ogbench",
        lambda raw: _with(raw, "qvel", _nan_at(raw["qvel"], 5)),
        r"key 'qvel' has NaN or inf values \(first at row 5\)",
    ),
    "ogbench-qpos-strings": (
        "ogbench",
        lambda raw: _with(raw, "qpos", raw["qpos"].astype(str)),
        r"key 'qpos' holds strings .*expected floating-point",
    ),
    "ogbench-qvel-ints": (
        "ogbench",
        lambda raw: _with(raw, "qvel", raw["qvel"].astype(np.int64)),
        r"key 'qvel' holds dtype int64; expected floating-point",
    ),
    "ogbench-terminals-strings": (
        "ogbench",
        lambda raw: _with(raw, "terminals", raw["terminals"].astype(str)),
        r"key 'terminals' holds strings",
    ),
    "generic-rewards-strings": (
        "dict",
        lambda raw: _gen(rewards=np.array(["1.0"] * 6)),
        r"key 'rewards' holds strings \(dtype <U3, e\.g\. '1\.0'\); expected numbers",
    ),
    "generic-rewards-nan": (
        "dict",
        lambda raw: _gen(rewards=np.array([0, 1, np.nan, 0, 0, 0], np.float32)),
        r"key 'rewards' has NaN or inf values \(first at row 2\)",
    ),
    "generic-masks-strings": ("dict", lambda raw: _gen(masks=np.array(["1"] * 6)), r"key 'masks' holds strings"),
    "generic-terminals-strings": (
        "dict",
        lambda raw: _gen(terminals=np.array(["no"] * 5 + ["yes"])),
        r"key 'terminals' holds strings",
    ),
    "generic-timeouts-objects": (
        "dict",
        lambda raw: _gen(timeouts=np.array([None] * 6)),
        r"key 'timeouts' holds Python objects",
    ),
    "generic-observations-strings": (
        "dict",
        lambda raw: _gen(observations=np.full((6, 28), "x")),
        r"key 'observations' holds strings",
    ),
    "generic-next-observations-inf": (
        "dict",
        lambda raw: _gen(next_observations=np.full((6, 28), np.inf, np.float32)),
        r"key 'next_observations' has NaN or inf values \(first at row 0\)",
    ),
    "generic-actions-strings": ("dict", lambda raw: _gen(actions=np.full((6, 5), "0")), r"key 'actions' holds strings"),
    "generic-file-rewards-strings": (
        "file",
        lambda raw: _gen(rewards=np.array(["a"] * 6)),
        r"generic\.npz: key 'rewards' holds strings",
    ),
    "offline-dataset-rewards-nan": (
        "dataset",
        lambda raw: dict(rewards=np.array([0, np.nan, 0, 0], np.float32)),
        r"key 'rewards' has NaN or inf values \(first at row 1\)",
    ),
    "offline-dataset-actions-outside": (
        "dataset",
        lambda raw: dict(actions=np.full((4, 5), 3.0, np.float32)),
        r"key 'actions' value 3 at row 0, dim 0 lies outside \[-1, 1\]",
    ),
}


@pytest.mark.parametrize("case", list(ARRAY_CASES))
def test_every_array_is_type_and_finiteness_checked_where_it_enters(case, raw, env, tmp_path):
    route, change, match = ARRAY_CASES[case]
    arrays = change(raw)
    if route == "ogbench":
        dataset = _write(tmp_path / "cube-single-play-v0.npz", arrays)
    elif route == "file":
        dataset = _write(tmp_path / "generic.npz", arrays)
    elif route == "dataset":
        fields = dict(
            observations=np.zeros((4, 28), np.float32),
            actions=np.zeros((4, 5), np.float32),
            rewards=np.zeros(4, np.float32),
            masks=np.ones(4, np.float32),
            valids=np.array([1, 1, 1, 0], bool),
        )
        dataset = OfflineDataset(**{**fields, **arrays})
    else:
        dataset = arrays
    with pytest.raises(DatasetError, match=match):
        load_any(dataset, ENV_ID, env.observation_space, env.action_space, want_val=False)


@pytest.mark.parametrize("entry", NAMES + ["load_any", "load_ogbench", "load_ogbench_dataset", "make_single_task_env"])
def test_an_unknown_dataset_name_is_a_dataset_error_naming_the_closest(entry, env, monkeypatch, tmp_path):
    monkeypatch.setattr(
        "ogbench.download_datasets", lambda *a, **k: pytest.fail("an unknown name must not be downloaded")
    )
    monkeypatch.setenv("OGBENCH_DATA_DIR", str(tmp_path))
    typo = "cube-singel-play-singletask-task1-v0"
    with pytest.raises(DatasetError) as error:
        if entry == "load_any":
            load_any(typo, ENV_ID)
        elif entry == "load_ogbench":
            load_ogbench(typo)
        elif entry == "load_ogbench_dataset":
            load_ogbench_dataset(typo)
        elif entry == "make_single_task_env":
            from sb3_cfql.data.ogbench_data import make_single_task_env

            make_single_task_env(typo)
        else:
            _build(entry, env, dataset=typo)
    assert not isinstance(error.value, gymnasium.error.NameNotFound)
    message = str(error.value)
    assert repr(typo) in message and "closest valid dataset names: 'cube-single-play-singletask-task1-v0'" in message


#: (what the user typed, the closest valid id the message must name)
TYPOS = [
    ("cube-singel-singletask-task1-v0", "cube-single-singletask-task1-v0"),
    ("cube-single-singletask-task1-v1", "cube-single-singletask-task1-v0"),
    ("cube-singel-play-singletask-task1-v0", "cube-single-play-singletask-task1-v0"),
    ("Pendulm-v1", "Pendulum-v1"),
]


@pytest.mark.parametrize("entry", ["make_env", "make_vec_env", "make_ogbench_env"] + NAMES)
@pytest.mark.parametrize("typed, closest", TYPOS, ids=[t for t, _ in TYPOS])
def test_an_unknown_env_id_names_the_id_as_typed_and_the_closest(entry, typed, closest):
    with pytest.raises(UnknownEnvError) as error:
        if entry == "make_env":
            sb3_cfql.make_env(typed)
        elif entry == "make_vec_env":
            make_vec_env(typed)
        elif entry == "make_ogbench_env":
            make_ogbench_env(typed)
        else:
            _build(entry, typed)
    assert isinstance(error.value, ValueError) and isinstance(error.value, gymnasium.error.NameNotFound)
    message = str(error.value)
    assert message.startswith(repr(typed)) or f"env {typed!r}" in message
    assert "closest valid" in message and repr(closest) in message.split("closest valid")[1]


@pytest.mark.parametrize("entry", ["make_env", "make_vec_env", "make_ogbench_env"] + NAMES)
def test_make_env_refuses_a_goal_conditioned_dataset_name(entry):
    with pytest.raises(UnknownEnvError, match=r"'cube-single-play-v0' is a dataset name, not an env id") as error:
        if entry == "make_env":
            sb3_cfql.make_env("cube-single-play-v0")
        elif entry == "make_vec_env":
            make_vec_env("cube-single-play-v0")
        elif entry == "make_ogbench_env":
            make_ogbench_env("cube-single-play-v0")
        else:
            _build(entry, "cube-single-play-v0")
    assert "'cube-single-singletask-task1-v0'" in str(error.value)
    assert "'cube-single-play-singletask-task1-v0'" in str(error.value)


# ------------------------------------------------------------------------- fits, at construction
#: confounder -> the message
CONFOUNDER_CASES = {
    "pixel-lefft": r"confounder='pixel-lefft' is invalid: Unknown confounder 'pixel-lefft' \(did you mean 'pixel-left'\?\)",
    "pixel-left": r"confounder='pixel-left' does not fit this env: .*no image observations",
    "hide-dim-40": r"confounder=StateConfounder\(hide=\(40,\).* does not fit this env: confounder 'hide-dim-40': dim 40 out of range for observations of size 28",
}


def _confounder(case):
    return StateConfounder(hide=(40,), name="hide-dim-40") if case == "hide-dim-40" else case


@pytest.fixture
def no_loading(monkeypatch):
    """Construction reads no array: a load during the test fails it."""
    fail = lambda *a, **k: pytest.fail("the data was loaded at construction")  # noqa: E731
    monkeypatch.setattr(resolve, "load_any", fail)
    monkeypatch.setattr(resolve, "make_offline_buffers", fail)
    monkeypatch.setattr(resolve, "load_file", fail)


@pytest.mark.parametrize("case", list(CONFOUNDER_CASES))
@pytest.mark.parametrize("name", NAMES)
def test_a_confounder_that_does_not_fit_fails_at_construction(name, case, env, npz, no_loading):
    with pytest.raises(
        HyperparameterError, match=rf"{sb3_cfql.ALGOS[name].__name__}: " + CONFOUNDER_CASES[case]
    ) as error:
        _build(name, env, dataset=str(npz), confounder=_confounder(case))
    assert isinstance(error.value, DatasetError) == (case != "pixel-lefft")  # one that does not fit the data is both


@pytest.mark.parametrize("name", NAMES)
def test_a_confounder_given_with_an_env_id_is_named_as_the_argument(name):
    with pytest.raises(HyperparameterError, match=r"confounder='pixel-lefft' is invalid.*did you mean 'pixel-left'"):
        _build(name, ENV_ID, confounder="pixel-lefft")


def _data_case(case, tmp_path, raw):
    """``(dataset, val_dataset, message)`` for one way data can fail to fit the cube-single state env."""
    if case == "observations-of-another-env":
        return (
            _write(tmp_path / "cube-single-play-v0.npz", _with(raw, "observations", raw["observations"][:, :27])),
            None,
            r"key 'observations' rows have shape \(27,\); the observation space is Box",
        )
    if case == "actions-of-another-env":
        return (
            _write(tmp_path / "cube-single-play-v0.npz", _with(raw, "actions", raw["actions"][:, :4])),
            None,
            r"key 'actions' rows have shape \(4,\); the action space is Box",
        )
    if case == "pixel-frames-for-states":
        return (
            str(
                make_ogbench_npz(
                    tmp_path / "visual-cube-single-play-v0.npz", n_episodes=1, ep_len=4, pixels=True, val=False
                )
            ),
            None,
            r"key 'observations' rows have shape \(64, 64, 3\)",
        )
    if case == "rows-disagree":
        return (
            _write(tmp_path / "cube-single-play-v0.npz", _with(raw, "terminals", raw["terminals"][:-2])),
            None,
            r"key 'terminals' has 18 rows; expected 20",
        )
    if case == "missing-qpos":
        arrays = {k: v for k, v in raw.items() if k not in ("qpos", "qvel")}
        return _write(tmp_path / "cube-single-play-v0.npz", arrays), None, r"missing key 'rewards'"
    if case == "missing-file":
        return str(tmp_path / "nowhere.npz"), None, r"nowhere\.npz: dataset file not found"
    if case == "hdf5-named-npz":
        path = tmp_path / "data.npz"
        write_h5(tmp_path / "data.h5", raw)
        path.write_bytes((tmp_path / "data.h5").read_bytes())
        return str(path), None, r"data\.npz: expected an \.npz \(zip\) archive"
    if case == "dict-without-rewards":
        return {k: v for k, v in _gen().items() if k != "rewards"}, None, r"<arrays>: missing key 'rewards'"
    if case == "goal-conditioned-name":
        return (
            "cube-single-play-v0",
            None,
            r"'cube-single-play-v0' is goal-conditioned.*'cube-single-play-singletask-task1-v0'",
        )
    if case == "env-id-as-dataset":
        return ENV_ID, None, rf"'{ENV_ID}' is an env id, not a dataset name.*'cube-single-play-singletask-task1-v0'"
    if case == "val-of-another-env":
        val = _write(tmp_path / "other.npz", _with(raw, "observations", raw["observations"][:, :27]))
        return (
            str(make_ogbench_npz(tmp_path / "cube-single-play-v0.npz", n_episodes=1, ep_len=4, val=False)),
            val,
            r"other\.npz: key 'observations' rows have shape \(27,\)",
        )
    if case == "offline-dataset-of-another-env":
        fields = dict(
            observations=np.zeros((4, 27), np.float32),
            actions=np.zeros((4, 5), np.float32),
            rewards=np.zeros(4, np.float32),
            masks=np.ones(4, np.float32),
            valids=np.array([1, 1, 1, 0], bool),
        )
        return OfflineDataset(**fields, source="mine"), None, r"mine: observations rows have shape \(27,\)"
    raise AssertionError(case)


DATA_CASES = [
    "observations-of-another-env",
    "actions-of-another-env",
    "pixel-frames-for-states",
    "rows-disagree",
    "missing-qpos",
    "missing-file",
    "hdf5-named-npz",
    "dict-without-rewards",
    "goal-conditioned-name",
    "env-id-as-dataset",
    "val-of-another-env",
    "offline-dataset-of-another-env",
]


@pytest.mark.parametrize("case", DATA_CASES)
@pytest.mark.parametrize("name", NAMES)
def test_a_dataset_that_does_not_fit_the_env_fails_at_construction(name, case, env, raw, tmp_path, no_loading):
    dataset, val_dataset, match = _data_case(case, tmp_path, raw)
    algo = sb3_cfql.ALGOS[name].__name__
    with pytest.raises(DatasetError, match=rf"{algo} cannot use this dataset for env {ENV_ID} .*" + match):
        _build(name, env, dataset=dataset, val_dataset=val_dataset)


@pytest.mark.parametrize("name", NAMES)
def test_set_dataset_checks_as_the_constructor_and_keeps_the_data(name, env, npz, raw, tmp_path):
    model = _build(name, env, dataset=str(npz))
    other = _write(tmp_path / "other.npz", _with(raw, "actions", raw["actions"][:, :4]))
    with pytest.raises(DatasetError, match=r"cannot use this dataset.*key 'actions' rows have shape \(4,\)"):
        model.set_dataset(other)
    assert model.dataset == str(npz)


@pytest.mark.parametrize("name", NAMES)
def test_a_pixel_confounder_on_frames_left_on_disk_fails_at_construction(name, visual_env, tmp_path, no_loading):
    path = make_ogbench_npz(tmp_path / "visual-cube-single-play-v0.npz", n_episodes=1, ep_len=4, pixels=True, val=False)
    h5 = tmp_path / "visual-cube-single-play-v0.h5"
    write_h5(h5, dict(np.load(path)))
    with pytest.raises(
        DatasetError,
        match=r"confounder 'pixel-left' changes the frames in place, but the frames of an HDF5 file stay on disk",
    ):
        sb3_cfql.ALGOS[name]("CnnPolicy", visual_env, dataset=str(h5), confounder="pixel-left", **TINY)
