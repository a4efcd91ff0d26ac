"""Safe writes and checked reads of the files the package saves: model zips, replay buffers, dataset files.

- Every file is written through :func:`sb3_cfql.data.files.atomic_write`: a temporary file in the same folder,
  renamed over the target only once it is complete, so a crash mid-save leaves the previous file intact.
- Model zips (SB3's format) get a manifest member, ``sb3_cfql_manifest.json``, with the sha256 of every
  other member and the class name of the algorithm that saved it (:func:`atomic_model_zip`,
  :func:`add_manifest`). :func:`verify_model_zip` checks a zip before it is loaded: not a zip, truncated,
  a member whose bytes changed, a member missing, or saved by another algorithm each raise
  :class:`SavedFileError` naming the file, the member and what was expected. Zips saved before the manifest
  existed have none: they pass (only the structure is checked).
  A zip without a manifest (saved before it existed, or by Stable-Baselines3 itself) is checked by its
  ``data`` member: the policy class it names tells which algorithm saved it (SB3's SAC, TD3, ...; or one of
  the package's), and its ``.pth`` members must read back as tensors. :func:`check_saved_model` is the one
  check of every read path of a model (``load`` and ``set_parameters``, from a path or a file object).
- Policies saved on their own (``policy.save``, torch's zip format) get the same manifest inside the torch
  archive, with the policy class (:func:`save_policy_file`, :func:`load_policy_file`).
- Replay buffers (SB3 pickles them) get a sha256 trailer after the pickle (:func:`save_replay_buffer_file`);
  :func:`load_replay_buffer_file` checks the trailer when present, the pickle and the type of the object.

See ``docs/datasets.md`` ("Checks at the boundary").
"""

from __future__ import annotations

import base64
import contextlib
import hashlib
import io
import json
import os
import pickle
import pickletools
import re
import zipfile
import zlib
from pathlib import Path
from typing import IO, Any, Dict, Iterable, Iterator, List, Optional, Tuple, Type, Union, cast

from sb3_cfql.common.catalogue import package_algorithms
from sb3_cfql.data.errors import UserInputError
from sb3_cfql.data.files import PathLike, atomic_write, bytes_kind, describe_kind, file_kind
from sb3_cfql.version import __version__

#: Name of the checksum manifest member inside a model zip.
MANIFEST_NAME = "sb3_cfql_manifest.json"
MANIFEST_FORMAT = "sb3_cfql-manifest"
MANIFEST_VERSION = 1
_PICKLE_TRAILER = b"\n#sb3_cfql-sha256:"
_HASH_CHUNK = 1 << 20
#: The name a file object is given in messages when it has no ``name`` of its own.
FILE_OBJECT = "<file object>"


class SavedFileError(UserInputError):
    """A saved file (model zip, replay buffer, dataset file) is missing, truncated, corrupted, of another
    kind or saved by another algorithm. The message names the file, the member and what was expected."""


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


def display_name(source: Any) -> str:
    """How a file appears in messages: its path, or a file object's ``name``, else ``"<file object>"``."""
    if hasattr(source, "read"):
        name = getattr(source, "name", None)
        return str(name) if isinstance(name, (str, os.PathLike)) else FILE_OBJECT
    return str(source)


def _find_manifest(names: List[str]) -> Optional[str]:
    """The manifest member among ``names``: ``sb3_cfql_manifest.json`` (model zips) or ``<folder>/sb3_cfql_manifest.json``
    (inside a torch archive, whose records all live in one folder)."""
    for member in names:
        if member == MANIFEST_NAME or member.endswith("/" + MANIFEST_NAME):
            return member
    return None


