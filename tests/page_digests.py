"""The golden-actions check every results page test shares: the digests a page records are its
runs' own."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from dreamwalker.evaluation.results_file import actions_digest, load_results


def assert_page_digests(markdown: str, digests: Mapping[str, str], folders: Mapping[str, Path]):
    """Every run of ``folders`` (key → results folder) has its ``summary.json`` digest, which
    is its episodes' digest, in ``digests`` (the page's JSON) and in the markdown's last
    section; the page lists no other run."""
    assert set(digests) == set(folders)
    section = markdown.split("## Runs and their actions digests\n", 1)[1]
    assert "`dreamwalker verify runs/KEY`" in section and "## " not in section
    for key, folder in folders.items():
        summary = json.loads((folder / "summary.json").read_text())
        assert len(summary["actions_digest"]) == 16
        assert digests[key] == summary["actions_digest"] == actions_digest(load_results(folder))
        assert f"| `{key}` | `{digests[key]}` |" in section
    assert section.count("\n| `") == len(folders)
