"""Checked saves and loads (sb3_cfql.common.save_util) on real SB3 zips and replay buffers."""

import os
import pickle
import subprocess
import sys
import zipfile

import gymnasium as gym
import h5py
import numpy as np
import pytest
from stable_baselines3 import TD3
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.save_util import load_from_pkl, save_to_pkl

from sb3_cfql.common.save_util import (
    MANIFEST_NAME,
    SavedFileError,
    add_manifest,
    atomic_model_zip,
    load_replay_buffer_file,
    read_manifest,
    save_replay_buffer_file,
    verify_model_zip,
)
from sb3_cfql.data.files import atomic_write, file_kind, stale_temp_files

pytestmark = pytest.mark.usefixtures("one_thread")  # see tests/conftest.py


@pytest.fixture(scope="module")
def td3():
    return TD3("MlpPolicy", gym.make("Pendulum-v1"), policy_kwargs=dict(net_arch=[8]), learning_starts=0, seed=0)


def _save(model, path):
    with atomic_model_zip(path, type(model).__name__) as tmp:
        model.save(tmp)
    return path.with_suffix(".zip") if not path.suffix else path


def _rewrite(src, dst, change):
    """Copy a zip member by member; ``change(name, data)`` returns new bytes or None to drop the member."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for name in zin.namelist():
            data = change(name, zin.read(name))
            if data is not None:
                zout.writestr(name, data)
    return dst


def test_saved_zip_has_a_manifest_and_loads_with_sb3(td3, tmp_path):
    path = _save(td3, tmp_path / "td3")
    assert path == tmp_path / "td3.zip" and sorted(os.listdir(tmp_path)) == ["td3.zip"]  # no temp file left
    manifest = verify_model_zip(path, "TD3")
    assert manifest["algorithm"] == "TD3"
    with zipfile.ZipFile(path) as archive:
        assert set(manifest["members"]) == set(archive.namelist()) - {MANIFEST_NAME}
    loaded = TD3.load(path)  # SB3 ignores the extra member
    obs = np.zeros(3, np.float32)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], td3.predict(obs, deterministic=True)[0])
    verify_model_zip(tmp_path / "td3", "TD3")  # found without the suffix, as SB3 does
    with open(path, "rb") as file:
        assert verify_model_zip(file, "TD3") == manifest and file.tell() == 0


def test_zip_without_manifest_still_passes(td3, tmp_path):
    td3.save(tmp_path / "old.zip")
    assert read_manifest(tmp_path / "old.zip") is None
    assert verify_model_zip(tmp_path / "old.zip", "TD3") is None


def test_other_algorithm_is_named(td3, tmp_path):
    path = _save(td3, tmp_path / "td3.zip")
    with pytest.raises(SavedFileError, match=r"td3\.zip: saved by TD3, loading with IQL"):
        verify_model_zip(path, "IQL")


def test_member_changed_after_saving_fails_its_checksum(td3, tmp_path):
    path = _save(td3, tmp_path / "td3.zip")

    def flip(name, data):
        if name != "policy.pth":
            return data
        data = bytearray(data)
        data[len(data) // 2] ^= 0x01  # one bit of a tensor; the rewritten zip has a valid CRC
        return bytes(data)

    bad = _rewrite(path, tmp_path / "bad.zip", flip)
    with pytest.raises(
        SavedFileError, match=r"bad\.zip: member 'policy\.pth' is corrupted: sha256 .* manifest expects"
    ):
        verify_model_zip(bad, "TD3")


def test_flipped_byte_on_disk_names_the_member(td3, tmp_path):
    path = _save(td3, tmp_path / "td3.zip")
    with zipfile.ZipFile(path) as archive:
        info = archive.getinfo("policy.pth")
    data = bytearray(path.read_bytes())
    data[info.header_offset + 30 + len(info.filename) + 200] ^= 0xFF  # inside the member's bytes
    path.write_bytes(bytes(data))
    with pytest.raises(SavedFileError, match=r"member 'policy\.pth' is corrupted"):
        verify_model_zip(path, "TD3")


def test_missing_member_is_reported(td3, tmp_path):
    path = _save(td3, tmp_path / "td3.zip")
    bad = _rewrite(path, tmp_path / "bad.zip", lambda name, data: None if name == "pytorch_variables.pth" else data)
    with pytest.raises(SavedFileError, match=r"\['pytorch_variables\.pth'\] listed in the manifest are missing"):
        verify_model_zip(bad, "TD3")


@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.97])
def test_truncated_zip(td3, tmp_path, fraction):
    path = _save(td3, tmp_path / "td3.zip")
    data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * fraction)])
    with pytest.raises(SavedFileError, match=r"td3\.zip: expected a saved model .*(empty file|not a complete zip)"):
        verify_model_zip(path, "TD3")


def test_files_of_another_kind(tmp_path):
    with h5py.File(tmp_path / "model.zip", "w") as h5:
        h5["x"] = np.zeros(3)
    with pytest.raises(SavedFileError, match=r"model\.zip: expected a saved model \(SB3 zip\), found an HDF5 file"):
        verify_model_zip(tmp_path / "model.zip")
    np.savez(tmp_path / "data.npz", observations=np.zeros((2, 3)))
    with pytest.raises(SavedFileError, match=r"data\.npz: expected a saved model .* found an \.npz dataset"):
        verify_model_zip(tmp_path / "data.npz")
    with pytest.raises(SavedFileError, match="no such file"):
        verify_model_zip(tmp_path / "absent")


_CRASH = """
import os, sys
from sb3_cfql.data.files import atomic_write
with atomic_write(sys.argv[1]) as tmp:
    with open(tmp, "wb") as f:
        f.write(b"half a file")
    os._exit(1)  # killed mid-save: no cleanup runs
