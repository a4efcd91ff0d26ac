"""The file helpers every layer of the package uses: what a file holds, and atomic writes.

- :func:`file_kind` tells from a file's first bytes what it holds (zip, HDF5, npy, pickle, empty, unknown),
  and :func:`describe_kind` names that kind in a message.
- :func:`atomic_write` writes a file through a temporary file in the same folder and renames it over the
  target only once it is complete, so a crash mid-save leaves the previous file intact; the next successful
  save of the same target removes the temporary files that crashed saves left behind
  (:func:`stale_temp_files`).

They live in the bottom layer (``data/``) so that the dataset writers and the model savers of
:mod:`sb3_cfql.common.save_util` share one implementation. See ``docs/datasets.md`` ("Checks at the boundary").
"""

from __future__ import annotations

import contextlib
import os
import re
import secrets
import threading
import time
from pathlib import Path
from typing import Iterator, List, Optional, Union

__all__ = [
    "PathLike",
    "STALE_AFTER_S",
    "atomic_write",
    "bytes_kind",
    "describe_kind",
    "file_kind",
    "remove_stale_temp_files",
    "stale_temp_files",
    "temp_path_for",
]

PathLike = Union[str, os.PathLike]

#: A temporary file older than this is stale even when its process id is alive (e.g. reused ids).
STALE_AFTER_S = 24 * 3600
_TMP_MARK = ".tmp-"
#: Names of the temporary files of the saves now in progress in this process (never removed as stale).
_ACTIVE_TEMPS: set = set()
_ACTIVE_LOCK = threading.Lock()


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
    return bytes_kind(head)


def bytes_kind(head: bytes) -> str:
    """:func:`file_kind` of a file's first bytes (at least 8 of them, when the file has that many)."""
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
    stale once this save succeeds. A file of this process is stale unless a save in progress (another thread's,
    :func:`atomic_write`) is writing it: those are never listed.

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
    with _ACTIVE_LOCK:
        active = set(_ACTIVE_TEMPS)
    for entry in folder.iterdir():
        if entry.name == keep_name or entry.name in active:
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
        if pid == os.getpid():
            found.append(entry)  # not one of this process's saves in progress: left by an earlier process's id
        elif old or not _pid_alive(pid):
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
    ``target`` is left as it was. Saves in progress in other threads keep their temporary files.

    :param target: the final file (its folder is created)
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = temp_path_for(target)
    key = tmp.name  # (unique: the process id and a random token)
    with _ACTIVE_LOCK:
        _ACTIVE_TEMPS.add(key)
    try:
        yield tmp
        if not tmp.is_file():
            raise FileNotFoundError(f"{tmp}: nothing was written for {target}")
        _fsync(tmp)
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        with _ACTIVE_LOCK:
            _ACTIVE_TEMPS.discard(key)
    remove_stale_temp_files(target)
