"""Lazy exports of a package: its public names, each imported from its module on first use (PEP 562).

The layers' ``__init__`` modules (``sb3_cfql.data``, ``sb3_cfql.common``) list their public API this way, so
that importing a package stays cheap and ``python -m`` of one of its modules runs that module once.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable, Dict, List, Mapping, MutableMapping, Tuple

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, exports: Mapping[str, str], namespace: MutableMapping[str, Any]
) -> Tuple[Callable[[str], Any], Callable[[], List[str]]]:
    """The ``__getattr__`` and ``__dir__`` of a package whose names are imported on first use.

    :param package: the package's ``__name__`` (for the error message)
    :param exports: exported name -> the module that defines it
    :param namespace: the package's ``globals()``: a name imported once is kept there
    :return: ``(__getattr__, __dir__)``
    """
    table: Dict[str, str] = dict(exports)

    def __getattr__(name: str) -> Any:
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        namespace[name] = value
        return value

    def __dir__() -> List[str]:
        return sorted(set(namespace) | set(table))

    return __getattr__, __dir__
