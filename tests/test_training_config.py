"""The presets' values are pinned: ``tests/golden/preset_NAME.json`` is ``preset(NAME).to_json()``
as the code gave it before the training configs moved into ``training_configs``; a preset that
changes must change its golden file in the same commit, on purpose. Building a config loads no
training code, and the inference packages import none."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from dreamwalker.config import PRESETS, preset

GOLDEN = Path(__file__).parent / "golden"


@pytest.mark.parametrize("name", PRESETS)
def test_presets_give_their_recorded_values(name):
    recorded = (GOLDEN / f"preset_{name}.json").read_text()
    assert preset(name).to_json() + "\n" == recorded


def test_building_a_config_loads_no_training_code():
    """``dreamwalker eval`` builds a ``Config``; that must load no module of ``training``."""
    code = (
        "import sys\n"
        "from dreamwalker.config import preset\n"
        "preset('cpu'); preset('paper'); preset('test')\n"
        "print(','.join(sorted(m for m in sys.modules if m.split('.')[:2] == ['dreamwalker', 'training'])))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    loaded = set(filter(None, out.stdout.strip().split(",")))
    assert not loaded, loaded


# The layer rule that planning, world_model, perception and evaluation import no training code
# is tests/test_layering.py's.
