"""The data layer, the package's bottom one: offline datasets, their files and formats, buffers, confounders.

It imports nothing from the rest of the package (``sb3_cfql.common`` and the algorithms build on it). The
names below are the layer's public API; each is imported from its module on first use, so that
``import sb3_cfql.data`` stays cheap and ``python -m sb3_cfql.data.generate`` runs its module once.
See ``docs/architecture.md`` for the layers and ``docs/datasets.md`` for the data.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from sb3_cfql.data.lazy import lazy_exports

if TYPE_CHECKING:
    from sb3_cfql.data.buffer import OfflineReplayBuffer
    from sb3_cfql.data.confounders import (
        Confounder,
        ConfounderWrapper,
        NoConfounder,
        PixelConfounder,
        StateConfounder,
        get_confounder,
    )
    from sb3_cfql.data.dataset import DatasetError, OfflineDataset
    from sb3_cfql.data.errors import UserInputError
    from sb3_cfql.data.files import atomic_write, file_kind
    from sb3_cfql.data.formats import DatasetFormat, load_file, register_format
    from sb3_cfql.data.generate import generate_dataset, save_dataset
    from sb3_cfql.data.generic import collect_rollouts, load_offline_dataset, minari_to_arrays, save_d4rl_h5
    from sb3_cfql.data.hdf5 import LazyH5Array, convert_npz_to_h5, load_h5_dataset
    from sb3_cfql.data.ogbench_data import (
        UnknownEnvError,
        dataset_folder,
        default_dataset_dir,
        download_dataset,
        load_ogbench,
        load_ogbench_dataset,
        ogbench_env_id,
    )
    from sb3_cfql.data.online_buffer import FrameReplayBuffer
    from sb3_cfql.data.resolve import make_offline_buffers

#: exported name -> the module that defines it (imported on first use)
_EXPORTS = {
    "OfflineDataset": "sb3_cfql.data.dataset",
    "DatasetError": "sb3_cfql.data.dataset",
    "UserInputError": "sb3_cfql.data.errors",
    "load_ogbench": "sb3_cfql.data.ogbench_data",
    "load_ogbench_dataset": "sb3_cfql.data.ogbench_data",
    "download_dataset": "sb3_cfql.data.ogbench_data",
    "dataset_folder": "sb3_cfql.data.ogbench_data",
    "default_dataset_dir": "sb3_cfql.data.ogbench_data",
    "ogbench_env_id": "sb3_cfql.data.ogbench_data",
    "UnknownEnvError": "sb3_cfql.data.ogbench_data",
    "load_offline_dataset": "sb3_cfql.data.generic",
    "collect_rollouts": "sb3_cfql.data.generic",
    "minari_to_arrays": "sb3_cfql.data.generic",
    "save_d4rl_h5": "sb3_cfql.data.generic",
    "generate_dataset": "sb3_cfql.data.generate",
    "save_dataset": "sb3_cfql.data.generate",
    "convert_npz_to_h5": "sb3_cfql.data.hdf5",
    "load_h5_dataset": "sb3_cfql.data.hdf5",
    "LazyH5Array": "sb3_cfql.data.hdf5",
    "DatasetFormat": "sb3_cfql.data.formats",
    "register_format": "sb3_cfql.data.formats",
    "load_file": "sb3_cfql.data.formats",
    "Confounder": "sb3_cfql.data.confounders",
    "NoConfounder": "sb3_cfql.data.confounders",
    "StateConfounder": "sb3_cfql.data.confounders",
    "PixelConfounder": "sb3_cfql.data.confounders",
    "ConfounderWrapper": "sb3_cfql.data.confounders",
    "get_confounder": "sb3_cfql.data.confounders",
    "OfflineReplayBuffer": "sb3_cfql.data.buffer",
    "FrameReplayBuffer": "sb3_cfql.data.online_buffer",
    "make_offline_buffers": "sb3_cfql.data.resolve",
    "atomic_write": "sb3_cfql.data.files",
    "file_kind": "sb3_cfql.data.files",
}

__all__ = [
    "OfflineDataset",
    "DatasetError",
    "UserInputError",
    "load_ogbench",
    "load_ogbench_dataset",
    "download_dataset",
    "dataset_folder",
    "default_dataset_dir",
    "ogbench_env_id",
    "UnknownEnvError",
    "load_offline_dataset",
    "collect_rollouts",
    "minari_to_arrays",
    "save_d4rl_h5",
    "generate_dataset",
    "save_dataset",
    "convert_npz_to_h5",
    "load_h5_dataset",
    "LazyH5Array",
    "DatasetFormat",
    "register_format",
    "load_file",
    "Confounder",
    "NoConfounder",
    "StateConfounder",
    "PixelConfounder",
    "ConfounderWrapper",
    "get_confounder",
    "OfflineReplayBuffer",
    "FrameReplayBuffer",
    "make_offline_buffers",
    "atomic_write",
    "file_kind",
]


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())
