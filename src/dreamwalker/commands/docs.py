"""``dreamwalker docs``: regenerate the tables in ``docs/`` from the code and from data.

``docs/world_tables.md`` comes from the semantic-class and room-type tables; with ``--data``,
``docs/benchmark.md`` gets the statistics of each split of a generated benchmark (and of a real
R2R-CE split with ``--real``), and how many of each split's instruction words the ``F_d`` that
reads them does not know (the one the preset's agent plans with, or ``--distance``): the files' own
vocabularies cover their own words, so their unknown-token counts cannot say that. Nothing in
these files is typed by hand.

The pages are ``experiments.docs_tables``; this adapter finds the ``F_d`` vocabulary and writes
them.
"""

from __future__ import annotations

from pathlib import Path

from ..experiments.docs_tables import benchmark_markdown, world_tables_markdown
from ..paths import ensure_output_dirs


def run_docs(
    *,
    out: Path,
    data: Path | None,
    real: Path | None = None,
    preset: str = "cpu",
    distance: str | Path | None = None,
) -> list[Path]:
    """Write the generated pages to ``out``; returns their paths. Unknown words are counted
    against ``distance`` (default: the ``F_d`` the agent of ``preset`` plans with); a checkpoint that cannot
    be read is a ``CheckpointError`` naming it."""
    ensure_output_dirs(out)  # fail in one line before any work
    from .data_check import reader_vocabulary

    out.mkdir(parents=True, exist_ok=True)
    written = [out / "world_tables.md"]
    written[0].write_text(world_tables_markdown())
    if data is not None:
        target = out / "benchmark.md"
        reader = reader_vocabulary(distance, preset)
        target.write_text(benchmark_markdown(Path(data), real, reader))
        written.append(target)
    return written


__all__ = ["run_docs"]
