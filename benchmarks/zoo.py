"""The package's algorithms inside rl-zoo3: its train, enjoy, record_video and push_to_hub entry points with
every algorithm of ``sb3_cfql.ALGOS`` registered.

    pip install -e ".[bench]"      # rl-zoo3 is in the bench extra
    python -m benchmarks.zoo train --algo cfql --env cube-single-singletask-task2-v0 \\
        -conf benchmarks/hyperparams/zoo_cfql.yml -n 1000000 --eval-freq 100000 --eval-episodes 50 -f logs
    python -m benchmarks.zoo enjoy --algo cfql --env cube-single-singletask-task2-v0 -f logs --no-render -n 1000
    python -m benchmarks.zoo record_video --algo cfql --env cube-single-singletask-task2-v0 -f logs -n 400
    python -m benchmarks.zoo push_to_hub --algo cfql --env cube-single-singletask-task2-v0 -f logs \\
        -orga ORGANIZATION -m "first model"

Without a command name the arguments go to ``train`` (``python -m benchmarks.zoo --algo cfql ...``). Every
rl-zoo3 option works (``--seed``, ``-f`` log folder, ``--eval-freq``, ``-params``, ``--env-kwargs``, ...); the
runs land in rl-zoo's own layout (``logs/cfql/<env>_<id>/<env>.zip``, ``evaluations.npz``,
``<env>/config.yml``), which the other three commands read. ``enjoy`` has no window to show here: pass
``--no-render`` (it still plays the episodes and prints their returns and success); ``record_video`` writes
``logs/cfql/<env>_<id>/videos/*.mp4`` through MuJoCo's offscreen renderer (``MUJOCO_GL=egl``, set by default).
``push_to_hub`` evaluates the model, records ``replay.mp4`` (with the ffmpeg binary of ``imageio-ffmpeg``
when no ``ffmpeg`` is on the PATH), writes the model card and uploads the folder with ``huggingface_hub``
(log in first with ``huggingface-cli login``).

What this path is and is not: ``learn`` runs the offline updates (one per timestep) from the ``dataset``
named in the hyperparameters, so rl-zoo's loop, callbacks, checkpoints and saving work unchanged. Its
evaluation, however, is SB3's ``EvalCallback`` with ``deterministic=True`` (rl-zoo fixes it for non-Atari
envs): the one-step policy acts with zero noise, where the papers sample the noise (as
:mod:`benchmarks.run` does; ``enjoy`` / ``record_video`` take ``--stochastic``); and its success rate exists
only because the hyperparameters wrap the env with :class:`sb3_cfql.common.env_util.IsSuccessWrapper`. Pixel tasks are
not in the zoo files: rl-zoo consumes the ``frame_stack`` key itself (a ``VecFrameStack``, not the stacking
of the offline buffer). Confounders, generated datasets, the paper's tables and Ray sweeps are in
:mod:`benchmarks.run` / :mod:`benchmarks.sweep`, which do not depend on rl-zoo3.
"""

from __future__ import annotations

import contextlib
import os
import runpy
import shutil
import sys
import tempfile
from typing import Iterator, List, Optional, Sequence

#: rl-zoo3 entry points this module runs.
COMMANDS = ("train", "enjoy", "record_video", "push_to_hub")


def register() -> List[str]:
    """Add every algorithm of ``sb3_cfql.ALGOS`` to rl-zoo3's algorithm registry (the dict that its scripts
    and the ``ExperimentManager`` read).

    :return: the names registered
    """
    try:
        import rl_zoo3
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError(
            "rl-zoo3 is not installed: install the 'bench' extra, pip install -e '.[bench]' in the "
            "repository's folder (or pip install rl-zoo3)"
        ) from exc
    import sb3_cfql

    rl_zoo3.ALGOS.update(sb3_cfql.ALGOS)
    return list(sb3_cfql.ALGOS)