def add_manifest(
    path: Union[PathLike, IO[bytes]], algorithm: str, torch_archive: bool = False, **extra: Any
) -> Dict[str, Any]:
    """Append the checksum manifest to a finished zip (replacing an earlier manifest is not supported: call it
    once, on the freshly written file).

    :param path: the zip written by SB3's ``save`` (or by ``torch.save``), as a path or a seekable binary file
        object holding it (appended in place)
    :param algorithm: class name of the saving algorithm (``type(model).__name__``)
    :param torch_archive: the zip is torch's format: the manifest goes into its records' folder (torch refuses a
        record outside it), stored uncompressed
    :param extra: more entries of the manifest (e.g. ``kind="policy"``, ``policy_class=...``)
    :return: the manifest written
    """
    source: Any = path if hasattr(path, "read") else Path(path)
    if hasattr(source, "seek"):
        source.seek(0)
    with zipfile.ZipFile(source, "r") as archive:
        names = archive.namelist()
        if _find_manifest(names) is not None:
            raise SavedFileError(f"{display_name(path)}: already has a {MANIFEST_NAME!r} member")
        members = {
            name: {"sha256": _sha256_member(archive, name), "size": archive.getinfo(name).file_size} for name in names
        }
    manifest = {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "algorithm": str(algorithm),
        "sb3_cfql_version": __version__,
        "members": members,
        **extra,
    }
    member = MANIFEST_NAME
    if torch_archive and names and "/" in names[0]:
        member = f"{names[0].split('/', 1)[0]}/{MANIFEST_NAME}"
    if hasattr(source, "seek"):
        source.seek(0)
    compression = zipfile.ZIP_STORED if torch_archive else zipfile.ZIP_DEFLATED
    with zipfile.ZipFile(source, "a", compression=compression) as archive:
        archive.writestr(member, json.dumps(manifest, indent=1, sort_keys=True))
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
    fp = cast(IO[bytes], archive.fp)  # set while the archive is open
    fp.seek(0, os.SEEK_END)
    size = fp.tell()
    offset = size - 22 - len(archive.comment)
    if offset < 0:
        return False
    fp.seek(offset)
    return fp.read(4) == b"PK\x05\x06"


MODEL_WHAT = "a saved model (SB3 zip)"
POLICY_WHAT = "a saved policy (the torch file written by policy.save)"


def _open_zip(source: Union[Path, IO[bytes]], name: str, what: str = MODEL_WHAT) -> zipfile.ZipFile:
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
        f"{name}: expected {what} but it is not a complete zip archive (truncated or of another kind?): {problem}"
    )


def read_manifest(path: Union[PathLike, IO[bytes]]) -> Optional[Dict[str, Any]]:
    """The manifest of a model zip (or of a policy file), or ``None`` for zips saved without one."""
    source = cast(IO[bytes], path) if hasattr(path, "read") else Path(path)
    with _open_zip(source, display_name(path)) as archive:
        member = _find_manifest(archive.namelist())
        if member is None:
            return None
        return json.loads(archive.read(member))


def _read_source(path: Union[PathLike, IO[bytes]], suffix: str, what: str) -> Tuple[str, Union[Path, IO[bytes]]]:
    """``(name for messages, what to open)``: a path must exist (``path``, else ``path.<suffix>`` as SB3) and
    hold a zip; a file object is read from its current position into memory, then rewound to it."""
    if hasattr(path, "read"):
        fileobj = cast(IO[bytes], path)
        start = fileobj.tell() if hasattr(fileobj, "tell") else None
        raw = fileobj.read()
        if start is not None:
            fileobj.seek(start)
        name = display_name(path)
        if not isinstance(raw, bytes):
            raise SavedFileError(f"{name}: expected {what} from a binary file object, got {type(raw).__name__}")
        kind = bytes_kind(raw[:8])
        if kind != "zip":
            raise SavedFileError(f"{name}: expected {what}, found {describe_kind(kind)}")
        return name, io.BytesIO(raw)
    source = existing_path(path, suffix, what)
    kind = file_kind(source)
    if kind != "zip":
        raise SavedFileError(f"{source}: expected {what}, found {describe_kind(kind)}")
    return str(source), source


