"""The checks every dataset format shares: files in and out, arrays, actions.

Every loader in ``sb3_cfql.data`` reads and writes through these functions, so the same data gets the
same treatment whatever its format, and every failure raises :class:`~sb3_cfql.data.dataset.DatasetError`
naming the file, the key, the value and what was expected:

- files: :func:`check_file` (exists, and is the kind its suffix says: zip for ``.npz``, HDF5 for
  ``.h5``/``.hdf5``), :func:`open_npz` / :func:`read_npz_arrays` (truncated, corrupted members: the zip
  CRC of every member is checked), :func:`open_h5`, :func:`verify_h5_checksums` (the sha256 that
  :func:`write_h5` records for each array), :func:`val_path` (``NAME-val.EXT``);
- writes: :func:`write_h5` and :func:`write_npz` write through a temporary file and rename it
  (``sb3_cfql.data.files.atomic_write``), so a crash leaves no partial file and the next
  save removes the crashed one's temporary file;
- arrays: :func:`check_finite` (NaN/inf, chunk by chunk so lazy arrays are never read whole);
- actions: :func:`policy_actions` maps the data's actions from the env's Box bounds to [-1, 1] and clips
  them to ``±ACTION_CLIP``; actions outside the bounds are rejected, never silently clipped;
- layouts: :func:`is_ogbench_layout` tells OGBench arrays (relabelled rewards) from generic ones.
"""

from __future__ import annotations

import hashlib
import os
import zipfile
import zlib
from pathlib import Path
from typing import Any, Dict, Iterable, Mapping, Optional, Tuple, Union, cast

import numpy as np
from gymnasium import spaces

from sb3_cfql.data.dataset import DatasetError
from sb3_cfql.data.files import atomic_write, describe_kind, file_kind

PathLike = Union[str, os.PathLike]

#: Dataset actions are clipped to this magnitude after rescaling (the flow policies' targets must lie
#: inside [-1, 1], and ``atanh`` of a squashed policy stays finite).
ACTION_CLIP = 1.0 - 1e-5
#: Tolerance for actions lying outside the action space's bounds.
BOUNDS_TOLERANCE = 1e-6
#: Rows read at once when checking arrays for NaN/inf (bounds the temporary memory).
CHECK_ROWS = 65536
#: Bytes targeted per HDF5 chunk when ``chunk_rows`` is not given. Random single-row reads of a
#: compressed file decompress a whole chunk, so chunks are kept small (see docs/datasets.md).
DEFAULT_CHUNK_BYTES = 64 * 1024
COMPRESSIONS = (None, "gzip", "lzf")
#: File attribute marking HDF5 files written by this package.
FORMAT_ATTR = "sb3_cfql_format"
#: Dataset attribute holding the sha256 of an array's C-ordered bytes.
CHECKSUM_ATTR = "sha256"
#: The container kind (see ``sb3_cfql.data.files.file_kind``) each dataset suffix stands for.
SUFFIX_KINDS = {".npz": "zip", ".h5": "hdf5", ".hdf5": "hdf5"}
_SUFFIX_WHAT = {"zip": "an .npz (zip) archive", "hdf5": "an HDF5 file"}


# ----------------------------------------------------------------------------------------------------------
# Files


def dataset_suffix(path: PathLike) -> str:
    """The lower-case suffix of a dataset file (``""`` when it has none)."""
    return Path(path).suffix.lower()


def val_path(path: PathLike) -> Path:
    """OGBench's validation file beside a train file: ``NAME.EXT`` -> ``NAME-val.EXT`` (``NAME-val`` without a suffix)."""
    path = Path(path)
    if path.suffix:
        return path.with_name(path.stem + "-val" + path.suffix)
    return path.with_name(path.name + "-val")


