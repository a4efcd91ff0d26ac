"""CFQL and FQL inside rl-zoo3: its ``train.py`` with the two algorithms registered.

    pip install -e ".[bench]"      # rl-zoo3 is in the bench extra
    python -m benchmarks.zoo --algo cfql --env cube-single-singletask-task2-v0 \\
        -conf benchmarks/hyperparams/zoo_cfql.yml -n 1000000 --eval-freq 100000 --eval-episodes 50

Every rl-zoo3 option works (``--seed``, ``-f`` log folder, ``--eval-freq``, ``-params``, ...); the runs land
in rl-zoo's own layout (``logs/cfql/<env>_<id>/<env>.zip``, ``evaluations.npz``, ``<env>/config.yml``).

What this path is and is not: ``learn`` runs the offline updates (one per timestep) from the ``dataset``
named in the hyperparameters, so rl-zoo's loop, callbacks, checkpoints and saving work unchanged. Its
evaluation, however, is SB3's ``EvalCallback`` with ``deterministic=True`` (rl-zoo fixes it for non-Atari
envs): the one-step policy acts with zero noise, where the papers sample the noise (as
:mod:`benchmarks.run` does); and its success rate exists only because the hyperparameters wrap the env
with :class:`sb3_cfql.envs.IsSuccessWrapper`. Pixel tasks are not in the zoo files: rl-zoo consumes the
``frame_stack`` key itself (a ``VecFrameStack``, not the stacking of the offline buffer). Confounders, generated datasets, the paper's tables and Ray
sweeps are in :mod:`benchmarks.run` / :mod:`benchmarks.sweep`, which do not depend on rl-zoo3.
"""

from __future__ import annotations

import os
import sys
from typing import List, Optional

ZOO_ALGOS = ("cfql", "fql")


def register() -> None:
    """Add ``cfql`` and ``fql`` to rl-zoo3's algorithm registry (the dict ``train.py`` and the
    ``ExperimentManager`` read)."""
    try:
        import rl_zoo3
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise ImportError("rl-zoo3 is not installed: pip install 'sb3-cfql[bench]' (or pip install rl-zoo3)") from exc
    import sb3_cfql

    rl_zoo3.ALGOS["cfql"] = sb3_cfql.CFQL
    rl_zoo3.ALGOS["fql"] = sb3_cfql.FQL


def main(argv: Optional[List[str]] = None) -> None:
    os.environ.setdefault("MUJOCO_GL", "egl")
    import ogbench  # noqa: F401  (registers the OGBench env ids with gymnasium)

    register()
    import rl_zoo3.train

    if argv is None:
        rl_zoo3.train.train()
        return
    saved = sys.argv
    sys.argv = [saved[0], *argv]  # rl-zoo's train() parses sys.argv
    try:
        rl_zoo3.train.train()
    finally:
        sys.argv = saved


if __name__ == "__main__":
    main()