def _first_line(error: BaseException) -> str:
    """The first line of an error's message, without torch's advice on ``weights_only`` (which is no remedy for a
    damaged file)."""
    lines = [line.strip() for line in str(error).splitlines() if line.strip()]
    kept = [line for line in lines if "weights_only" not in line and "weights only" not in line.lower()]
    return f"{type(error).__name__}: {kept[0]}" if kept else type(error).__name__


def _check_members(
    archive: zipfile.ZipFile, name: str, manifest_member: Optional[str], expected: Dict[str, Any]
) -> None:
    """Every member reads back with its zip CRC and, when the manifest lists it, with its sha256; none is missing."""
    names = archive.namelist()
    for member in names:
        if member == manifest_member:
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


def _parse_manifest(archive: zipfile.ZipFile, name: str, member: Optional[str]) -> Optional[Dict[str, Any]]:
    if member is None:
        return None
    try:
        manifest = json.loads(archive.read(member))
    except (zipfile.BadZipFile, EOFError, OSError, zlib.error, ValueError) as error:
        raise SavedFileError(f"{name}: member {member!r} is corrupted: {error}") from error
    if (
        not isinstance(manifest, dict)
        or manifest.get("format") != MANIFEST_FORMAT
        or not isinstance(manifest.get("members"), dict)
    ):
        raise SavedFileError(f"{name}: member {member!r} is not a {MANIFEST_FORMAT} manifest")
    return manifest


# ---- who saved a zip without a manifest: the policy class named in its ``data`` member

_STRING_OPS = {"SHORT_BINUNICODE", "BINUNICODE", "BINUNICODE8", "UNICODE", "SHORT_BINSTRING", "BINSTRING", "STRING"}


def _pickled_global(serialized: str) -> Optional[Tuple[str, str]]:
    """``(module, name)`` of the first global a base64 pickle refers to, read without unpickling anything."""
    try:
        raw = base64.b64decode(serialized.encode())
        strings: List[str] = []
        for op, arg, _ in pickletools.genops(raw):
            if op.name in ("GLOBAL", "INST"):
                module, _, qualname = str(arg).partition(" ")
                return module, qualname
            if op.name == "STACK_GLOBAL":
                return (strings[-2], strings[-1]) if len(strings) >= 2 else None
            if op.name in _STRING_OPS:
                strings.append(arg.decode("utf-8", "replace") if isinstance(arg, bytes) else str(arg))
    except Exception:
        return None
    return None


def saved_policy_class(data: Dict[str, Any]) -> Optional[str]:
    """The qualified name (``module.QualName``) of the policy class an SB3 zip's ``data`` member names, when the
    class was pickled by reference (a class defined in ``__main__`` travels by value: ``None``)."""
    entry = data.get("policy_class") if isinstance(data, dict) else None
    if not isinstance(entry, dict) or not isinstance(entry.get(":serialized:"), str):
        return None
    found = _pickled_global(entry[":serialized:"])
    if found is None or found[0].startswith(("cloudpickle", "copyreg", "builtins")):
        return None
    return f"{found[0]}.{found[1]}"


def qualified_name(cls: type) -> str:
    """``module.QualName`` of a class."""
    return f"{cls.__module__}.{cls.__qualname__}"


#: Stable-Baselines3 modules of policy classes that several of its algorithms use.
_SB3_SHARED_POLICIES = {
    "stable_baselines3.common.policies": ("PPO", "A2C"),
    "stable_baselines3.td3.policies": ("TD3", "DDPG"),
}
#: SB3-Contrib folder -> algorithm class name, where they differ beyond case.
_CONTRIB_NAMES = {"ppo_recurrent": "RecurrentPPO", "ppo_mask": "MaskablePPO", "qrdqn": "QRDQN", "crossq": "CrossQ"}