def check_file(path: PathLike, what: str = "a dataset file") -> Path:
    """Check that a dataset file exists and holds what its suffix says (zip for ``.npz``, HDF5 for ``.h5``).

    :param path: the file
    :param what: what the caller reads, for the error message
    :return: the path, expanded
    """
    path = Path(os.path.expanduser(str(path)))
    if not path.is_file():
        raise DatasetError(f"{path}: no such file (expected {what})")
    expected = SUFFIX_KINDS.get(dataset_suffix(path))
    if expected is not None:
        kind = file_kind(path)
        if kind != expected:
            raise DatasetError(
                f"{path}: expected {_SUFFIX_WHAT[expected]} (suffix {path.suffix!r}), found {describe_kind(kind)}"
                + (" (truncated to nothing?)" if kind == "empty" else "")
            )
    return path


def _npz_error(path: Path, error: BaseException, member: Optional[str] = None) -> DatasetError:
    where = f"member {member!r}" if member else "the archive"
    return DatasetError(f"{path}: cannot read {where} as .npz data (truncated or corrupted?): {error}")


#: Errors numpy and zipfile raise on truncated or corrupted archives.
NPZ_READ_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError)


def open_npz(path: PathLike) -> Any:
    """Open an ``.npz`` archive (lazily: arrays are read on access) after :func:`check_file`.

    A truncated archive (its end record missing) raises here; corrupted member bytes raise on access
    (use :func:`read_npz_member`).

    :param path: the file
    :return: numpy's ``NpzFile`` (close it)
    """
    path = check_file(path, "an .npz dataset")
    try:
        npz = np.load(path, allow_pickle=False)
    except NPZ_READ_ERRORS as error:
        raise _npz_error(path, error) from error
    if not hasattr(npz, "files"):  # a single .npy array saved as .npz
        raise DatasetError(f"{path}: holds a single array, not an .npz archive of named arrays")
    return npz


def read_npz_member(npz: Any, key: str, path: PathLike) -> np.ndarray:
    """One array of an open ``.npz``, with the zip CRC checked; errors name the file and the member."""
    try:
        return npz[key]
    except NPZ_READ_ERRORS as error:
        raise _npz_error(Path(path), error, f"{key}.npy") from error


def read_npz_arrays(path: PathLike) -> Dict[str, np.ndarray]:
    """All arrays of an ``.npz`` file (each member's CRC checked), with clear errors."""
    npz = open_npz(path)
    with npz:
        return {key: read_npz_member(npz, key, path) for key in npz.files}


def npz_keys(path: PathLike) -> Tuple[str, ...]:
    """Array names of an ``.npz`` file, read from the zip directory only (no array is loaded)."""
    path = check_file(path, "an .npz dataset")
    try:
        with zipfile.ZipFile(path) as archive:
            return tuple(name[: -len(".npy")] for name in archive.namelist() if name.endswith(".npy"))
    except zipfile.BadZipFile as error:
        raise _npz_error(path, error) from error


#: ``(shape, dtype)`` of each array of a file, read from its headers (see :func:`array_headers`).
Headers = Dict[str, Tuple[Tuple[int, ...], np.dtype]]


def _npy_header(fp: Any) -> Tuple[Tuple[int, ...], np.dtype]:
    version = np.lib.format.read_magic(fp)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(fp)
    else:  # 2.0 and 3.0 (3.0 differs by utf-8 field names only)
        shape, _, dtype = np.lib.format.read_array_header_2_0(fp)
    return tuple(shape), np.dtype(dtype)


def npz_headers(path: PathLike) -> Headers:
    """Shape and dtype of every array of an ``.npz`` file, read from each member's ``.npy`` header only (a
    compressed member is inflated no further than its header: no array is loaded)."""
    path = check_file(path, "an .npz dataset")
    headers: Headers = {}
    try:
        with zipfile.ZipFile(path) as archive:
            for member in archive.namelist():
                if member.endswith(".npy"):
                    with archive.open(member) as fp:
                        headers[member[: -len(".npy")]] = _npy_header(fp)
    except NPZ_READ_ERRORS as error:
        raise _npz_error(path, error) from error
    return headers


