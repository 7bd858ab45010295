"""A markdown list of claimed paired comparisons between finished runs, for generated pages
other than the paper's (``experiments distance``, ``experiments semantics``).

Each item is one claim ``row − reference`` of a metric (SR unless the pair names another) on
the same episodes with its house-bootstrap interval and verdict (``evaluation.paired``);
nothing in it is written without its number.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..evaluation.paired import compare_runs


@dataclass(frozen=True)
class ClaimedPair:
    """The claim ``metric(row) − metric(reference)`` is ``greater`` (or ``less``) than zero;
    ``row`` and ``reference`` name runs (keys of the folders given to ``paired_section``)."""

    row: str
    reference: str
    claim: str = "greater"
    metric: str = "sr"
    """``sr``, ``spl``, ``or`` or ``ne`` (``evaluation.paired.metric_key``)."""


def paired_section(
    pairs: Sequence[ClaimedPair], folders: Mapping[str, Path]
) -> tuple[str, list[dict[str, Any]]]:
    """The markdown list (one item per pair whose runs are both in ``folders``) and the same
    comparisons as plain JSON."""
    lines, records = [], []
    for pair in pairs:
        if pair.row not in folders or pair.reference not in folders:
            continue
        result = compare_runs(
            folders[pair.row], folders[pair.reference], metric=pair.metric, claim=pair.claim
        )
        lines.append(f"- {result.describe_claim(pair.row, pair.reference)}.")
        records.append({"row": pair.row, "reference": pair.reference, **result.to_dict()})
    return "\n".join(lines) + "\n", records


__all__ = ["ClaimedPair", "paired_section"]