def _package_policy_owners() -> Dict[str, List[str]]:
    """Qualified policy class name -> the package's algorithms (class names) that accept it."""
    owners: Dict[str, List[str]] = {}
    for algo in package_algorithms():
        for policy in getattr(algo, "policy_aliases", {}).values():
            owners.setdefault(qualified_name(policy), []).append(algo.__name__)
    return owners


def saving_algorithms(policy_class: str) -> Optional[Tuple[str, Tuple[str, ...]]]:
    """``(library, algorithm class names)`` that save models with this policy class: ``("Stable-Baselines3",
    ("SAC",))``, ``("sb3_cfql", ("CFQL", "FQL"))``; ``None`` for a class of no known library.

    :param policy_class: qualified class name (:func:`saved_policy_class`)
    """
    module = policy_class.rpartition(".")[0]
    parts = module.split(".")
    if parts[0] == "stable_baselines3":
        if module in _SB3_SHARED_POLICIES:
            return "Stable-Baselines3", _SB3_SHARED_POLICIES[module]
        return ("Stable-Baselines3", (parts[1].upper(),)) if len(parts) > 1 else None
    if parts[0] == "sb3_contrib":
        return ("SB3-Contrib", (_CONTRIB_NAMES.get(parts[1], parts[1].upper()),)) if len(parts) > 1 else None
    if parts[0] == "sb3_cfql":
        owners = _package_policy_owners().get(policy_class)
        return ("sb3_cfql", tuple(owners)) if owners else None
    return None


def _describe_saver(library: str, algorithms: Tuple[str, ...]) -> Tuple[str, str]:
    """``(who saved it, how to load it)`` for messages."""
    names = " or ".join(algorithms)
    if library == "sb3_cfql":
        return names, " or ".join(f"{algorithm}.load(...)" for algorithm in algorithms)
    module = "stable_baselines3" if library == "Stable-Baselines3" else "sb3_contrib"
    return f"{library}'s {names}", " or ".join(f"{module}.{algorithm}.load(...)" for algorithm in algorithms)


def _accepted_policy_names(algorithm: Optional[str], accepted_policies: Optional[Iterable[type]]) -> Optional[set]:
    if accepted_policies is not None:
        return {qualified_name(policy) for policy in accepted_policies}
    if algorithm is None:
        return None
    for algo in package_algorithms():
        if algo.__name__ == algorithm:
            return {qualified_name(policy) for policy in getattr(algo, "policy_aliases", {}).values()}
    return None


def _check_policy_class(name: str, data: Dict[str, Any], algorithm: Optional[str], accepted: Optional[set]) -> None:
    """A zip without a manifest: refuse it when its ``data`` member names a policy class of another algorithm."""
    if accepted is None:
        return
    policy_class = saved_policy_class(data)
    if policy_class is None or policy_class in accepted:
        return
    savers = saving_algorithms(policy_class)
    if savers is None or (algorithm is not None and algorithm in savers[1]):
        return
    who, how = _describe_saver(*savers)
    raise SavedFileError(
        f"{name}: saved by {who} (member 'data' names the policy class {policy_class}), loading with "
        f"{algorithm or 'another algorithm'}; load it with {how}"
    )


def _check_torch_members(archive: zipfile.ZipFile, name: str) -> None:
    """A zip without a manifest: every ``.pth`` member (torch's own zip) must pass the CRC-32 of each of its records
    (torch does not check them) and read back as tensors (what SB3's ``load`` does next, so that a damaged member
    is named here, not by torch's loader)."""
    import torch as th

    for member in archive.namelist():
        if not member.endswith(".pth"):
            continue
        raw = archive.read(member)
        if bytes_kind(raw[:8]) == "zip":
            try:
                with zipfile.ZipFile(io.BytesIO(raw)) as inner:
                    for record in inner.namelist():
                        inner.read(record)
            except (zipfile.BadZipFile, EOFError, OSError, zlib.error) as error:
                raise SavedFileError(f"{name}: member {member!r} is corrupted: {error}") from error
        try:
            th.load(io.BytesIO(raw), map_location="cpu", weights_only=True)
        except Exception as error:
            raise SavedFileError(
                f"{name}: member {member!r} is corrupted: it does not read back as saved tensors ({_first_line(error)})"
            ) from error