def h5_headers(path: PathLike) -> Headers:
    """Shape and dtype of every top-level array of an HDF5 file (no array is read)."""
    import h5py

    with open_h5(path) as h5:
        return {
            key: (tuple(h5[key].shape), np.dtype(h5[key].dtype))
            for key in h5.keys()
            if isinstance(h5[key], h5py.Dataset)
        }


def array_headers(arrays: Mapping[str, Any]) -> Headers:
    """Shape and dtype of each array of a mapping (array-likes with ``shape``/``dtype`` are not read)."""
    headers: Headers = {}
    for key, value in arrays.items():
        if not (hasattr(value, "shape") and hasattr(value, "dtype")):
            value = np.asarray(value)
        headers[key] = (tuple(value.shape), np.dtype(value.dtype))
    return headers


def open_h5(path: PathLike, **kwargs: Any) -> Any:
    """Open an HDF5 file for reading after :func:`check_file`, with a clear error when it cannot be read."""
    import h5py

    path = check_file(path, "an HDF5 dataset")
    try:
        return h5py.File(path, "r", **kwargs)
    except OSError as error:
        raise DatasetError(f"{path}: not a readable HDF5 file (truncated or corrupted?): {error}") from error


def h5_keys_and_attrs(path: PathLike) -> Tuple[Tuple[str, ...], Dict[str, Any]]:
    """Top-level array names and file attributes of an HDF5 file (strings decoded)."""
    import h5py

    with open_h5(path) as h5:
        keys = tuple(key for key in h5.keys() if isinstance(h5[key], h5py.Dataset))
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in h5.attrs.items()}
    return keys, attrs


def read_h5_arrays(path: PathLike, lazy: Any = None) -> Tuple[Dict[str, Any], Dict[str, Any]]:
    """Read the top-level arrays of an HDF5 file (groups are skipped), checking each against its recorded
    sha256 (:func:`write_h5`).

    :param path: the file
    :param lazy: ``lazy(key, dataset) -> bool``: arrays left on disk (their value is ``None``, unchecked)
    :return: ``(arrays, attrs)``; ``attrs`` are the file attributes (strings decoded)
    """
    import h5py

    with open_h5(path) as h5:
        attrs = {k: (v.decode() if isinstance(v, bytes) else v) for k, v in h5.attrs.items()}
        arrays: Dict[str, Any] = {}
        for key in h5.keys():
            dset = h5[key]
            if not isinstance(dset, h5py.Dataset):
                continue  # groups (D4RL's infos/, metadata/) are not used
            if lazy is not None and lazy(key, dset):
                arrays[key] = None
                continue
            try:
                value = dset[()]
            except OSError as error:
                raise DatasetError(f"{path}: cannot read key {key!r} (truncated or corrupted?): {error}") from error
            check_h5_member(path, key, dset, value)
            arrays[key] = value
    return arrays, attrs


def array_sha256(array: Any) -> str:
    """sha256 of an array's C-ordered bytes (what :func:`write_h5` records)."""
    return hashlib.sha256(np.ascontiguousarray(array).data).hexdigest()


def check_h5_member(path: PathLike, key: str, dataset: Any, value: np.ndarray) -> None:
    """Compare an array read from an HDF5 dataset with the checksum recorded when it was written
    (files without checksums pass)."""
    expected = dataset.attrs.get(CHECKSUM_ATTR)
    if expected is None:
        return
    expected = expected.decode() if isinstance(expected, bytes) else str(expected)
    found = array_sha256(value)
    if found != expected:
        raise DatasetError(
            f"{path}: key {key!r} is corrupted: sha256 {found[:16]}... but the file records {expected[:16]}..."
        )


