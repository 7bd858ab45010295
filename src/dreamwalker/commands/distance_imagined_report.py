"""``dreamwalker experiments distance-imagined``: F_d before and after its second training phase,
on val_unseen graphs grown with real and with partly imagined observations.

The adapter: the graphs, the scores and the page are ``experiments.distance_imagined_page``;
the command runs it with progress bars on the terminal.
"""

from __future__ import annotations

from functools import partial

from rich.console import Console

from ..experiments import distance_imagined_page
from .progress import RichProgress

run_distance_imagined_report = partial(
    distance_imagined_page.run_distance_imagined_report, progress=RichProgress(Console())
)
"""``experiments.distance_imagined_page.run_distance_imagined_report`` (the same keyword arguments), reporting on the
terminal."""

__all__ = ["run_distance_imagined_report"]