def _naming_saver(error: SavedFileError, saver: Optional[Tuple[str, str]], what: str) -> SavedFileError:
    """``error`` with the algorithm that saved the file added, when it is known."""
    return SavedFileError(f"{error} ({what} saved by {saver[0]})") if saver else error


def verify_model_zip(
    path: Union[PathLike, IO[bytes]],
    algorithm: Optional[str] = None,
    accepted_policies: Optional[Iterable[type]] = None,
    check_policy_class: bool = True,
) -> Optional[Dict[str, Any]]:
    """Check a saved model before loading it; raise :class:`SavedFileError` on any problem.

    Checks that the file exists (``path`` or ``path.zip``, as SB3), is a complete zip (not truncated, not
    an HDF5/pickle/other file), holds SB3's ``data`` member as JSON, that every member reads back with its zip
    CRC, and, when it has a manifest: that every member listed is present with its sha256, and that the saving
    algorithm is ``algorithm``. A zip without a manifest (saved before it existed, or by Stable-Baselines3) is
    refused when its ``data`` member names the policy class of another algorithm (SB3's SAC, TD3, ... or
    another of the package's), and when one of its ``.pth`` members does not read back as tensors.

    :param path: the zip (path, or a binary file object: read from its current position, then rewound)
    :param algorithm: class name of the loading algorithm (``cls.__name__``); ``None`` skips that check
    :param accepted_policies: the policy classes the loading algorithm accepts (default: those of the package's
        algorithm named ``algorithm``; none known, no check)
    :param check_policy_class: check the policy class of a zip without a manifest (``False`` when
        ``custom_objects`` replaces it)
    :return: the manifest, or ``None`` for a zip without one
    """
    name, source = _read_source(path, "zip", MODEL_WHAT)
    with _open_zip(source, name) as archive:
        names = archive.namelist()
        if "data" not in names:
            if _find_manifest(names) is not None or any(n.endswith("/data.pkl") for n in names):
                what = "a policy saved on its own (policy.save): load it with the policy class's load(...)"
            elif any(n.endswith(".npy") for n in names):
                what = "an .npz dataset"
            else:
                what = f"members {sorted(names)}"
            raise SavedFileError(f"{name}: expected a saved model (SB3 zip with a 'data' member), found {what}")
        manifest_member = MANIFEST_NAME if MANIFEST_NAME in names else None
        manifest = _parse_manifest(archive, name, manifest_member)
        saver = _model_zip_saver(archive)
        try:
            _check_members(archive, name, manifest_member, manifest["members"] if manifest else {})
            try:
                data = json.loads(archive.read("data").decode("utf-8"))
            except (UnicodeDecodeError, ValueError) as error:
                raise SavedFileError(f"{name}: member 'data' is corrupted: it is not SB3's JSON ({error})") from error
            if manifest is None:
                _check_torch_members(archive, name)
        except SavedFileError as error:
            raise _naming_saver(error, saver, "a model") from error
        if manifest is None and check_policy_class:
            _check_policy_class(name, data, algorithm, _accepted_policy_names(algorithm, accepted_policies))
    if manifest is not None and algorithm is not None and manifest.get("algorithm") != algorithm:
        raise SavedFileError(
            f"{name}: saved by {manifest.get('algorithm')}, loading with {algorithm}; "
            f"load it with {manifest.get('algorithm')}.load(...) (member {MANIFEST_NAME!r} names the algorithm that saved it)"
        )
    return manifest


