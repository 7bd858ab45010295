"""Golden actions on the results pages: each run's digest of its episodes' actions.

Every results folder's ``summary.json`` records ``actions_digest`` (16 hex digits,
``evaluation.results_file.actions_digest`` of its episode records). A results page lists the
digest of every run it shows, in its JSON beside each run and at the end of its markdown
(``digests_section``), so ``dreamwalker verify runs/KEY`` can say later whether a rerun still
takes the same actions.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

from ..evaluation.results_file import SUMMARY_JSON, actions_digest, load_results

TITLE = "## Runs and their actions digests\n"


def run_digest(folder: Path) -> str:
    """The actions digest of the finished run in ``folder``: the one its ``summary.json``
    recorded, or (for a folder written before summaries had one) the digest of its episode
    records. 16 hex digits."""
    path = Path(folder) / SUMMARY_JSON
    if path.is_file():
        recorded = json.loads(path.read_text(encoding="utf-8")).get("actions_digest")
        if recorded:
            return str(recorded)
    return actions_digest(load_results(Path(folder)))


def run_digests(folders: Mapping[str, Path]) -> dict[str, str]:
    """``run_digest`` of every folder, by run key (in the order given)."""
    return {key: run_digest(folder) for key, folder in folders.items()}


def digests_section(digests: Mapping[str, str]) -> str:
    """The page's last section: one table row per run key with its actions digest, and how to
    check one ("(no run finished yet)" when ``digests`` is empty). Ends with a newline."""
    lines = [
        TITLE,
        "The digest of each run's episodes' actions, as its `summary.json` records it: "
        "`dreamwalker verify runs/KEY` (runs: the command's `--runs` folder) recomputes the "
        "run and says whether the digest still matches.\n",
    ]
    if not digests:
        return "\n".join([*lines, "(no run finished yet)\n"])
    rows = ["| run | actions digest |", "|---|---|"]
    rows += [f"| `{key}` | `{digest}` |" for key, digest in digests.items()]
    return "\n".join([*lines, "\n".join(rows) + "\n"])


__all__ = ["digests_section", "run_digest", "run_digests"]
