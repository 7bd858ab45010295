"""The package's layering, read from the source with ``ast``.

The layers, lowest first: ``world`` -> ``data`` -> ``perception`` -> ``world_model`` -> ``planning``
-> ``evaluation``; ``training`` sits beside ``evaluation`` and serves the commands. Two rules hold:

1. no import circle among ``dreamwalker`` modules. Every import counts: those inside functions
   (a circle broken only by a lazy import is still two modules that each need the other), those
   under ``if TYPE_CHECKING:`` (a module that needs another's types for its signatures depends on
   it), and a package's ``__init__`` for a module outside the package that imports from it.
2. ``world`` reaches nothing above it, not even through a top-level module (``protocols``,
   ``parallel``, ...); ``perception``, ``world_model``, ``planning`` and ``evaluation`` reach no
   ``training`` module, directly or through others; and no layer below the command line
   (``world`` up to ``evaluation`` and ``training``) reaches ``commands``, ``cli``,
   ``visualization`` or ``experiments``.

Nothing is imported or run: the test reads the files, so it also sees imports on paths no test
takes. The allow-lists name the known exceptions that other branches are removing, each with
why; an entry that no longer matches fails the test, so the lists can only shrink.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = "dreamwalker"
SOURCE_ROOT = Path(__file__).resolve().parent.parent / "src"

# Layers that ``world`` must not import (everything above it, and training).
ABOVE_WORLD = (
    "data",
    "perception",
    "world_model",
    "planning",
    "evaluation",
    "training",
    "commands",
    "visualization",
    "experiments",
)
# Layers that must not import ``training``.
NO_TRAINING = ("perception", "world_model", "planning", "evaluation")
# What only the command line may use: the library never imports its adapters, and the pictures
# and results pages are drawn from it, never the other way round.
TOP_LAYERS = ("commands", "cli", "visualization", "experiments")
NOT_TOP = ("world", "data", "perception", "world_model", "planning", "evaluation", "training")

# Circles (the modules of one strongly connected component, sorted) known and being fixed on other
# branches. Shrink at merge.
ALLOWED_CIRCLES: dict[tuple[str, ...], str] = {}

# Layer breaks (importer, module reached) known and being fixed on other branches. Shrink at merge.
# (``config`` imports the training modules for their config dataclasses, but nothing in a layer
# imports ``config``, so that is no break of these rules.)
ALLOWED_LAYER_BREAKS: dict[tuple[str, str], str] = {}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SOURCE_ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _package_of(module: str, path: Path) -> str:
    """The package a relative import in ``module`` (at ``path``) is relative to."""
    return module if path.name == "__init__.py" else module.rpartition(".")[0]


def package_modules() -> dict[str, Path]:
    """Every module of the package: dotted name -> file."""
    return {_module_name(path): path for path in sorted((SOURCE_ROOT / PACKAGE).rglob("*.py"))}


def _resolve(node: ast.ImportFrom, module: str, path: Path) -> str:
    if node.level == 0:
        return node.module or ""
    base = _package_of(module, path).split(".")
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imported_modules(module: str, path: Path, known: set[str]) -> set[str]:
    """The package modules ``module`` imports anywhere in its file (function bodies included).

    ``from a.b import c`` names the module ``a.b.c`` when that is a module, else ``a.b``. Imports
    under ``if TYPE_CHECKING:`` count too: a module that needs another's types for its signatures
    depends on it as much as one that calls it.
    """
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(node, module, path)
            for alias in node.names:
                submodule = f"{target}.{alias.name}"
                found.add(submodule if submodule in known else target)
    found = {name for name in found if name in known}
    return {name for name in found | _packages_run(module, found, known) if name != module}


def _packages_run(module: str, imported: set[str], known: set[str]) -> set[str]:
    """The packages whose ``__init__`` importing ``imported`` runs, less those ``module`` is in.

    ``import a.b.c`` runs ``a/b/__init__.py`` first: a module outside ``a.b`` that imports
    ``a.b.c`` depends on everything that ``__init__`` imports. Inside ``a.b`` the package is
    already being set up, so its ``__init__`` is no dependency there.
    """
    own = {module.rsplit(".", depth)[0] for depth in range(module.count(".") + 1)}
    packages = set()
    for name in imported:
        parts = name.split(".")
        packages.update(".".join(parts[:end]) for end in range(1, len(parts)))
    return {package for package in packages if package in known and package not in own}


def import_graph() -> dict[str, set[str]]:
    """Module -> the package modules it imports."""
    modules = package_modules()
    known = set(modules)
    return {name: imported_modules(name, path, known) for name, path in modules.items()}


def circles(graph: dict[str, set[str]]) -> list[tuple[str, ...]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[tuple[str, ...]] = []

    def visit(start: str) -> None:
        # Iterative, so a deep chain cannot hit the recursion limit.
        work = [(start, iter(sorted(graph[start])))]
        index[start] = low[start] = len(index)
        stack.append(start)
        on_stack.add(start)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph[child]))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(tuple(sorted(component)))

    for name in sorted(graph):
        if name not in index:
            visit(name)
    return sorted(found)


def _layer(module: str) -> str:
    """``world`` for ``dreamwalker.world.env``; ``""`` for top-level modules and packages."""
    parts = module.split(".")
    if module == f"{PACKAGE}.cli":
        return "cli"
    return parts[1] if len(parts) > 2 else ""


def reached(graph: dict[str, set[str]], start: str) -> dict[str, str]:
    """Every module ``start`` imports directly or through others -> the module that imports it
    on one shortest such chain (for the error message)."""
    via = {start: ""}
    frontier = [start]
    while frontier:
        following = []
        for module in frontier:
            for target in sorted(graph[module]):
                if target not in via:
                    via[target] = module
                    following.append(target)
        frontier = following
    del via[start]
    return via


def chain(via: dict[str, str], start: str, end: str) -> str:
    """``start -> ... -> end`` along ``via`` (from ``reached(graph, start)``)."""
    links = [end]
    while links[-1] != start and via.get(links[-1]):
        links.append(via[links[-1]])
    if links[-1] != start:
        links.append(start)
    return " -> ".join(reversed(links))


def _forbidden(importer: str, target: str) -> bool:
    if _layer(importer) == "world" and _layer(target) in ABOVE_WORLD:
        return True
    if _layer(importer) in NOT_TOP and _layer(target) in TOP_LAYERS:
        return True
    return _layer(importer) in NO_TRAINING and _layer(target) == "training"


def layer_breaks(graph: dict[str, set[str]]) -> dict[tuple[str, str], str]:
    """(importer, forbidden module it reaches) -> the import chain, for every break of rule 2."""
    breaks = {}
    for importer in sorted(graph):
        if _layer(importer) not in ("world", *NO_TRAINING, *NOT_TOP):
            continue
        via = reached(graph, importer)
        for target in via:
            if _forbidden(importer, target):
                breaks[(importer, target)] = chain(via, importer, target)
    return breaks


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return import_graph()


def _read_tree(root, files: dict[str, str]) -> dict[str, set[str]]:
    """The import graph of a made-up package ``pkg`` with ``files`` (relative path -> source)."""
    for relative, source in files.items():
        path = root / relative
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(source)
    names = {
        ".".join(Path(relative).with_suffix("").parts).removesuffix(".__init__"): root / relative
        for relative in files
    }
    return {name: imported_modules(name, path, set(names)) for name, path in names.items()}


def test_the_reader_sees_lazy_type_only_relative_and_package_imports(tmp_path):
    graph = _read_tree(
        tmp_path,
        {
            "pkg/__init__.py": "",
            "pkg/a.py": "def f():\n    from . import b\n    return b\n",
            "pkg/b.py": "from .a import f\nimport pkg.c\n",
            "pkg/c.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .sub.d import D\n",
            "pkg/sub/__init__.py": "from .d import D\n",
            "pkg/sub/d.py": "from ..c import C\nfrom . import e\n",
            "pkg/sub/e.py": "import numpy\n",
        },
    )
    assert graph == {
        "pkg": set(),
        "pkg.a": {"pkg.b"},
        "pkg.b": {"pkg.a", "pkg.c"},
        "pkg.c": {"pkg.sub", "pkg.sub.d"},  # its package's __init__ runs first
        "pkg.sub": {"pkg.sub.d"},
        "pkg.sub.d": {"pkg.c", "pkg.sub.e"},  # not pkg.sub: it is already being set up
        "pkg.sub.e": set(),
    }
    assert circles(graph) == [("pkg.a", "pkg.b"), ("pkg.c", "pkg.sub", "pkg.sub.d")]


def test_a_break_through_a_top_level_module_is_found_with_its_chain():
    graph = {
        "dreamwalker.helpers": {"dreamwalker.data.schema"},
        "dreamwalker.world.env": {"dreamwalker.helpers", "dreamwalker.world.scene"},
        "dreamwalker.world.scene": set(),
        "dreamwalker.data.schema": set(),
        "dreamwalker.planning.mcts": {"dreamwalker.training.loop"},
        "dreamwalker.training.loop": {"dreamwalker.world.scene"},
    }
    assert layer_breaks(graph) == {
        ("dreamwalker.planning.mcts", "dreamwalker.training.loop"): (
            "dreamwalker.planning.mcts -> dreamwalker.training.loop"
        ),
        ("dreamwalker.world.env", "dreamwalker.data.schema"): (
            "dreamwalker.world.env -> dreamwalker.helpers -> dreamwalker.data.schema"
        ),
    }


def test_the_graph_covers_the_package(graph):
    assert len(graph) > 100
    assert "dreamwalker.world.navigation_config" in graph["dreamwalker.world.navigation"]
    assert "dreamwalker.evaluation.runner" in graph["dreamwalker.evaluation"]


def test_no_import_circles(graph):
    found = circles(graph)
    unexpected = [circle for circle in found if circle not in ALLOWED_CIRCLES]
    assert not unexpected, "import circles:\n" + "\n".join(" <-> ".join(c) for c in unexpected)
    stale = [circle for circle in ALLOWED_CIRCLES if circle not in found]
    assert not stale, f"allow-listed circles that are gone (remove them from the list): {stale}"


def test_layer_rules(graph):
    found = layer_breaks(graph)
    unexpected = [path for pair, path in found.items() if pair not in ALLOWED_LAYER_BREAKS]
    assert not unexpected, "layer breaks:\n" + "\n".join(unexpected)
    stale = [pair for pair in ALLOWED_LAYER_BREAKS if pair not in found]
    assert not stale, f"allow-listed breaks that are gone (remove them from the list): {stale}"
