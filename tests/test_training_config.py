"""The presets' values are pinned: ``tests/golden/preset_NAME.json`` is ``preset(NAME).to_json()``
as the code gave it before the training configs moved into ``training.configs``; a preset that
changes must change its golden file in the same commit, on purpose."""

from __future__ import annotations

from pathlib import Path

import pytest

from dreamwalker.config import PRESETS, preset

GOLDEN = Path(__file__).parent / "golden"


@pytest.mark.parametrize("name", PRESETS)
def test_presets_give_their_recorded_values(name):
    recorded = (GOLDEN / f"preset_{name}.json").read_text()
    assert preset(name).to_json() + "\n" == recorded
