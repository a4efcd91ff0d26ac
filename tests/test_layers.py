"""The package's layers (docs/architecture.md), checked on its source: every import statement of every module,
at module level or inside a function, except those under ``if TYPE_CHECKING:`` (they run only for type checkers).

- ``data/`` is the bottom layer, then ``common/``, then the algorithm packages, then ``registry.py``, then the
  package's ``__init__`` and ``demo.py``; ``benchmarks/`` sits on top and nothing in the package imports it.
  An import may go down or stay in its layer, never up.
- The algorithm packages import nothing from each other (what two share lives in ``common/``).
- The module graph has no cycle, function-local imports included.
- No module imports another module's private (``_name``) names.
- Each subpackage and the package itself export a curated ``__all__`` whose names all resolve, and the top
  level exports no policy.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path
from typing import Dict, List, Optional, Set, Tuple

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "sb3_cfql"
ALGORITHM_PACKAGES = ("cfql", "fbrac", "ifql", "iql", "iqn", "rebrac", "value_flows")


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES: Dict[str, Path] = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}
BENCHMARKS: Dict[str, Path] = {_module_name(p): p for p in sorted((ROOT / "benchmarks").glob("*.py"))}


def _type_checking_nodes(tree: ast.AST) -> Set[int]:
    ids: Set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            ids.update(id(child) for child in ast.walk(node))
    return ids


def _target(importer: str, node: ast.ImportFrom) -> str:
    if not node.level:
        return node.module or ""
    parts = importer.split(".")
    if MODULES.get(importer, Path()).name != "__init__.py":
        parts = parts[:-1]
    parts = parts[: len(parts) - (node.level - 1)]
    return ".".join(parts + ([node.module] if node.module else []))


def _owning_module(name: str, known: Dict[str, Path]) -> Optional[str]:
    while name:
        if name in known:
            return name
        name = name.rpartition(".")[0]
    return None


def imports_of(module: str, path: Path, known: Dict[str, Path]) -> List[Tuple[str, Optional[str], int]]:
    """``(imported module, imported name or None, line)`` of every import in ``path`` that names a module of
    ``known``, TYPE_CHECKING blocks left out."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    skip = _type_checking_nodes(tree)
    found = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for alias in node.names:
                owner = _owning_module(alias.name, known)
                if owner is not None and owner != module:
                    found.append((owner, None, node.lineno))
        elif isinstance(node, ast.ImportFrom):
            target = _target(module, node)
            for alias in node.names:
                full = f"{target}.{alias.name}"
                if full in known:  # ``from package import module``
                    if full != module:
                        found.append((full, None, node.lineno))
                    continue
                owner = _owning_module(target, known)
                if owner is not None and owner != module:
                    found.append((owner, alias.name, node.lineno))
    return found


GRAPH = {module: imports_of(module, path, MODULES) for module, path in MODULES.items()}


def layer(module: str) -> Tuple[int, str]:
    """``(rank, layer name)``: an import must not go to a higher rank."""
    parts = module.split(".")
    if module == "sb3_cfql.version":
        return -1, "version"
    if len(parts) > 1 and parts[1] == "data":
        return 0, "data"
    if len(parts) > 1 and parts[1] == "common":
        return 1, "common"
    if len(parts) > 1 and parts[1] in ALGORITHM_PACKAGES:
        return 2, parts[1]
    if module == "sb3_cfql.registry":
        return 3, "registry"
    return 4, "top"  # sb3_cfql/__init__.py, demo.py


def test_the_layer_table_knows_every_module():
    unknown = [m for m in MODULES if layer(m)[1] == "top" and m not in ("sb3_cfql", "sb3_cfql.demo")]
    assert not unknown, f"modules of no layer (add them to tests/test_layers.py and docs/architecture.md): {unknown}"
    assert sorted(p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()) == sorted(
        ("common", "data") + ALGORITHM_PACKAGES
    )


