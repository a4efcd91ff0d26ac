"""The package's algorithm classes, as the common layer sees them.

The checks of ``common/`` need to know every algorithm of the package: which algorithm a saved policy class
belongs to (:mod:`sb3_cfql.common.save_util`), and whether a policy class is another algorithm's
(:mod:`sb3_cfql.common.validation`). The algorithms sit above ``common/``, so ``common/`` does not import them:
:mod:`sb3_cfql.registry` declares them here when it is imported, and the package's ``__init__`` imports the
registry, so any import of ``sb3_cfql`` (or of one of its modules) has declared them before user code runs.
"""

from __future__ import annotations

from typing import Iterable, Tuple

__all__ = ["declare_algorithms", "package_algorithms"]

_ALGORITHMS: Tuple[type, ...] = ()


def declare_algorithms(classes: Iterable[type]) -> None:
    """Set the package's algorithm classes (called once, by :mod:`sb3_cfql.registry`).

    :param classes: the classes, in the registry's order
    """
    global _ALGORITHMS
    _ALGORITHMS = tuple(classes)


def package_algorithms() -> Tuple[type, ...]:
    """The algorithm classes that :func:`declare_algorithms` set, in the registry's order."""
    return _ALGORITHMS