def verify_h5_checksums(path: PathLike, keys: Optional[Iterable[str]] = None, read_rows: int = 4096) -> int:
    """Check the recorded sha256 of HDF5 arrays, reading each in blocks of rows.

    :param path: the file
    :param keys: the arrays to check (default: all top-level arrays)
    :param read_rows: rows read at once
    :return: the number of arrays checked (arrays without a recorded checksum are skipped)
    """
    checked = 0
    with open_h5(path) as h5:
        for key in keys if keys is not None else list(h5.keys()):
            dset = h5[key]
            expected = dset.attrs.get(CHECKSUM_ATTR)
            if expected is None:
                continue
            digest = hashlib.sha256()
            if dset.ndim == 0 or dset.shape[0] == 0:
                digest.update(np.ascontiguousarray(dset[()]).data)
            else:
                for start in range(0, dset.shape[0], read_rows):
                    digest.update(np.ascontiguousarray(dset[start : start + read_rows]).data)
            expected = expected.decode() if isinstance(expected, bytes) else str(expected)
            if digest.hexdigest() != expected:
                raise DatasetError(
                    f"{path}: key {key!r} is corrupted: its sha256 differs from the one the file records"
                )
            checked += 1
    return checked


def default_chunk_rows(row_shape: Tuple[int, ...], dtype: np.dtype, chunk_bytes: int = DEFAULT_CHUNK_BYTES) -> int:
    """Rows per chunk so that one chunk holds about ``chunk_bytes`` bytes (at least 1, at most 4096).

    :param row_shape: shape of one row (``array.shape[1:]``)
    :param dtype: element dtype
    :param chunk_bytes: target chunk size in bytes
    :return: rows per chunk
    """
    row_bytes = max(1, int(np.prod(row_shape, dtype=np.int64)) * np.dtype(dtype).itemsize)
    return int(np.clip(chunk_bytes // row_bytes, 1, 4096))


def check_compression(compression: Optional[str]) -> None:
    """Reject an HDF5 compression this package does not write."""
    if compression not in COMPRESSIONS:
        raise ValueError(f"compression must be one of {COMPRESSIONS}, got {compression!r}")


def create_h5_dataset(
    h5: Any, key: str, shape: Tuple[int, ...], dtype: np.dtype, compression: Optional[str], chunk_rows: Optional[int]
) -> Any:
    """Create an HDF5 dataset chunked by rows (contiguous for 0-d or empty arrays)."""
    if np.dtype(dtype).hasobject:
        raise DatasetError(f"{h5.filename}: key {key!r} has dtype object; expected a numeric array")
    if len(shape) == 0 or shape[0] == 0:
        return h5.create_dataset(key, shape=shape, dtype=dtype)
    rows = chunk_rows if chunk_rows is not None else default_chunk_rows(shape[1:], dtype)
    rows = int(max(1, min(rows, shape[0])))
    return h5.create_dataset(key, shape=shape, dtype=dtype, chunks=(rows, *shape[1:]), compression=compression)


def write_h5(
    path: PathLike,
    arrays: Mapping[str, Any],
    compression: Optional[str] = None,
    chunk_rows: Optional[int] = None,
    attrs: Optional[Mapping[str, Any]] = None,
) -> Path:
    """Write arrays to an HDF5 file atomically, one dataset per key, chunked by rows, each with the sha256
    of its bytes (checked when the array is read back).

    :param path: output file
    :param arrays: mapping key -> array-like (``np.asarray`` is applied)
    :param compression: ``None``, ``"gzip"`` or ``"lzf"``
    :param chunk_rows: rows per chunk; ``None`` picks about 64 KiB per chunk
    :param attrs: file attributes to record (strings, numbers)
    :return: the path written
    """
    import h5py

    check_compression(compression)
    path = Path(path)
    with atomic_write(path) as tmp:
        with h5py.File(tmp, "w") as h5:
            h5.attrs[FORMAT_ATTR] = 1
            for name, value in (attrs or {}).items():
                h5.attrs[name] = value
            for key, value in arrays.items():
                array = np.asarray(value)
                if array.dtype == object:
                    raise DatasetError(f"{path}: key {key!r} has dtype object; expected a numeric array")
                dset = create_h5_dataset(h5, key, array.shape, array.dtype, compression, chunk_rows)
                dset[...] = array
                dset.attrs[CHECKSUM_ATTR] = array_sha256(array)
    return path


def write_npz(path: PathLike, arrays: Mapping[str, Any], compress: bool = False) -> Path:
    """Write arrays to an ``.npz`` file atomically (``np.savez``, or ``np.savez_compressed`` as OGBench).

    :param path: output file (written as given: no suffix is added)
    :param arrays: mapping key -> array
    :param compress: deflate the members
    :return: the path written
    """
    path = Path(path)
    with atomic_write(path) as tmp:
        with open(tmp, "wb") as file:  # a file object: numpy would otherwise append ".npz"
            (np.savez_compressed if compress else np.savez)(file, **arrays)
    return path


# ----------------------------------------------------------------------------------------------------------
# Arrays


#: What :func:`check_dtype` accepts for each kind: a description and a test on the dtype.
DTYPE_KINDS = {
    "float": ("floating-point numbers", lambda dtype: dtype.kind == "f"),
    "number": ("numbers (bool, int or float)", lambda dtype: dtype.kind in "biuf"),
}


def _describe_dtype(array: Any, dtype: np.dtype) -> str:
    if dtype.kind in "US":
        what = "strings"
    elif dtype.kind == "O":
        what = "Python objects"
    elif dtype.kind == "c":
        what = "complex numbers"
    else:
        return f"dtype {dtype}"
    try:
        sample = np.asarray(array[:1] if getattr(array, "ndim", 0) else array).reshape(-1)[:1]
        example = f", e.g. {sample[0].item()!r}" if sample.size else ""
    except Exception:  # pragma: no cover - exotic array-likes
        example = ""
    return f"{what} (dtype {dtype}{example})"


def check_dtype(array: Any, source: str, key: str, kind: str = "number") -> None:
    """Raise unless ``array`` holds numbers of ``kind`` (``"float"`` or ``"number"``: bool, int or float); the
    message names the file, the key, what it holds (strings with an example) and what was expected.

    :param array: the array (numpy, a lazily read array with a ``dtype``, or a list)
    :param source: the file (or a description), for the message
    :param key: the array's name
    :param kind: a key of :data:`DTYPE_KINDS`
    """
    what, accepts = DTYPE_KINDS[kind]
    dtype = np.dtype(array.dtype) if hasattr(array, "dtype") else np.asarray(array).dtype
    if not accepts(dtype):
        raise DatasetError(f"{source}: key {key!r} holds {_describe_dtype(array, dtype)}; expected {what}")


def check_values(array: Any, source: str, key: str, kind: str = "number", rows: Optional[int] = None) -> None:
    """:func:`check_dtype`, the row count (when ``rows`` is given) and :func:`check_finite` of one array."""
    check_dtype(array, source, key, kind)
    shape = tuple(getattr(array, "shape", np.shape(array)))
    if rows is not None and (len(shape) == 0 or shape[0] != rows):
        found = f"shape {shape}" if len(shape) == 0 else f"{shape[0]} rows"
        raise DatasetError(f"{source}: key {key!r} has {found}; expected {rows} (as many as 'actions')")
    check_finite(array, source, key)


def check_finite(array: Any, source: str, key: str) -> None:
    """Raise when a float array holds NaN or inf, naming the first row; read chunk by chunk."""
    if not np.issubdtype(np.dtype(array.dtype), np.floating):
        return
    for start in range(0, array.shape[0], CHECK_ROWS):
        block = np.asarray(array[start : start + CHECK_ROWS])
        finite = np.isfinite(block)
        if not finite.all():
            row = start + int(np.argwhere(~finite)[0][0])
            raise DatasetError(
                f"{source}: key {key!r} has NaN or inf values (first at row {row}); expected finite values"
            )


def policy_actions(actions: Any, action_space: Optional[spaces.Space], source: str) -> np.ndarray:
    """The data's actions in the policy's range: checked, rescaled from the env's Box bounds to [-1, 1]
    and clipped to ``±ACTION_CLIP``.

    Actions outside the bounds by more than :data:`BOUNDS_TOLERANCE` are rejected (the data and the env
    disagree on the action units), never silently clipped.

    :param actions: ``(N, action_dim)`` actions in the environment's units
    :param action_space: the env's Box action space; ``None`` means the actions must already be in [-1, 1]
    :param source: the file (or a description), for error messages
    :return: float32 actions
    """
    actions = np.asarray(actions)
    if actions.ndim != 2 or not np.issubdtype(actions.dtype, np.floating):
        raise DatasetError(
            f"{source}: key 'actions' is {actions.dtype} {actions.shape}; expected float (N, action_dim)"
        )
    check_finite(actions, source, "actions")
    actions = actions.astype(np.float64, copy=False)
    if action_space is None:
        low, high = -np.ones(actions.shape[1:]), np.ones(actions.shape[1:])
    else:
        if not isinstance(action_space, spaces.Box):
            raise DatasetError(
                f"{source}: action space {action_space} is not a Box; offline continuous control needs Box actions"
            )
        if tuple(action_space.shape) != actions.shape[1:]:
            raise DatasetError(
                f"{source}: key 'actions' rows have shape {actions.shape[1:]}; the action space is {action_space}"
            )
        low, high = action_space.low.astype(np.float64), action_space.high.astype(np.float64)
        if not (np.isfinite(low).all() and np.isfinite(high).all()):
            raise DatasetError(
                f"{source}: action space {action_space} has infinite bounds; they cannot be rescaled to [-1, 1]"
            )
    outside = (actions < low - BOUNDS_TOLERANCE) | (actions > high + BOUNDS_TOLERANCE)
    if outside.any():
        row, col = np.argwhere(outside)[0]
        raise DatasetError(
            f"{source}: key 'actions' value {actions[row, col]:.6g} at row {row}, dim {col} lies outside the action "
            f"bounds [{low[col]:.6g}, {high[col]:.6g}]"
            + ("" if action_space is not None else " (no action space given: expected [-1, 1])")
        )
    scaled = 2.0 * (actions - low) / (high - low) - 1.0
    return np.clip(scaled, -ACTION_CLIP, ACTION_CLIP).astype(np.float32)


#: Keys that only generic (D4RL-style) data has: OGBench files never hold them.
GENERIC_ONLY_KEYS = ("rewards", "timeouts", "next_observations")


def is_ogbench_layout(keys: Iterable[str], attrs: Optional[Mapping[str, Any]] = None) -> bool:
    """OGBench layout (rewards computed from ``qpos`` for a task): has ``qpos`` and none of
    :data:`GENERIC_ONLY_KEYS`, and is not marked ``layout="d4rl"`` (``save_d4rl_h5``). Everything else
    is generic data (``sb3_cfql.data.generic``)."""
    keys = set(keys)
    if (attrs or {}).get("layout") == "d4rl":
        return False
    return "qpos" in keys and not keys.intersection(GENERIC_ONLY_KEYS)


# ----------------------------------------------------------------------------------------------------------
# Fit to the env, from the arrays' headers (cheap: what a model's constructor checks, see docs/datasets.md)

#: Arrays with one row per step, and the kind of numbers each holds (OGBench and generic layouts).
ROW_KEYS = {
    "observations": "number",
    "next_observations": "number",
    "actions": "number",
    "rewards": "number",
    "masks": "number",
    "terminals": "number",
    "timeouts": "number",
    "qpos": "float",
    "qvel": "float",
    "button_states": "number",
}


def observation_fit_error(
    row_shape: Tuple[int, ...], space: spaces.Space, frame_stack: int = 1, name: str = "observations"
) -> Optional[str]:
    """Why observations whose rows have ``row_shape`` cannot feed a policy of ``space`` (``None`` when they can):
    the rule the offline buffer applies (``sb3_cfql.data.buffer``), from the shape alone. Frames are stored
    ``(H, W, C)`` and stacked by index, so an image space must be channel-first ``(C * frame_stack, H, W)``."""
    from stable_baselines3.common.preprocessing import is_image_space

    row_shape = tuple(int(d) for d in row_shape)
    if isinstance(space, spaces.Dict):
        return f"{name} are one array of rows {row_shape}, but the observation space is a Dict {space}"
    if len(row_shape) == 3 and is_image_space(space, check_channels=False, normalized_image=False):
        height, width, channels = row_shape
        expected = (channels * frame_stack, height, width)
        if tuple(cast(Tuple[int, ...], space.shape)) != expected:
            return (
                f"{name} frames are {row_shape} (H, W, C); with frame_stack={frame_stack} the policy's space must be "
                f"channel-first {expected}, got {space.shape} (a dataset of another env?)"
            )
        return None
    if tuple(cast(Tuple[int, ...], space.shape)) != row_shape:
        return f"{name} rows have shape {row_shape}; the observation space is {space} (a dataset of another env?)"
    return None


def check_headers_fit(
    headers: Mapping[str, Tuple[Tuple[int, ...], Any]],
    source: str,
    layout: str,
    observation_space: Optional[spaces.Space] = None,
    action_space: Optional[spaces.Space] = None,
    frame_stack: int = 1,
) -> None:
    """Check a dataset's arrays from their shapes and dtypes alone (no value is read): the keys its layout needs,
    the dtypes, one row per step in every array, and the observations and actions against the spaces.

    :param headers: ``key -> (shape, dtype)`` (:func:`npz_headers`, :func:`h5_headers`, :func:`array_headers`)
    :param source: the file (or a description), for the messages
    :param layout: ``"ogbench"`` (``observations, actions, terminals, qpos``: rewards relabelled) or ``"generic"``
        (``observations, actions, rewards`` and ``terminals`` or ``masks``)
    :param observation_space: the policy's observation space (``None``: not checked)
    :param action_space: the Box action space (``None``: not checked)
    :param frame_stack: frames stacked on channels for image observations
    """
    keys = sorted(headers)
    needed = (
        ("observations", "actions", "terminals", "qpos")
        if layout == "ogbench"
        else ("observations", "actions", "rewards")
    )
    for key in needed:
        if key not in headers:
            raise DatasetError(f"{source}: missing key {key!r} (keys present: {keys})")
    if layout != "ogbench" and "terminals" not in headers and "masks" not in headers:
        raise DatasetError(
            f"{source}: missing key 'terminals' (or 'masks'); expected one 0/1 flag per row (keys present: {keys})"
        )
    for key, kind in ROW_KEYS.items():
        if key in headers:
            check_dtype(
                np.empty((0,), headers[key][1]),
                source,
                key,
                "float" if (key == "actions" and layout == "ogbench") else kind,
            )
    action_shape = tuple(headers["actions"][0])
    if len(action_shape) != 2:
        raise DatasetError(f"{source}: key 'actions' has shape {action_shape}; expected (N, action_dim)")
    n = action_shape[0]
    for key in ROW_KEYS:
        if key in headers:
            shape = tuple(headers[key][0])
            if len(shape) == 0 or shape[0] != n:
                found = f"shape {shape}" if len(shape) == 0 else f"{shape[0]} rows"
                raise DatasetError(f"{source}: key {key!r} has {found}; expected {n} (as many as 'actions')")
    if (
        action_space is not None
        and isinstance(action_space, spaces.Box)
        and tuple(action_space.shape) != action_shape[1:]
    ):
        raise DatasetError(
            f"{source}: key 'actions' rows have shape {action_shape[1:]}; the action space is {action_space}"
        )
    if observation_space is not None:
        for key in ("observations", "next_observations"):
            if key in headers:
                error = observation_fit_error(
                    tuple(headers[key][0])[1:], observation_space, frame_stack, f"key {key!r}"
                )
                if error is not None:
                    raise DatasetError(f"{source}: {error}")


def check_dataset_fit(
    dataset: Any,
    observation_space: Optional[spaces.Space] = None,
    action_space: Optional[spaces.Space] = None,
    frame_stack: int = 1,
) -> None:
    """Check an in-memory :class:`~sb3_cfql.data.dataset.OfflineDataset` against the spaces, from shapes alone."""
    source = dataset.source
    actions = dataset.actions
    if getattr(actions, "ndim", 0) != 2:
        raise DatasetError(
            f"{source}: key 'actions' has shape {getattr(actions, 'shape', None)}; expected (N, action_dim)"
        )
    if (
        action_space is not None
        and isinstance(action_space, spaces.Box)
        and tuple(action_space.shape) != tuple(actions.shape[1:])
    ):
        raise DatasetError(
            f"{source}: key 'actions' rows have shape {tuple(actions.shape[1:])}; the action space is {action_space}"
        )
    if observation_space is None:
        return
    obs = dataset.observations
    if isinstance(obs, dict) != isinstance(observation_space, spaces.Dict):
        raise DatasetError(f"{source}: observations and the observation space {observation_space} disagree on Dict")
    items = obs.items() if isinstance(obs, dict) else [(None, obs)]
    for key, array in items:
        if key is not None and key not in cast(spaces.Dict, observation_space).spaces:
            raise DatasetError(
                f"{source}: observations[{key!r}] is not a key of the observation space {observation_space}"
            )
        space = cast(spaces.Dict, observation_space)[key] if key is not None else observation_space
        name = "observations" if key is None else f"observations[{key!r}]"
        error = observation_fit_error(tuple(array.shape[1:]), space, frame_stack, name)
        if error is not None:
            raise DatasetError(f"{source}: {error}")


def check_dataset_values(dataset: Any) -> None:
    """Check the arrays of an :class:`~sb3_cfql.data.dataset.OfflineDataset` given as such (the loaders check
    theirs on the way in): dtypes, one row per step, finite values, actions in the policy's [-1, 1]."""
    source = dataset.source
    actions = np.asarray(dataset.actions)
    if actions.ndim != 2:
        raise DatasetError(f"{source}: key 'actions' has shape {actions.shape}; expected (N, action_dim)")
    n = actions.shape[0]
    check_values(actions, source, "actions", "float", rows=n)
    if actions.size and np.abs(actions).max() > 1.0 + BOUNDS_TOLERANCE:
        row, col = np.argwhere(np.abs(actions) > 1.0 + BOUNDS_TOLERANCE)[0]
        raise DatasetError(
            f"{source}: key 'actions' value {actions[row, col]:.6g} at row {row}, dim {col} lies outside [-1, 1] "
            "(an OfflineDataset holds actions in the policy's range)"
        )
    for key in ("rewards", "masks", "valids"):
        value = np.asarray(getattr(dataset, key))
        check_values(value, source, key, "number", rows=n)
        if value.shape != (n,):
            raise DatasetError(f"{source}: key {key!r} has shape {value.shape}; expected ({n},) (one value per row)")
    for key in ("observations", "next_observations"):
        obs = getattr(dataset, key)
        if obs is None:
            continue
        for sub, array in obs.items() if isinstance(obs, dict) else [(None, obs)]:
            check_values(array, source, key if sub is None else f"{key}[{sub!r}]", "number", rows=n)