@contextlib.contextmanager
def _argv(program: str, argv: Sequence[str]) -> Iterator[None]:
    """rl-zoo's scripts parse ``sys.argv``: set it for the call, restore it after."""
    saved = sys.argv
    sys.argv = [program, *argv]
    try:
        yield
    finally:
        sys.argv = saved


@contextlib.contextmanager
def _ffmpeg_on_path() -> Iterator[None]:
    """``push_to_hub`` converts its replay with the ``ffmpeg`` command: when none is on the PATH, put the
    binary that the ``imageio-ffmpeg`` wheel ships there, for the call."""
    if shutil.which("ffmpeg") is not None:
        yield
        return
    try:
        import imageio_ffmpeg
    except ImportError:
        yield
        return
    saved = os.environ.get("PATH", "")
    with tempfile.TemporaryDirectory() as folder:
        os.symlink(imageio_ffmpeg.get_ffmpeg_exe(), os.path.join(folder, "ffmpeg"))
        os.environ["PATH"] = folder + os.pathsep + saved
        try:
            yield
        finally:
            os.environ["PATH"] = saved


def _hub_compat() -> None:
    """rl-zoo3 2.9's ``push_to_hub`` imports ``generate_metadata`` from ``huggingface_sb3.push_to_hub``, which
    sb3-team-hf-integration 3.2 (the only version its bound allows on the index) renamed
    ``_generate_metadata`` and made return a ``ModelCardData``. Give the old name back, returning the dict that
    rl-zoo3 passes to ``metadata_save``."""
    import importlib

    try:  # the module (the package's attribute of that name is the function push_to_hub)
        hf_push = importlib.import_module("huggingface_sb3.push_to_hub")
    except ImportError:  # pragma: no cover - rl-zoo3 itself needs it
        return
    if not hasattr(hf_push, "generate_metadata") and hasattr(hf_push, "_generate_metadata"):

        def generate_metadata(model_name: str, env_id: str, mean_reward: float, std_reward: float) -> dict:
            return hf_push._generate_metadata(model_name, env_id, mean_reward, std_reward).to_dict()

        hf_push.generate_metadata = generate_metadata


def run(command: str, argv: Sequence[str] = ()) -> None:
    """Run one rl-zoo3 entry point with this package's algorithms registered.

    :param command: one of ``COMMANDS``
    :param argv: its command-line arguments (as after ``python -m rl_zoo3.<command>``)
    """
    if command not in COMMANDS:
        raise ValueError(f"unknown command {command!r}; expected one of {', '.join(COMMANDS)}")
    os.environ.setdefault("MUJOCO_GL", "egl")
    import ogbench  # noqa: F401  (registers the OGBench env ids with gymnasium)

    register()
    with _argv(f"rl_zoo3 {command}", argv):
        if command == "train":
            import rl_zoo3.train

            rl_zoo3.train.train()
        elif command == "enjoy":
            import rl_zoo3.enjoy

            rl_zoo3.enjoy.enjoy()
        else:  # these two are scripts: their work is under `if __name__ == "__main__"`
            if command == "push_to_hub":
                _hub_compat()
            with _ffmpeg_on_path():
                runpy.run_module(f"rl_zoo3.{command}", run_name="__main__", alter_sys=False)


def main(argv: Optional[List[str]] = None) -> None:
    """``python -m benchmarks.zoo [train|enjoy|record_video|push_to_hub] ARGS``; without a command, ``train``."""
    args = list(sys.argv[1:] if argv is None else argv)
    command = "train"
    if args and args[0] in COMMANDS:
        command = args.pop(0)
    run(command, args)


def cli(argv: Optional[Sequence[str]] = None) -> int:
    """``python -m benchmarks.zoo``: :func:`main` with a user's errors as one ``error:`` line and exit status 2
    (:func:`sb3_cfql.data.cli.run_cli`)."""
    from sb3_cfql.data.cli import run_cli

    return run_cli(main, "python -m benchmarks.zoo", argv, errors=(ImportError,))


if __name__ == "__main__":
    sys.exit(cli())
