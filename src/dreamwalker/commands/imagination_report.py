"""``dreamwalker experiments imagination``: fidelity of the imagined panoramas against the
prediction step (the paper's Fig. 5), as a table, a plot and pictures.

The adapter: the rendering, the scores and the page are ``experiments.imagination_page``; this
prints what goes and what was written.
"""

from __future__ import annotations

from pathlib import Path

from rich.console import Console

from ..experiments import imagination_page
from .progress import RichProgress


def run_imagination_report(
    *,
    data: Path,
    preset: str,
    split: str,
    synthesizer: Path | None,
    out: Path,
    images: Path,
    max_steps: int = 6,
    max_paths: int | None = None,
    example_path: int = 0,
) -> dict:
    """``experiments.imagination_page.run_imagination_report``, saying what goes and what was
    written; return the scores."""
    console = Console()
    result = imagination_page.run_imagination_report(
        data=data,
        preset=preset,
        split=split,
        synthesizer=synthesizer,
        out=out,
        images=images,
        max_steps=max_steps,
        max_paths=max_paths,
        example_path=example_path,
        progress=RichProgress(console),
    )
    console.print(f"wrote {out}, {out.with_suffix('.json')} and pictures in {images}")
    return result


__all__ = ["run_imagination_report"]