"""


def test_crash_mid_save_keeps_the_old_file_and_the_next_save_removes_the_temp(td3, tmp_path):
    path = _save(td3, tmp_path / "td3.zip")
    before = path.read_bytes()
    assert subprocess.run([sys.executable, "-c", _CRASH, str(path)]).returncode == 1
    leftovers = [p for p in tmp_path.iterdir() if p.name != "td3.zip"]
    assert len(leftovers) == 1 and leftovers[0].name.startswith(".td3.zip.tmp-")
    assert path.read_bytes() == before and stale_temp_files(path) == leftovers
    _save(td3, path)
    assert sorted(os.listdir(tmp_path)) == ["td3.zip"]
    verify_model_zip(path, "TD3")


def test_failed_save_leaves_no_temp_and_the_old_file(tmp_path):
    target = tmp_path / "f.bin"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError):
        with atomic_write(target) as tmp:
            tmp.write_bytes(b"new, partial")
            raise RuntimeError("disk full")
    assert target.read_bytes() == b"old" and sorted(os.listdir(tmp_path)) == ["f.bin"]


# --- replay buffers -------------------------------------------------------------------------------------


@pytest.fixture
def buffer():
    env = gym.make("Pendulum-v1")
    buf = ReplayBuffer(50, env.observation_space, env.action_space, device="cpu")
    rng = np.random.default_rng(0)
    for _ in range(20):
        buf.add(
            rng.standard_normal((1, 3)),
            rng.standard_normal((1, 3)),
            rng.uniform(-2, 2, (1, 1)),
            rng.standard_normal(1),
            np.zeros(1),
            [{}],
        )
    return buf


def test_replay_buffer_round_trip_readable_by_sb3(buffer, tmp_path):
    path = save_replay_buffer_file(buffer, tmp_path / "buf")
    assert path == tmp_path / "buf.pkl" and file_kind(path) == "pickle"
    for loaded in (load_replay_buffer_file(tmp_path / "buf"), load_from_pkl(path)):
        np.testing.assert_array_equal(loaded.observations, buffer.observations)
        assert loaded.pos == 20


def test_replay_buffer_saved_by_sb3_loads(buffer, tmp_path):
    save_to_pkl(tmp_path / "sb3.pkl", buffer)
    assert load_replay_buffer_file(tmp_path / "sb3.pkl").pos == 20


def test_replay_buffer_truncated_corrupted_or_not_a_buffer(buffer, tmp_path):
    path = save_replay_buffer_file(buffer, tmp_path / "buf.pkl")
    data = path.read_bytes()
    (tmp_path / "short.pkl").write_bytes(data[: len(data) // 2])
    with pytest.raises(SavedFileError, match=r"short\.pkl: cannot unpickle the replay buffer \(truncated"):
        load_replay_buffer_file(tmp_path / "short.pkl")
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0x01
    (tmp_path / "flip.pkl").write_bytes(bytes(flipped))
    with pytest.raises(SavedFileError, match=r"flip\.pkl: .*sha256 \(corrupted\)"):
        load_replay_buffer_file(tmp_path / "flip.pkl")
    (tmp_path / "dict.pkl").write_bytes(pickle.dumps({"observations": 1}))
    with pytest.raises(SavedFileError, match=r"dict\.pkl: holds a builtins\.dict; expected a replay buffer"):
        load_replay_buffer_file(tmp_path / "dict.pkl")
    np.savez(tmp_path / "data.npz", a=np.zeros(2))
    with pytest.raises(SavedFileError, match=r"data\.npz: expected a saved replay buffer \(pickle\), found a zip"):
        load_replay_buffer_file(tmp_path / "data.npz")


def test_the_package_fql_zip_with_a_manifest_loads_and_names_its_algorithm(cube_env, state_npz, tmp_path):
    from sb3_cfql import CFQL, FQL

    model = FQL("MlpPolicy", cube_env, dataset=str(state_npz), policy_kwargs=dict(net_arch=[8]), batch_size=4, seed=0)
    model.save(tmp_path / "fql")
    if read_manifest(tmp_path / "fql.zip") is None:  # a save() that does not add the manifest itself
        add_manifest(tmp_path / "fql.zip", "FQL")
    assert verify_model_zip(tmp_path / "fql.zip", "FQL")["algorithm"] == "FQL"
    loaded = FQL.load(tmp_path / "fql.zip")
    obs = cube_env.observation_space.sample()
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    with pytest.raises(SavedFileError, match=r"fql\.zip: saved by FQL, loading with CFQL; load it with FQL\.load"):
        verify_model_zip(tmp_path / "fql.zip", CFQL.__name__)
