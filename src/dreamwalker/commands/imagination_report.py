"""``dreamwalker experiments imagination``: fidelity of the imagined panoramas against the
prediction step (the paper's Fig. 5), as a table, a plot and pictures.

The adapter: the rendering, the scores and the page are ``experiments.imagination_page``; the
command runs it reporting on the terminal.
"""

from __future__ import annotations

from functools import partial

from rich.console import Console

from ..experiments import imagination_page
from .progress import RichProgress

run_imagination_report = partial(
    imagination_page.run_imagination_report, progress=RichProgress(Console())
)
"""``experiments.imagination_page.run_imagination_report`` (the same keyword arguments), reporting on the
terminal."""

__all__ = ["run_imagination_report"]
