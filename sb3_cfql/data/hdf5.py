"""HDF5 storage for offline datasets: npz -> h5 conversion, writing, and lazy frame reads.

A pixel dataset in OGBench's npz format must be read into RAM whole (12.3 GB of frames for a
full file). Stored as a chunked HDF5 file, the frames stay on disk and only the rows of each
sampled batch are read (:class:`LazyH5Array`), so training needs the RAM of a batch, not of
the dataset. Small arrays (actions, rewards, states) are still read into RAM.

Command line::

    python -m sb3_cfql.data.hdf5 convert IN.npz [OUT.h5] [--compression lzf] [--chunk-rows 64]

converts ``IN.npz`` (and ``IN-val.npz`` when it exists) to ``.h5`` files next to it.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import zipfile
from pathlib import Path
from typing import Any, Dict, Iterator, Optional, Sequence, Tuple, Union, cast

import numpy as np

try:  # h5py is a hard dependency of the package; the import is guarded for a clear message.
    import h5py
except ImportError as exc:  # pragma: no cover - exercised only without h5py
    raise ImportError("sb3_cfql.data.hdf5 needs h5py: `pip install h5py`") from exc

from sb3_cfql.data.checks import (  # noqa: F401  (chunking names: re-exported)
    CHECKSUM_ATTR,
    COMPRESSIONS,
    DEFAULT_CHUNK_BYTES,
    FORMAT_ATTR,
    check_compression,
    check_file,
    create_h5_dataset,
    default_chunk_rows,
    is_ogbench_layout,
    read_h5_arrays,
    val_path,
    verify_h5_checksums,
    write_h5,
)
from sb3_cfql.data.dataset import DatasetError, OfflineDataset
from sb3_cfql.data.files import atomic_write
from sb3_cfql.data.generic import load_offline_dataset
from sb3_cfql.data.ogbench_data import dataset_name_from_file, ogbench_dataset_from_arrays

PathLike = Union[str, os.PathLike]

#: Raw-data chunk cache per open dataset (HDF5's default is 1 MiB).
DEFAULT_CACHE_BYTES = 64 * 1024 * 1024


#: Write arrays to an HDF5 file atomically, chunked by rows, with the sha256 of each array (the writer
#: every format shares: :func:`sb3_cfql.data.checks.write_h5`).
save_h5 = write_h5


# ----------------------------------------------------------------------------------------------
# npz -> h5, streaming


def _read_npy_header(fp: Any, source: str) -> Tuple[Tuple[int, ...], bool, np.dtype]:
    """Read the ``.npy`` header from a file object: (shape, fortran_order, dtype)."""
    version = np.lib.format.read_magic(fp)
    if version == (1, 0):
        shape, fortran_order, dtype = np.lib.format.read_array_header_1_0(fp)
    elif version in ((2, 0), (3, 0)):
        # 3.0 differs from 2.0 only by utf-8 field names in the header text.
        shape, fortran_order, dtype = np.lib.format.read_array_header_2_0(fp)
    else:  # pragma: no cover - numpy writes only these versions
        raise DatasetError(f"{source}: unsupported .npy format version {version}")
    return tuple(shape), bool(fortran_order), np.dtype(dtype)


def iter_npz_member(
    zf: zipfile.ZipFile, member: str, chunk_rows: int, source: str = "<npz>"
) -> Iterator[Union[Tuple[Tuple[int, ...], np.dtype], np.ndarray]]:
    """Stream one array of an npz archive: yields ``(shape, dtype)`` first, then row blocks.

    Works for stored and deflated (``savez_compressed``) members without reading the array
    whole; only C-ordered arrays can be streamed by rows (Fortran-ordered ones are read whole).

    :param zf: open archive
    :param member: member name (``"observations.npy"``)
    :param chunk_rows: rows per yielded block
    :param source: name used in error messages
    """
    with zf.open(member) as fp:
        shape, fortran_order, dtype = _read_npy_header(fp, source)
        if dtype.hasobject:
            raise DatasetError(f"{source}: key {member[:-4]!r} has dtype object; expected a numeric array")
        yield shape, dtype
        if len(shape) == 0:
            yield np.frombuffer(fp.read(dtype.itemsize), dtype=dtype).reshape(())
            return
        row_items = int(np.prod(shape[1:], dtype=np.int64))
        row_bytes = row_items * dtype.itemsize
        if fortran_order:
            data = np.frombuffer(fp.read(), dtype=dtype, count=int(np.prod(shape)))
            yield data.reshape(shape[::-1]).T
            return
        for start in range(0, shape[0], chunk_rows):
            rows = min(chunk_rows, shape[0] - start)
            buf = fp.read(rows * row_bytes)
            if len(buf) != rows * row_bytes:
                raise DatasetError(
                    f"{source}: key {member[:-4]!r} is truncated (expected {shape[0]} rows of {row_bytes} bytes)"
                )
            yield np.frombuffer(buf, dtype=dtype).reshape((rows, *shape[1:]))


def h5_path_for(npz_path: PathLike) -> Path:
    """``NAME.npz`` -> ``NAME.h5`` in the same folder."""
    npz_path = Path(npz_path)
    return npz_path.with_suffix(".h5")


def val_path_for(path: PathLike) -> Path:
    """``NAME.ext`` -> ``NAME-val.ext`` (OGBench's validation file)."""
    return val_path(path)


def convert_npz_to_h5(
    npz_path: PathLike,
    h5_path: Optional[PathLike] = None,
    compression: Optional[str] = None,
    chunk_rows: Optional[int] = None,
    read_rows: int = 4096,
) -> Path:
    """Convert an npz dataset file to HDF5 without loading any array whole.

    Each ``.npy`` member is read from the zip stream in blocks of ``read_rows`` rows and written
    to a chunked dataset of the same key, shape and dtype. The file attributes record the source.

    :param npz_path: input ``.npz``
    :param h5_path: output file (default: ``npz_path`` with suffix ``.h5``)
    :param compression: ``None`` (fastest random reads), ``"lzf"`` (fast, ~2x smaller for frames)
        or ``"gzip"`` (smallest, slow to read)
    :param chunk_rows: rows per HDF5 chunk; ``None`` picks about 64 KiB per chunk
    :param read_rows: rows read from the zip stream at once (bounds the conversion's memory)
    :return: the path written
    """
    check_compression(compression)
    npz_path = check_file(npz_path, "an .npz dataset")
    h5_path = Path(h5_path) if h5_path is not None else h5_path_for(npz_path)
    try:
        zf = zipfile.ZipFile(npz_path)
    except zipfile.BadZipFile as exc:
        raise DatasetError(f"{npz_path}: not a complete npz (zip) archive (truncated?): {exc}") from exc
    with zf, atomic_write(h5_path) as tmp, h5py.File(tmp, "w") as h5:
        h5.attrs[FORMAT_ATTR] = 1
        h5.attrs["source"] = str(npz_path.resolve())
        h5.attrs["source_name"] = npz_path.name
        h5.attrs["source_format"] = "npz"
        for member in zf.namelist():
            if not member.endswith(".npy"):
                continue
            key = member[: -len(".npy")]
            try:
                _copy_member(zf, member, h5, key, compression, chunk_rows, read_rows, str(npz_path))
            except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
                if isinstance(exc, DatasetError):
                    raise
                raise DatasetError(f"{npz_path}: member {member!r} is truncated or corrupted: {exc}") from exc
    return h5_path


def _copy_member(
    zf: zipfile.ZipFile,
    member: str,
    h5: h5py.File,
    key: str,
    compression: Optional[str],
    chunk_rows: Optional[int],
    read_rows: int,
    source: str,
) -> None:
    """Stream one npz member into an HDF5 dataset, recording the sha256 of its C-ordered bytes."""
    stream = iter_npz_member(zf, member, read_rows, source=source)
    shape, dtype = cast(Tuple[Tuple[int, ...], np.dtype], next(stream))  # the header, then the blocks
    dset = create_h5_dataset(h5, key, shape, dtype, compression, chunk_rows)
    digest = hashlib.sha256()
    start = 0
    for block in cast(Iterator[np.ndarray], stream):
        digest.update(np.ascontiguousarray(block).data)
        if block.ndim == 0:
            dset[()] = block
            continue
        dset[start : start + len(block)] = block
        start += len(block)
    dset.attrs[CHECKSUM_ATTR] = digest.hexdigest()


# ----------------------------------------------------------------------------------------------
# Lazy reads


class LazyH5Array:
    """Read-only array view of an HDF5 dataset that reads rows on demand.

    Supports ``a[i]``, ``a[start:stop:step]``, ``a[index_array]`` (any shape, order, with
    duplicates and negative indices; boolean masks too) and ``a[index, ...rest]``, returning
    numpy arrays exactly as numpy indexing would. Index arrays are read as the sorted unique
    rows and then un-permuted, since HDF5 needs increasing indices.

    The file is opened lazily and reopened in each process (after ``fork`` or unpickling), so
    an instance can be shared with data-loading workers.

    :param path: the HDF5 file
    :param key: the dataset name inside it
    :param cache_bytes: HDF5 chunk cache for this dataset
    :param direct_reads: read rows of uncompressed datasets with ``os.preadv`` at their file
        offsets (about 10x faster than HDF5 selections for scattered rows; same bytes)
    """

    def __init__(self, path: PathLike, key: str, cache_bytes: int = DEFAULT_CACHE_BYTES, direct_reads: bool = True):
        self.path = str(path)
        self.key = key
        self.cache_bytes = int(cache_bytes)
        self.direct_reads = bool(direct_reads)
        self._file: Optional[h5py.File] = None
        self._dataset: Optional[h5py.Dataset] = None
        self._pid: Optional[int] = None
        self._fd: Optional[int] = None
        self._chunk_offsets: Optional[np.ndarray] = None
        with h5py.File(self.path, "r") as h5:
            if key not in h5:
                raise DatasetError(f"{self.path}: missing key {key!r}")
            dset = h5[key]
            self.shape: Tuple[int, ...] = tuple(dset.shape)
            self.dtype: np.dtype = dset.dtype
            self.chunks: Optional[Tuple[int, ...]] = dset.chunks
            self.compression: Optional[str] = dset.compression
        if len(self.shape) == 0:
            raise DatasetError(f"{self.path}: key {key!r} is a scalar; expected an array with rows")

    # -- array protocol -------------------------------------------------------------------------
    @property
    def ndim(self) -> int:
        return len(self.shape)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64))

    @property
    def nbytes(self) -> int:
        return self.size * self.dtype.itemsize

    def __len__(self) -> int:
        return self.shape[0]

    def __repr__(self) -> str:
        return f"LazyH5Array({self.path!r}, {self.key!r}, shape={self.shape}, dtype={self.dtype})"

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        data = self._h5()[...]
        return data if dtype is None else data.astype(dtype, copy=False)

    # -- process-safe file handle ---------------------------------------------------------------
    def _h5(self) -> h5py.Dataset:
        pid = os.getpid()
        if self._dataset is None or self._pid != pid:
            # A handle inherited through fork must not be used (HDF5 is not fork-safe): reopen.
            self._file = h5py.File(self.path, "r", rdcc_nbytes=self.cache_bytes)
            self._dataset = self._file[self.key]
            self._pid = pid
            self._fd = None
            self._chunk_offsets = self._raw_layout(self._dataset) if self.direct_reads else None
            if self._chunk_offsets is not None:
                self._fd = os.open(self.path, os.O_RDONLY)
        return self._dataset

    def _raw_layout(self, dset: h5py.Dataset) -> Optional[np.ndarray]:
        """File byte offset of each chunk (one entry for a contiguous dataset), or ``None``.

        Only raw (unfiltered) layouts whose chunks hold whole rows qualify: their rows can be read
        with ``os.preadv`` straight into the output, bypassing HDF5's per-selection overhead.
        """
        if dset.compression is not None or dset._filters or not dset.dtype.isbuiltin or not hasattr(os, "preadv"):
            return None
        if dset.chunks is None:
            offset = dset.id.get_offset()
            return None if offset is None else np.array([offset], dtype=np.int64)
        if tuple(dset.chunks[1:]) != self.shape[1:]:
            return None
        n_chunks = -(-self.shape[0] // dset.chunks[0])
        offsets = np.full(n_chunks, -1, dtype=np.int64)

        def record(info: Any) -> None:
            offsets[info.chunk_offset[0] // dset.chunks[0]] = info.byte_offset

        try:
            dset.id.chunk_iter(record)
        except Exception:  # pragma: no cover - old HDF5 without H5Dchunk_iter
            return None
        # Chunks never written hold the fill value only inside HDF5: use HDF5 for those files.
        return offsets if (offsets >= 0).all() else None

    def close(self) -> None:
        """Close this process's file handles (they reopen on the next read)."""
        if self._pid == os.getpid():
            if self._file is not None:
                self._file.close()
            if self._fd is not None:
                os.close(self._fd)
        self._file = self._dataset = self._pid = self._fd = self._chunk_offsets = None

    def __getstate__(self) -> Dict[str, Any]:
        state = self.__dict__.copy()
        state.update(_file=None, _dataset=None, _pid=None, _fd=None, _chunk_offsets=None)
        return state

    # -- indexing -------------------------------------------------------------------------------
    def __getitem__(self, index: Any) -> Any:
        if isinstance(index, tuple):
            if len(index) == 0 or index[0] is Ellipsis:
                return np.asarray(self)[index]
            first, rest = index[0], index[1:]
            rows = self[first]
            if not rest:
                return rows
            # Axes the first index leaves in front: none for an int, one for a slice,
            # the index array's own axes otherwise.
            if isinstance(first, slice):
                lead = 1
            elif isinstance(first, (int, np.integer)):
                lead = 0
            else:
                first = np.asarray(first)
                lead = 1 if first.dtype == bool else first.ndim
            return rows[(slice(None),) * lead + tuple(rest)]
        if isinstance(index, (int, np.integer)):
            i = int(index)
            n = self.shape[0]
            if not -n <= i < n:
                raise IndexError(f"index {i} is out of bounds for axis 0 with size {n}")
            return self._h5()[i % n]
        if isinstance(index, slice):
            start, stop, step = index.indices(self.shape[0])
            if step > 0:
                return self._h5()[start:stop:step]
            return self.take(np.arange(start, stop, step))
        if index is Ellipsis:
            return self._h5()[...]
        return self.take(index)

    def take(self, indices: Any) -> np.ndarray:
        """Rows at ``indices`` (int array of any shape, or a boolean mask of length ``len(self)``).

        :param indices: the row indices
        :return: array of shape ``indices.shape + self.shape[1:]``
        """
        idx = np.asarray(indices)
        n = self.shape[0]
        if idx.dtype == bool:
            if idx.shape != (n,):
                raise IndexError(f"boolean index of shape {idx.shape} does not match axis 0 of size {n}")
            idx = np.flatnonzero(idx)
        elif idx.size == 0:
            idx = idx.astype(np.int64)
        elif not np.issubdtype(idx.dtype, np.integer):
            raise IndexError(f"only integers, slices and integer or boolean arrays are valid indices, got {idx.dtype}")
        flat = idx.astype(np.int64, copy=False).ravel()
        if flat.size and (flat.min() < -n or flat.max() >= n):
            bad = flat[(flat < -n) | (flat >= n)][0]
            raise IndexError(f"index {bad} is out of bounds for axis 0 with size {n}")
        flat = np.where(flat < 0, flat + n, flat)
        unique, inverse = np.unique(flat, return_inverse=True)
        rows = self._read_sorted(unique)
        return rows[inverse].reshape((*idx.shape, *self.shape[1:]))

    def _read_sorted(self, unique: np.ndarray) -> np.ndarray:
        """Read strictly increasing rows, one read per run of consecutive rows."""
        out = np.empty((len(unique), *self.shape[1:]), dtype=self.dtype)
        if len(unique) == 0:
            return out
        dset = self._h5()
        breaks = np.flatnonzero(np.diff(unique) != 1) + 1
        starts = np.concatenate(([0], breaks))
        ends = np.concatenate((breaks, [len(unique)]))
        if self._chunk_offsets is not None:
            self._pread_runs(unique, starts, ends, out)
            return out
        # One hyperslab per run: HDF5 is much slower on one union (or point) selection.
        for s, e in zip(starts, ends):
            dset.read_direct(out, source_sel=np.s_[unique[s] : unique[e - 1] + 1], dest_sel=np.s_[s:e])
        return out

    def _pread_runs(self, unique: np.ndarray, starts: np.ndarray, ends: np.ndarray, out: np.ndarray) -> None:
        row_bytes = out.itemsize * int(np.prod(self.shape[1:], dtype=np.int64))
        flat = out.reshape(len(out), -1).view(np.uint8).reshape(len(out), row_bytes)
        chunk_rows = self.chunks[0] if self.chunks is not None else self.shape[0]
        offsets = cast(np.ndarray, self._chunk_offsets)  # set: the caller checked
        fd = cast(int, self._fd)
        for s, e in zip(starts.tolist(), ends.tolist()):
            row = int(unique[s])
            while s < e:  # split the run at chunk boundaries
                chunk, within = divmod(row, chunk_rows)
                take = min(e - s, chunk_rows - within)
                nbytes = take * row_bytes
                view = flat[s : s + take].data.cast("B")
                got = os.preadv(fd, [view], int(offsets[chunk]) + within * row_bytes)
                if got != nbytes:
                    raise DatasetError(f"{self.path}: key {self.key!r}: short read at row {row} (file truncated?)")
                s, row = s + take, row + take


# ----------------------------------------------------------------------------------------------
# Loading


def load_h5_dataset(
    path: PathLike,
    env_name: Optional[str] = None,
    success_timing: str = "post",
    env: Any = None,
    lazy: Optional[bool] = None,
    split: str = "train",
    keep_info: bool = False,
    observation_space: Any = None,
    action_space: Any = None,
    verify_lazy: bool = False,
) -> OfflineDataset:
    """Load an HDF5 dataset file: OGBench layout (from :func:`convert_npz_to_h5`) or D4RL layout.

    OGBench layout (``observations, actions, terminals, qpos, ...`` with none of ``rewards``,
    ``timeouts`` or ``next_observations``: ``sb3_cfql.data.checks.is_ogbench_layout``) goes through
    ``ogbench_dataset_from_arrays`` with single-task rewards and masks for ``env_name``; D4RL layout
    (``observations, actions, rewards, terminals, timeouts`` and optional ``next_observations``) goes
    through :func:`sb3_cfql.data.generic.load_offline_dataset`. Arrays read into RAM are checked against
    the sha256 recorded when the file was written; arrays left on disk only with ``verify_lazy=True``.

    :param path: the train ``NAME.h5`` file
    :param env_name: OGBench single-task name defining the rewards; ``None`` infers it from an
        OGBench-like file name (this file's or the npz it was converted from: default task)
    :param success_timing: ``"post"`` (papers, ogbench 1.1) or ``"pre"`` (ogbench >= 1.2)
    :param env: optional env, used to validate spaces (and for the action bounds)
    :param lazy: keep observations on disk (:class:`LazyH5Array`); ``None``: only frames
        (``ndim >= 3``), states are read into RAM
    :param split: ``"train"`` reads ``path``, ``"val"`` reads ``NAME-val.h5`` next to it
    :param keep_info: keep ``qpos`` / ``button_states`` in ``dataset.info`` (OGBench layout)
    :param observation_space: the space the observations must match (default: the env's)
    :param action_space: the Box the actions are rescaled from (default: the env's; OGBench layout: [-1, 1])
    :param verify_lazy: also check the checksums of the arrays left on disk (reads them once)
    :return: the dataset
    """
    if split not in ("train", "val"):
        raise ValueError(f"split must be 'train' or 'val', got {split!r}")
    path = Path(os.path.expanduser(str(path)))
    if split == "val" and not path.stem.endswith("-val"):
        path = val_path_for(path)
    if not path.is_file():
        raise DatasetError(
            f"{path}: no such file (expected an HDF5 dataset; convert an npz with "
            "`python -m sb3_cfql.data.hdf5 convert NAME.npz`)"
        )

    def keep_lazy(key: str, dset: h5py.Dataset) -> bool:
        return key in ("observations", "next_observations") and (lazy if lazy is not None else dset.ndim >= 3)

    arrays, attrs = read_h5_arrays(path, lazy=keep_lazy)
    lazy_keys = [key for key, value in arrays.items() if value is None]
    if verify_lazy and lazy_keys:
        verify_h5_checksums(path, lazy_keys)
    for key in lazy_keys:
        arrays[key] = LazyH5Array(path, key)
    if "observations" not in arrays:
        raise DatasetError(f"{path}: missing key 'observations' (keys found: {sorted(arrays)})")
    if action_space is None and env is not None:
        action_space = env.action_space
    if not is_ogbench_layout(arrays, attrs):
        if observation_space is None and env is not None:
            observation_space = env.observation_space
        return load_offline_dataset(
            arrays, observation_space=observation_space, action_space=action_space, source_name=str(path)
        )
    name = env_name
    if name is None:
        name = dataset_name_from_file(path)
    if name is None and "source_name" in attrs:
        name = dataset_name_from_file(Path(str(attrs["source_name"])))
    return ogbench_dataset_from_arrays(
        arrays, name, str(path), env=env, success_timing=success_timing, keep_info=keep_info, action_space=action_space
    )


# ----------------------------------------------------------------------------------------------
# CLI


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Command line entry point (``python -m sb3_cfql.data.hdf5 convert ...``)."""
    from sb3_cfql.data.cli import HelpFormatter

    parser = argparse.ArgumentParser(
        prog="python -m sb3_cfql.data.hdf5", description=__doc__.split("\n\n")[0], formatter_class=HelpFormatter
    )
    sub = parser.add_subparsers(dest="command", required=True)
    conv = sub.add_parser(
        "convert",
        help="convert an npz dataset (and its -val file) to HDF5",
        formatter_class=HelpFormatter,
        description="Convert an npz dataset (and its -val file) to HDF5, streaming its arrays (docs/datasets.md).",
    )
    conv.add_argument("npz", help="input NAME.npz")
    conv.add_argument("out", nargs="?", default=None, help="output NAME.h5; None: next to the input")
    conv.add_argument(
        "--compression", choices=["none", "lzf", "gzip"], default="none", help="HDF5 compression of the arrays"
    )
    conv.add_argument("--chunk-rows", type=int, default=None, help="rows per chunk; None: about 64 KiB per chunk")
    args = parser.parse_args(argv)

    compression = None if args.compression == "none" else args.compression
    pairs = [(Path(args.npz), Path(args.out) if args.out else None)]
    val_npz = val_path_for(args.npz)
    if val_npz.is_file() and not Path(args.npz).stem.endswith("-val"):
        pairs.append((val_npz, val_path_for(args.out) if args.out else None))
    for npz, out in pairs:
        written = convert_npz_to_h5(npz, out, compression=compression, chunk_rows=args.chunk_rows)
        print(f"{npz} -> {written} ({written.stat().st_size / 2**20:.1f} MiB)")
    return 0


if __name__ == "__main__":
    from sb3_cfql.data.cli import run_cli

    raise SystemExit(run_cli(main, "python -m sb3_cfql.data.hdf5"))
