"""The presets' values are pinned: ``tests/golden/preset_NAME.json`` is ``preset(NAME).to_json()``
as the code gave it before the training configs moved into ``training.configs``; a preset that
changes must change its golden file in the same commit, on purpose. Building a config loads no
training code, and the inference packages import none."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import dreamwalker
from dreamwalker.config import PRESETS, preset

GOLDEN = Path(__file__).parent / "golden"


@pytest.mark.parametrize("name", PRESETS)
def test_presets_give_their_recorded_values(name):
    recorded = (GOLDEN / f"preset_{name}.json").read_text()
    assert preset(name).to_json() + "\n" == recorded


def test_building_a_config_loads_no_training_code():
    """``dreamwalker eval`` builds a ``Config``; that must load the training configs only."""
    code = (
        "import sys\n"
        "from dreamwalker.config import preset\n"
        "preset('cpu'); preset('paper'); preset('test')\n"
        "print(','.join(sorted(m for m in sys.modules if m.startswith('dreamwalker.training'))))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = set(filter(None, out.stdout.strip().split(",")))
    assert loaded <= {"dreamwalker.training", "dreamwalker.training.configs"}, loaded


# Another change moves this file's PanoramaStore import out of training/; until it lands the
# rule has this one known exception.
KNOWN_EXCEPTIONS = {"evaluation/imagination_fidelity.py"}


def _imports_training(tree: ast.AST, package: str) -> bool:
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            name = node.module or ""
            absolute = name if node.level == 0 else f"dreamwalker.{package}.{name}"
            if node.level == 2 and name.split(".")[0] == "training":
                return True
            if node.level == 0 and absolute.startswith("dreamwalker.training"):
                return True
        if isinstance(node, ast.Import):
            if any(a.name.startswith("dreamwalker.training") for a in node.names):
                return True
    return False


def test_inference_packages_import_no_training_code():
    source = Path(dreamwalker.__file__).parent
    offenders = []
    for package in ("planning", "world_model", "perception", "evaluation"):
        for path in sorted((source / package).rglob("*.py")):
            name = str(path.relative_to(source))
            if name not in KNOWN_EXCEPTIONS and _imports_training(
                ast.parse(path.read_text()), package
            ):
                offenders.append(name)
    assert offenders == []
