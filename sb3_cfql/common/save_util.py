"""Safe writes and checked reads of the files the package saves: model zips, replay buffers, dataset files.

- :func:`atomic_write` writes a file through a temporary file in the same folder and renames it over the
  target only once it is complete, so a crash mid-save leaves the previous file intact; the next successful
  save of the same target removes the temporary files that crashed saves left behind.
- Model zips (SB3's format) get a manifest member, ``sb3_cfql_manifest.json``, with the sha256 of every
  other member and the class name of the algorithm that saved it (:func:`atomic_model_zip`,
  :func:`add_manifest`). :func:`verify_model_zip` checks a zip before it is loaded: not a zip, truncated,
  a member whose bytes changed, a member missing, or saved by another algorithm each raise
  :class:`SavedFileError` naming the file, the member and what was expected. Zips saved before the manifest
  existed have none: they pass (only the structure is checked).
- Replay buffers (SB3 pickles them) get a sha256 trailer after the pickle (:func:`save_replay_buffer_file`);
  :func:`load_replay_buffer_file` checks the trailer when present, the pickle and the type of the object.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import pickle
import re
import secrets
import time
import zipfile
import zlib
from pathlib import Path
from typing import IO, Any, Dict, Iterator, List, Optional, Tuple, Type, Union

PathLike = Union[str, os.PathLike]

#: Name of the checksum manifest member inside a model zip.
MANIFEST_NAME = "sb3_cfql_manifest.json"
MANIFEST_FORMAT = "sb3_cfql-manifest"
MANIFEST_VERSION = 1
#: A temporary file older than this is stale even when its process id is alive (e.g. reused ids).
STALE_AFTER_S = 24 * 3600
_TMP_MARK = ".tmp-"
_PICKLE_TRAILER = b"\n#sb3_cfql-sha256:"
_HASH_CHUNK = 1 << 20


class SavedFileError(ValueError):
    """A saved file (model zip, replay buffer, dataset file) is missing, truncated, corrupted, of another
    kind or saved by another algorithm. The message names the file, the member and what was expected."""


# ----------------------------------------------------------------------------------------------------------
# File kinds


_MAGIC = (
    (b"PK\x03\x04", "zip"),
    (b"PK\x05\x06", "zip"),  # an empty zip archive
    (b"\x89HDF\r\n\x1a\n", "hdf5"),
    (b"\x93NUMPY", "npy"),
)


def file_kind(path: PathLike) -> str:
    """What a file holds, from its first bytes: ``"zip"`` (also ``.npz`` and SB3 model zips), ``"hdf5"``,
    ``"npy"``, ``"pickle"``, ``"empty"`` or ``"unknown"``.

    :param path: an existing file
    :return: the kind
    """
    with open(path, "rb") as file:
        head = file.read(8)
    if not head:
        return "empty"
    for magic, kind in _MAGIC:
        if head.startswith(magic):
            return kind
    if head[:1] == b"\x80" and len(head) > 1 and 2 <= head[1] <= 5:  # pickle protocols 2-5
        return "pickle"
    return "unknown"


_KIND_NAMES = {
    "zip": "a zip archive (an .npz dataset or a saved model)",
    "hdf5": "an HDF5 file",
    "npy": "a single numpy .npy array",
    "pickle": "a Python pickle (e.g. a saved replay buffer)",
    "empty": "an empty file",
    "unknown": "not a file kind this package writes",
}


def describe_kind(kind: str) -> str:
    """Human-readable name of a :func:`file_kind` result (for error messages)."""
    return _KIND_NAMES.get(kind, kind)


def expect_kind(path: PathLike, expected: str, what: str, error: Type[Exception] = SavedFileError) -> None:
    """Raise ``error`` unless ``path`` holds ``expected`` (a :func:`file_kind`), naming both kinds.

    :param path: the file
    :param expected: the expected kind
    :param what: what the caller wanted to read (``"a saved model (SB3 zip)"``)
    :param error: the exception class raised
    """
    kind = file_kind(path)
    if kind != expected:
        raise error(f"{path}: expected {what}, found {describe_kind(kind)}")


# ----------------------------------------------------------------------------------------------------------
# Atomic writes


def temp_path_for(target: PathLike) -> Path:
    """A fresh temporary path beside ``target``: ``.NAME.tmp-<pid>-<random>`` (same folder, so the final
    rename is atomic)."""
    target = Path(target)
    return target.with_name(f".{target.name}{_TMP_MARK}{os.getpid()}-{secrets.token_hex(4)}")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True  # exists, owned by someone else
    return True


def stale_temp_files(target: PathLike, keep: Optional[PathLike] = None) -> List[Path]:
    """Temporary files of earlier saves of ``target`` whose writer is gone.

    Matches ``.NAME.tmp-<pid>[-<random>]`` (this module, and the package's earlier ``.NAME.tmp-<pid>``) and
    ``NAME.tmp`` (the earlier dataset writers, and OGBench's own download). A file is stale when its process
    id no longer runs on this machine, or it is older than :data:`STALE_AFTER_S`; ``NAME.tmp`` has no id and is
    stale once this save succeeds.

    :param target: the final file
    :param keep: a temporary file never to list (the one being written now)
    """
    target = Path(target)
    folder = target.parent
    if not folder.is_dir():
        return []
    keep_name = Path(keep).name if keep is not None else None
    pattern = re.compile(re.escape(f".{target.name}{_TMP_MARK}") + r"(\d+)(?:-[0-9a-f]+)?$")
    found = []
    now = time.time()
    for entry in folder.iterdir():
        if entry.name == keep_name:
            continue
        if entry.name == target.name + ".tmp":
            found.append(entry)
            continue
        match = pattern.match(entry.name)
        if match is None:
            continue
        pid = int(match.group(1))
        try:
            old = now - entry.stat().st_mtime > STALE_AFTER_S
        except FileNotFoundError:
            continue
        if old or not _pid_alive(pid) or pid == os.getpid():
            found.append(entry)
    return found


def remove_stale_temp_files(target: PathLike, keep: Optional[PathLike] = None) -> List[Path]:
    """Remove :func:`stale_temp_files` of ``target``; return what was removed."""
    removed = []
    for entry in stale_temp_files(target, keep=keep):
        with contextlib.suppress(FileNotFoundError):
            entry.unlink()
            removed.append(entry)
    return removed


def _fsync(path: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_write(target: PathLike) -> Iterator[Path]:
    """Write ``target`` atomically: yields a temporary path in the same folder to write; when the block
    finishes, the file is flushed to disk and renamed over ``target``, then the temporary files of earlier
    crashed saves of ``target`` are removed. If the block raises, the temporary file is removed and
    ``target`` is left as it was.

    :param target: the final file (its folder is created)
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_path_for(target)
    try:
        yield tmp
        if not tmp.is_file():
            raise FileNotFoundError(f"{tmp}: nothing was written for {target}")
        _fsync(tmp)
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
    remove_stale_temp_files(target)


# ----------------------------------------------------------------------------------------------------------
# Model zips


def model_zip_path(path: PathLike) -> Path:
    """The file SB3 writes for ``path``: ``path`` itself, or ``path + ".zip"`` when it has no suffix."""
    path = Path(path)
    return path if path.suffix else Path(f"{path}.zip")


def existing_path(path: PathLike, suffix: str, what: str) -> Path:
    """The file SB3 reads for ``path``: ``path``, else ``path + "." + suffix`` (as SB3's ``open_path``).

    :param path: the path given by the user
    :param suffix: SB3's default suffix (``"zip"`` for models, ``"pkl"`` for replay buffers)
    :param what: what the file should hold, for the error message
    """
    path = Path(path)
    if path.is_file():
        return path
    with_suffix = Path(f"{path}.{suffix}")
    if with_suffix.is_file():
        return with_suffix
    raise SavedFileError(f"{path}: no such file (nor {with_suffix.name}); expected {what}")


def _sha256_member(archive: zipfile.ZipFile, name: str) -> str:
    digest = hashlib.sha256()
    with archive.open(name) as member:
        for block in iter(lambda: member.read(_HASH_CHUNK), b""):
            digest.update(block)
    return digest.hexdigest()


def add_manifest(path: PathLike, algorithm: str) -> Dict[str, Any]:
    """Append the checksum manifest to a finished SB3 zip (replacing an earlier manifest is not supported:
    call it once, on the freshly written file).

    :param path: the zip written by SB3's ``save``
    :param algorithm: class name of the saving algorithm (``type(model).__name__``)
    :return: the manifest written
    """
    path = Path(path)
    with zipfile.ZipFile(path, "r") as archive:
        names = archive.namelist()
        if MANIFEST_NAME in names:
            raise SavedFileError(f"{path}: already has a {MANIFEST_NAME!r} member")
        members = {
            name: {"sha256": _sha256_member(archive, name), "size": archive.getinfo(name).file_size} for name in names
        }
    from sb3_cfql import __version__

    manifest = {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "algorithm": str(algorithm),
        "sb3_cfql_version": __version__,
        "members": members,
    }
    with zipfile.ZipFile(path, "a", compression=zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(MANIFEST_NAME, json.dumps(manifest, indent=1, sort_keys=True))
    return manifest


@contextlib.contextmanager
def atomic_model_zip(path: PathLike, algorithm: str) -> Iterator[Path]:
    """Save a model zip atomically with a checksum manifest::

        with atomic_model_zip(path, type(self).__name__) as tmp:
            super().save(tmp, exclude=exclude, include=include)  # SB3 writes the zip to tmp

    :param path: where the model goes (``.zip`` is added when it has no suffix, as SB3 does)
    :param algorithm: class name of the saving algorithm
    """
    target = model_zip_path(path)
    with atomic_write(target) as tmp:
        yield tmp
        add_manifest(tmp, algorithm)


def _ends_with_its_end_record(archive: zipfile.ZipFile) -> bool:
    """Whether the zip's end-of-central-directory record is the last thing in the file.

    A truncated SB3 zip can still open: its members are themselves zips (torch's format), and zipfile then
    finds the end record of a member near the cut. The record of a complete archive is 22 bytes plus
    the archive comment from the end.
    """
    fp = archive.fp
    fp.seek(0, os.SEEK_END)
    size = fp.tell()
    offset = size - 22 - len(archive.comment)
    if offset < 0:
        return False
    fp.seek(offset)
    return fp.read(4) == b"PK\x05\x06"


def _open_zip(source: Union[Path, IO[bytes]], name: str) -> zipfile.ZipFile:
    problem = None
    try:
        archive = zipfile.ZipFile(source, "r")
    except zipfile.BadZipFile as error:
        problem = str(error)
    else:
        if _ends_with_its_end_record(archive):
            return archive
        archive.close()
        problem = "its end record is not at the end of the file"
    raise SavedFileError(
        f"{name}: expected a saved model (SB3 zip) but it is not a complete zip archive (truncated or of "
        f"another kind?): {problem}"
    )


def read_manifest(path: Union[PathLike, IO[bytes]]) -> Optional[Dict[str, Any]]:
    """The manifest of a model zip, or ``None`` for zips saved without one."""
    source = path if hasattr(path, "read") else Path(path)
    with _open_zip(source, str(path)) as archive:
        if MANIFEST_NAME not in archive.namelist():
            return None
        return json.loads(archive.read(MANIFEST_NAME))


def verify_model_zip(path: Union[PathLike, IO[bytes]], algorithm: Optional[str] = None) -> Optional[Dict[str, Any]]:
    """Check a saved model before loading it; raise :class:`SavedFileError` on any problem.

    Checks that the file exists (``path`` or ``path.zip``, as SB3), is a complete zip (not truncated, not
    an HDF5/pickle/other file), holds SB3's ``data`` member, that every member reads back with its zip CRC,
    and, when it has a manifest: that every member listed is present with its sha256, and that the saving
    algorithm is ``algorithm``. Zips without a manifest (saved before it existed) pass these last checks.

    :param path: the zip (path, or a binary file object: read from its current position, then rewound)
    :param algorithm: class name of the loading algorithm (``cls.__name__``); ``None`` skips that check
    :return: the manifest, or ``None`` for a zip without one
    """
    if hasattr(path, "read"):
        start = path.tell()
        buffer = io.BytesIO(path.read())
        path.seek(start)
        name, source = getattr(path, "name", "<file object>"), buffer
    else:
        source = existing_path(path, "zip", "a saved model (SB3 zip)")
        name = str(source)
        kind = file_kind(source)
        if kind != "zip":
            raise SavedFileError(f"{name}: expected a saved model (SB3 zip), found {describe_kind(kind)}")
    with _open_zip(source, name) as archive:
        names = archive.namelist()
        if "data" not in names:
            what = "an .npz dataset" if any(n.endswith(".npy") for n in names) else f"members {sorted(names)}"
            raise SavedFileError(f"{name}: expected a saved model (SB3 zip with a 'data' member), found {what}")
        manifest = None
        if MANIFEST_NAME in names:
            try:
                manifest = json.loads(archive.read(MANIFEST_NAME))
            except (zipfile.BadZipFile, ValueError) as error:
                raise SavedFileError(f"{name}: member {MANIFEST_NAME!r} is corrupted: {error}") from error
            if manifest.get("format") != MANIFEST_FORMAT or not isinstance(manifest.get("members"), dict):
                raise SavedFileError(f"{name}: member {MANIFEST_NAME!r} is not a {MANIFEST_FORMAT} manifest")
        expected = manifest["members"] if manifest else {}
        for member in names:
            if member == MANIFEST_NAME:
                continue
            try:
                found = _sha256_member(archive, member)
            except (zipfile.BadZipFile, EOFError, OSError, zlib.error) as error:
                raise SavedFileError(f"{name}: member {member!r} is corrupted or truncated: {error}") from error
            if member in expected and found != expected[member]["sha256"]:
                raise SavedFileError(
                    f"{name}: member {member!r} is corrupted: sha256 {found[:16]}... but the manifest expects "
                    f"{expected[member]['sha256'][:16]}..."
                )
        missing = sorted(set(expected) - set(names))
        if missing:
            raise SavedFileError(f"{name}: members {missing} listed in the manifest are missing (truncated?)")
    if manifest is not None and algorithm is not None and manifest.get("algorithm") != algorithm:
        raise SavedFileError(
            f"{name}: saved by {manifest.get('algorithm')}, loading with {algorithm}; "
            f"load it with {manifest.get('algorithm')}.load(...)"
        )
    return manifest


# ----------------------------------------------------------------------------------------------------------
# Replay buffers


def save_replay_buffer_file(buffer: Any, path: PathLike) -> Path:
    """Pickle a replay buffer atomically, followed by a sha256 trailer of the pickle bytes.

    SB3's ``load_from_pkl`` reads the file unchanged (unpickling stops before the trailer).

    :param buffer: the replay buffer
    :param path: the file (``.pkl`` is added when it has no suffix, as SB3 does)
    :return: the path written
    """
    target = Path(path)
    if not target.suffix:
        target = Path(f"{target}.pkl")
    data = pickle.dumps(buffer, protocol=pickle.HIGHEST_PROTOCOL)
    with atomic_write(target) as tmp:
        with open(tmp, "wb") as file:
            file.write(data)
            file.write(_PICKLE_TRAILER + hashlib.sha256(data).hexdigest().encode() + b"\n")
    return target


def _split_trailer(raw: bytes) -> Tuple[bytes, Optional[str]]:
    at = raw.rfind(_PICKLE_TRAILER)
    if at < 0 or len(raw) - at != len(_PICKLE_TRAILER) + 65:
        return raw, None
    return raw[:at], raw[at + len(_PICKLE_TRAILER) : -1].decode("ascii", "replace")


def load_replay_buffer_file(path: Union[PathLike, IO[bytes]], expected_type: Optional[Type] = None) -> Any:
    """Load a pickled replay buffer with clear errors (truncated, corrupted, not a pickle, not a buffer).

    :param path: the file (``path`` or ``path.pkl``, as SB3) or a binary file object
    :param expected_type: the class the object must be an instance of
        (default: SB3's ``stable_baselines3.common.buffers.ReplayBuffer``)
    :return: the buffer
    """
    if expected_type is None:
        from stable_baselines3.common.buffers import ReplayBuffer

        expected_type = ReplayBuffer
    if hasattr(path, "read"):
        name, raw = getattr(path, "name", "<file object>"), path.read()
    else:
        source = existing_path(path, "pkl", "a saved replay buffer (pickle)")
        name = str(source)
        kind = file_kind(source)
        if kind != "pickle":
            raise SavedFileError(f"{name}: expected a saved replay buffer (pickle), found {describe_kind(kind)}")
        raw = source.read_bytes()
    if not raw:
        raise SavedFileError(f"{name}: expected a saved replay buffer (pickle), found an empty file")
    data, digest = _split_trailer(raw)
    if digest is not None and hashlib.sha256(data).hexdigest() != digest:
        raise SavedFileError(f"{name}: the replay buffer's bytes do not match their sha256 (corrupted)")
    try:
        obj = pickle.loads(data)
    except Exception as error:  # truncated pickles raise EOFError, UnpicklingError, ValueError, ...
        raise SavedFileError(
            f"{name}: cannot unpickle the replay buffer (truncated or corrupted?): {type(error).__name__}: {error}"
        ) from error
    if not isinstance(obj, expected_type):
        raise SavedFileError(
            f"{name}: holds a {type(obj).__module__}.{type(obj).__qualname__}; expected a replay buffer "
            f"({expected_type.__module__}.{expected_type.__qualname__})"
        )
    return obj
