"""``dreamwalker experiments distance-imagined``: F_d before and after its second training phase,
on val_unseen graphs grown with real and with partly imagined observations.

The adapter: the graphs, the scores and the page are ``experiments.distance_imagined_page``;
this shows the progress and prints the page.
"""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from ..experiments import distance_imagined_page
from .progress import RichProgress


def run_distance_imagined_report(
    *,
    data: Path,
    preset: str,
    before: Path | None,
    after: Path,
    synthesizer: Path | None,
    fraction: float,
    out: Path,
    runs: Path,
    workers: int,
) -> dict:
    """``experiments.distance_imagined_page.run_distance_imagined_report`` with progress bars,
    printing the page and what was written; return the results."""
    console = Console()
    result = distance_imagined_page.run_distance_imagined_report(
        data=data,
        preset=preset,
        before=before,
        after=after,
        synthesizer=synthesizer,
        fraction=fraction,
        out=out,
        runs=runs,
        workers=workers,
        progress=RichProgress(console),
    )
    console.print(out.read_text(encoding="utf-8"))
    console.print(f"wrote {out} and {out.with_suffix('.json')}")
    return result


__all__ = ["run_distance_imagined_report"]
