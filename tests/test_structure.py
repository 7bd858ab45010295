"""The package's shape, read from the source: small modules, thin command adapters, and
typed configs instead of long parameter lists.

- no module is over ``MAX_MODULE_LINES`` lines;
- every module of ``commands/`` (the command line's adapters: parse, call one library
  function, print) is at most ``MAX_ADAPTER_LINES`` lines;
- no function or lambda outside ``cli/`` (whose Typer commands list their options) takes more
  than ``MAX_PARAMETERS`` parameters (``self`` and ``cls`` aside).
"""

from __future__ import annotations

import ast
from pathlib import Path

import dreamwalker

SOURCE = Path(dreamwalker.__file__).parent
MAX_MODULE_LINES = 600
MAX_ADAPTER_LINES = 150
MAX_PARAMETERS = 10


def _modules() -> list[Path]:
    return sorted(SOURCE.rglob("*.py"))


def _long_signatures(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            a = node.args
            names = [x.arg for x in a.posonlyargs + a.args + a.kwonlyargs]
            names += [x.arg for x in (a.vararg, a.kwarg) if x is not None]
            names = [n for n in names if n not in ("self", "cls")]
            if len(names) > MAX_PARAMETERS:
                name = getattr(node, "name", "lambda")
                found.append(f"{path.relative_to(SOURCE)}:{node.lineno} {name} ({len(names)})")
    return found


def test_the_package_is_read():
    assert len(_modules()) > 150


def test_no_module_is_over_the_line_limit():
    long = [
        f"{path.relative_to(SOURCE)} ({count})"
        for path in _modules()
        if (count := len(path.read_text().splitlines())) > MAX_MODULE_LINES
    ]
    assert long == []


def test_command_modules_are_thin_adapters():
    long = [
        f"{path.name} ({count})"
        for path in sorted((SOURCE / "commands").glob("*.py"))
        if (count := len(path.read_text().splitlines())) > MAX_ADAPTER_LINES
    ]
    assert long == []


def test_no_function_outside_the_cli_takes_a_long_parameter_list():
    outside = [path for path in _modules() if "cli" not in path.relative_to(SOURCE).parts]
    assert [hit for path in outside for hit in _long_signatures(path)] == []