def check_saved_model(
    path: Union[PathLike, IO[bytes]], cls: type, custom_objects: Optional[Dict[str, Any]] = None
) -> Union[Path, IO[bytes]]:
    """The one check of every read path of a saved model (``load`` and ``set_parameters``, from a path or a file
    object): :func:`verify_model_zip` for the loading algorithm ``cls``.

    :param path: the path given by the user, or a binary file object (left at its position)
    :param cls: the loading algorithm's class
    :param custom_objects: ``load``'s argument (a ``policy_class`` given there is not checked)
    :return: the file to read: ``path`` or ``path.zip`` as SB3 finds it; a file object unchanged
    """
    source: Union[Path, IO[bytes]] = (
        cast(IO[bytes], path) if hasattr(path, "read") else existing_path(path, "zip", MODEL_WHAT)
    )
    verify_model_zip(
        source,
        cls.__name__,
        accepted_policies=tuple(getattr(cls, "policy_aliases", {}).values()) or None,
        check_policy_class=not (custom_objects and "policy_class" in custom_objects),
    )
    return source


# ----------------------------------------------------------------------------------------------------------
# Policies saved on their own


def save_policy_file(policy: Any, path: Union[PathLike, IO[bytes]]) -> None:
    """``policy.save``: SB3's content (``{"state_dict", "data"}`` with the constructor arguments) in torch's format,
    with the manifest inside the torch archive (``kind: "policy"``, the policy class and its algorithm), written
    atomically to a path, or to a binary file object.

    :param policy: the policy (an :class:`~sb3_cfql.common.policies.OfflinePolicy`)
    :param path: the file (no suffix added, as SB3), or a writable binary file object
    """
    import torch as th

    buffer = io.BytesIO()
    th.save({"state_dict": policy.state_dict(), "data": policy._get_constructor_parameters()}, buffer)
    algorithm = getattr(policy, "algorithm_name", None) or type(policy).__name__
    add_manifest(buffer, algorithm, torch_archive=True, kind="policy", policy_class=qualified_name(type(policy)))
    if hasattr(path, "write"):
        path.write(buffer.getvalue())
        return
    with atomic_write(path) as tmp:
        tmp.write_bytes(buffer.getvalue())


def _model_zip_saver(archive: zipfile.ZipFile) -> Optional[Tuple[str, str]]:
    """``(who saved a model zip, how to load it)`` for a message: its manifest's algorithm, else the owner of its
    policy class; ``None`` when unknown."""
    names = archive.namelist()
    with contextlib.suppress(Exception):
        if MANIFEST_NAME in names:
            algorithm = str(json.loads(archive.read(MANIFEST_NAME))["algorithm"])
            return algorithm, f"{algorithm}.load(...)"
        policy_class = saved_policy_class(json.loads(archive.read("data")))
        savers = saving_algorithms(policy_class) if policy_class else None
        if savers is not None:
            return _describe_saver(*savers)
    return None


