"""Markdown result tables in the paper's column order: NE, TL, SR, OR, SPL (then nDTW, SDTW,
steps).

Rows are aggregate dicts as ``metrics.aggregate`` returns them (fractions for sr/osr/spl); the
table shows SR, OR and SPL in percent, NE and TL in metres, nDTW and SDTW as fractions.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Column:
    """One table column: the aggregate ``key``, its ``header``, whether the value (a fraction) is
    shown in ``percent``, and the number of ``digits`` after the decimal point."""

    key: str
    header: str
    percent: bool = False
    digits: int = 2


DEFAULT_COLUMNS: tuple[Column, ...] = (
    Column("ne", "NE↓"),
    Column("tl", "TL"),
    Column("sr", "SR↑", percent=True, digits=1),
    Column("osr", "OR↑", percent=True, digits=1),
    Column("spl", "SPL↑", percent=True, digits=1),
    Column("ndtw", "nDTW↑", digits=3),
    Column("sdtw", "SDTW↑", digits=3),
    Column("steps", "Steps", digits=1),
)


def format_value(value: float | None, column: Column) -> str:
    """One cell's text; missing or NaN values show as an en dash."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    shown = 100.0 * float(value) if column.percent else float(value)
    return f"{shown:.{column.digits}f}"


def results_table_markdown(
    rows: Mapping[str, Mapping[str, float]],
    columns: Sequence[Column] = DEFAULT_COLUMNS,
    name_header: str = "Agent",
) -> str:
    """A GitHub-flavoured markdown table, one row per entry of ``rows`` (name → aggregate dict),
    in the order given. Ends with a newline."""
    header = [name_header, *(c.header for c in columns)]
    align = ["---", *("---:" for _ in columns)]
    lines = [_markdown_row(header), _markdown_row(align)]
    for name, values in rows.items():
        cells = [str(name), *(format_value(values.get(c.key), c) for c in columns)]
        lines.append(_markdown_row(cells))
    return "\n".join(lines) + "\n"


def _markdown_row(cells: Sequence[str]) -> str:
    """``| a | b |`` with pipes in a cell escaped."""
    return "| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |"