def imports_where(keep) -> List[str]:
    """``FILE:LINE: layer imports module (layer)`` for every import ``keep(from_layer, to_layer)`` selects."""
    found = []
    for module, edges in GRAPH.items():
        for target, _, line in edges:
            if keep(layer(module), layer(target)):
                found.append(
                    f"{MODULES[module].relative_to(ROOT)}:{line}: {layer(module)[1]} imports {target} ({layer(target)[1]})"
                )
    return found


def test_imports_never_go_up_a_layer():
    upward = imports_where(lambda src, dst: dst[0] > src[0])
    assert not upward, "\n".join(upward)


def test_algorithms_import_nothing_from_each_other():
    crossing = imports_where(lambda src, dst: src[0] == dst[0] == 2 and src[1] != dst[1])
    assert not crossing, "\n".join(crossing)


def find_cycle(graph: Dict[str, List[str]]) -> Optional[List[str]]:
    """One cycle of ``graph`` (its modules in order, the first repeated at the end), or None."""
    state: Dict[str, int] = {}  # 1: on the current path, 2: done
    path: List[str] = []

    def visit(node: str) -> Optional[List[str]]:
        state[node] = 1
        path.append(node)
        for nxt in graph.get(node, []):
            if state.get(nxt) == 1:
                return path[path.index(nxt) :] + [nxt]
            if nxt not in state:
                cycle = visit(nxt)
                if cycle:
                    return cycle
        path.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            cycle = visit(node)
            if cycle:
                return cycle
    return None


def test_find_cycle_finds_one():
    assert find_cycle({"a": ["b"], "b": ["c"], "c": ["a"]}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": ["b"], "b": ["c"], "c": []}) is None


def test_the_module_graph_has_no_cycle():
    graph = {module: sorted({target for target, _, _ in edges}) for module, edges in GRAPH.items()}
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_no_module_imports_another_modules_private_names():
    found = []
    for known, modules in ((MODULES, MODULES), ({**MODULES, **BENCHMARKS}, BENCHMARKS)):
        for module, path in modules.items():
            for target, name, line in imports_of(module, path, known):
                if name and name.startswith("_") and not name.startswith("__"):
                    found.append(f"{path.relative_to(ROOT)}:{line}: {target}.{name}")
    assert not found, "\n".join(found)


def test_the_package_never_imports_the_benchmarks():
    found = [
        f"{MODULES[m].relative_to(ROOT)}:{line}"
        for m, path in MODULES.items()
        for target, _, line in imports_of(m, path, {**MODULES, **BENCHMARKS})
        if target.split(".")[0] == "benchmarks"
    ]
    assert not found, found


def _literal_all(path: Path) -> Optional[List[str]]:
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            return list(ast.literal_eval(node.value))
    return None


@pytest.mark.parametrize(
    "package", ["sb3_cfql", "sb3_cfql.common", "sb3_cfql.data"] + [f"sb3_cfql.{a}" for a in ALGORITHM_PACKAGES]
)
def test_each_package_exports_a_curated_all(package):
    names = _literal_all(MODULES[package])
    assert names, f"{package} has no literal __all__"
    assert len(names) == len(set(names)), f"{package}.__all__ repeats a name"
    module = importlib.import_module(package)
    for name in names:
        assert getattr(module, name) is not None, f"{package}.{name}"
    assert not hasattr(module, "no_such_name")


def test_the_top_level_exports_no_policy():
    from stable_baselines3.common.policies import BasePolicy

    import sb3_cfql

    policies = [
        n
        for n in sb3_cfql.__all__
        if isinstance(getattr(sb3_cfql, n), type) and issubclass(getattr(sb3_cfql, n), BasePolicy)
    ]
    assert not policies and not hasattr(sb3_cfql, "MlpPolicy"), policies


def test_the_lazy_exports_name_their_modules_truly():
    """Each lazily exported name is defined by the module the table names (not merely re-exported there)."""
    for package in ("sb3_cfql.common", "sb3_cfql.data"):
        module = importlib.import_module(package)
        for name, source in module._EXPORTS.items():  # the package's own table
            value = getattr(importlib.import_module(source), name)
            assert getattr(value, "__module__", source) == source, f"{package}.{name}: defined in {value.__module__}"
        assert sorted(module._EXPORTS) == sorted(module.__all__)