def load_policy_file(cls: type, path: Union[PathLike, IO[bytes]], device: Any = "auto") -> Any:
    """``Policy.load`` with the checks of a saved model: the file exists and is a complete zip in torch's format
    (not a model zip: that one names its algorithm), every member reads back with its CRC and its sha256, and the
    manifest's policy class is ``cls`` (or a policy of the same algorithm); then the saved constructor arguments
    and state dict must fit ``cls``. Policy files without a manifest (saved before it existed) are checked by
    their structure only. Every problem is a :class:`SavedFileError` naming the file and the member.

    :param cls: the loading policy class
    :param path: the file, or a binary file object (read from its position)
    :param device: where the policy goes
    :return: the policy
    """
    import torch as th
    from stable_baselines3.common.utils import get_device

    if hasattr(path, "read"):
        name, raw = display_name(path), path.read()
    else:
        source = Path(path)
        if not source.is_file():
            raise SavedFileError(f"{source}: no such file; expected {POLICY_WHAT}")
        name, raw = str(source), source.read_bytes()
    kind = bytes_kind(raw[:8])
    record = "data.pkl"
    manifest = None
    if kind == "zip":
        with _open_zip(io.BytesIO(raw), name, POLICY_WHAT) as archive:
            names = archive.namelist()
            if "data" in names:
                saver = _model_zip_saver(archive)
                by = f" saved by {saver[0]}" if saver else ""
                how = saver[1] if saver else "its algorithm's load(...)"
                raise SavedFileError(
                    f"{name}: expected {POLICY_WHAT}, found a saved model (SB3 zip){by}: load the model with {how} "
                    "and use its .policy"
                )
            manifest_member = _find_manifest(names)
            manifest = _parse_manifest(archive, name, manifest_member)
            if manifest is not None:
                saver = (f"{manifest.get('algorithm')} ({manifest.get('policy_class')})", "")
            try:
                _check_members(archive, name, manifest_member, manifest["members"] if manifest else {})
            except SavedFileError as error:
                raise _naming_saver(error, saver if manifest is not None else None, "a policy") from error
            record = next((n for n in names if n.endswith("/data.pkl")), "")
            if not record:
                what = (
                    "an .npz dataset"
                    if any(n.endswith(".npy") for n in names)
                    else f"a zip of members {sorted(names)[:8]}"
                )
                raise SavedFileError(f"{name}: expected {POLICY_WHAT}, found {what}")
        if manifest is not None:
            if manifest.get("kind") != "policy":
                raise SavedFileError(f"{name}: member {manifest_member!r} does not describe a saved policy")
            saved_class = str(manifest.get("policy_class"))
            own_algorithm = getattr(cls, "algorithm_name", None)
            if saved_class != qualified_name(cls) and manifest.get("algorithm") != own_algorithm:
                raise SavedFileError(
                    f"{name}: a policy of {manifest.get('algorithm')} ({saved_class}), loading with {qualified_name(cls)}; "
                    f"load it with {saved_class.rpartition('.')[2]}.load(...) (member {manifest_member!r} names the "
                    "policy class that saved it)"
                )
    elif kind != "pickle":  # (torch's format before 1.6 is a plain pickle: no member to check)
        raise SavedFileError(f"{name}: expected {POLICY_WHAT}, found {describe_kind(kind)}")
    device = get_device(device)
    what = f"member {record!r}" if kind == "zip" else describe_kind(kind)
    try:
        # (the constructor arguments hold spaces and classes: not loadable with weights_only=True, as in SB3)
        saved = th.load(io.BytesIO(raw), map_location=device, weights_only=False)
    except Exception as error:
        raise SavedFileError(
            f"{name}: expected {POLICY_WHAT}, but its {what} cannot be read back ({_first_line(error)})"
        ) from error
    if not isinstance(saved, dict) or not {"state_dict", "data"} <= set(saved):
        found = f"keys {sorted(map(str, saved))}" if isinstance(saved, dict) else f"a {type(saved).__name__}"
        raise SavedFileError(
            f"{name}: expected {POLICY_WHAT}, but its {what} holds {found}, not a dict with 'state_dict' and 'data'"
        )
    try:
        policy = cls(**saved["data"])
    except TypeError as error:
        raise SavedFileError(
            f"{name}: member {record!r} holds constructor arguments {cls.__qualname__} does not take (saved by another "
            f"policy class?): {error}"
        ) from error
    try:
        policy.load_state_dict(saved["state_dict"])
    except RuntimeError as error:
        raise SavedFileError(
            f"{name}: the saved state_dict does not fit {cls.__qualname__} (saved by another policy class?): "
            f"{_first_line(error)}"
        ) from error
    policy.to(device)
    return policy


# ----------------------------------------------------------------------------------------------------------
# Replay buffers


_TRAILER_RE = re.compile(rb"\n#sb3_cfql-sha256:([0-9a-f]{64})(?: ([A-Za-z_][A-Za-z0-9_.]{0,127}))?\n\Z")


def replay_buffer_bytes(buffer: Any, algorithm: Optional[str] = None) -> bytes:
    """The pickle of a replay buffer followed by its sha256 trailer (and the saving algorithm's class name).

    :param buffer: the replay buffer
    :param algorithm: class name of the saving algorithm (named when a load refuses the buffer)
    """
    data = pickle.dumps(buffer, protocol=pickle.HIGHEST_PROTOCOL)
    mark = f" {algorithm}" if algorithm and re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.]{0,127}", algorithm) else ""
    return data + _PICKLE_TRAILER + hashlib.sha256(data).hexdigest().encode() + mark.encode() + b"\n"


def save_replay_buffer_file(
    buffer: Any, path: Union[PathLike, IO[bytes]], algorithm: Optional[str] = None
) -> Union[Path, IO[bytes]]:
    """Pickle a replay buffer atomically, followed by a sha256 trailer of the pickle bytes.

    SB3's ``load_from_pkl`` reads the file unchanged (unpickling stops before the trailer).

    :param buffer: the replay buffer
    :param path: the file (``.pkl`` is added when it has no suffix, as SB3 does), or a writable binary file object
    :param algorithm: class name of the saving algorithm (recorded in the trailer)
    :return: the path written (the file object itself)
    """
    raw = replay_buffer_bytes(buffer, algorithm)
    if hasattr(path, "write"):
        fileobj = cast(IO[bytes], path)
        fileobj.write(raw)
        return fileobj
    target = Path(path)
    if not target.suffix:
        target = Path(f"{target}.pkl")
    with atomic_write(target) as tmp:
        with open(tmp, "wb") as file:
            file.write(raw)
    return target


def _split_trailer(raw: bytes) -> Tuple[bytes, Optional[str], Optional[str]]:
    at = raw.rfind(_PICKLE_TRAILER)
    if at < 0:
        return raw, None, None
    match = _TRAILER_RE.match(raw, at)
    if match is None:
        return raw, None, None
    algorithm = match.group(2).decode() if match.group(2) else None
    return raw[:at], match.group(1).decode(), algorithm


def read_replay_buffer_file(
    path: Union[PathLike, IO[bytes]], expected_type: Optional[Type] = None
) -> Tuple[Any, str, Optional[str]]:
    """:func:`load_replay_buffer_file`, also returning the file's name for messages and the saving algorithm's class
    name (``None`` when the file does not record it).

    :return: ``(buffer, name, algorithm)``
    """
    if expected_type is None:
        from stable_baselines3.common.buffers import ReplayBuffer

        expected_type = ReplayBuffer
    what = "a saved replay buffer (pickle)"
    if hasattr(path, "read"):
        name, raw = display_name(path), path.read()
        if not isinstance(raw, bytes):
            raise SavedFileError(f"{name}: expected {what} from a binary file object, got {type(raw).__name__}")
        kind = bytes_kind(raw[:8])
        if kind not in ("pickle", "empty"):
            raise SavedFileError(f"{name}: expected {what}, found {describe_kind(kind)}")
    else:
        source = existing_path(path, "pkl", what)
        name = str(source)
        kind = file_kind(source)
        if kind != "pickle":
            raise SavedFileError(f"{name}: expected {what}, found {describe_kind(kind)}")
        raw = source.read_bytes()
    if not raw:
        raise SavedFileError(f"{name}: expected {what}, found an empty file")
    data, digest, algorithm = _split_trailer(raw)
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
    return obj, name, algorithm


def load_replay_buffer_file(path: Union[PathLike, IO[bytes]], expected_type: Optional[Type] = None) -> Any:
    """Load a pickled replay buffer with clear errors (truncated, corrupted, not a pickle, not a buffer).

    :param path: the file (``path`` or ``path.pkl``, as SB3) or a binary file object
    :param expected_type: the class the object must be an instance of
        (default: SB3's ``stable_baselines3.common.buffers.ReplayBuffer``)
    :return: the buffer
    """
    return read_replay_buffer_file(path, expected_type)[0]
