"""``dreamwalker data check FILE``: validate an episode file and say what ``F_d`` will not read.

The words are counted against the vocabulary of the ``F_d`` that would read the file: the one
the agent of ``--preset`` plans with by default, or ``--distance CHECKPOINT`` (``checkpoint_kinds``
resolves either; only the card is read, not the weights). When that checkpoint cannot be read
the check still runs and says why the words were not counted.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..checkpoint_io import portable_name
from ..checkpoint_kinds import load_card, resolve
from ..data.check import CheckReport, ReaderVocabulary, check_file
from ..errors import CheckpointError
from ..planning.distance_model import card_vocabulary


def reader_vocabulary(
    distance: str | Path | None, preset: str, open_vocabulary: bool | None = None
) -> ReaderVocabulary:
    """The vocabulary of the ``F_d`` checkpoint ``distance`` (None: the one the agent of
    ``preset`` plans with), named ``F_d NAME`` after the checkpoint, with the GloVe words too
    when the checkpoint or the reader has the open vocabulary (``open_vocabulary``; None: as
    the preset's agent, ``agent.open_vocabulary``); a one-line ``CheckpointError`` naming the
    file when it is missing or its card has no usable vocabulary."""
    from ..config import preset as preset_config

    path = resolve("distance", distance or preset_config(preset).agent.checkpoints.distance, preset)
    card = load_card("distance", path)
    try:
        vocabulary = card_vocabulary(card)
    except ValueError as error:
        raise CheckpointError(f"{path}: {error}") from None
    text = ((card.get("config") or {}).get("text")) or {}
    if open_vocabulary is None:
        open_vocabulary = preset_config(preset).agent.open_vocabulary
    if text.get("open_vocabulary") or open_vocabulary:
        from ..perception.text import GloveWords, load_glove

        name = f"F_d {portable_name(path)} with the GloVe words (open vocabulary)"
        return ReaderVocabulary(name, vocabulary, GloveWords(load_glove()))
    return ReaderVocabulary(f"F_d {portable_name(path)}", vocabulary)


def run_data_check(
    path: Path,
    max_errors: int,
    preset: str = "cpu",
    distance: str | Path | None = None,
    open_vocabulary: bool | None = None,
) -> CheckReport:
    """``check_file`` of ``path`` with the coverage of its instructions by the vocabulary of
    ``distance`` (as ``reader_vocabulary``, ``open_vocabulary`` too); a checkpoint that cannot
    be read leaves the report's ``coverage_note`` saying so instead."""
    try:
        reader = reader_vocabulary(distance, preset, open_vocabulary)
    except CheckpointError as error:
        report = check_file(path, max_errors=max_errors)
        return replace(report, coverage_note=str(error)) if report.kind == "episodes" else report
    return check_file(path, max_errors=max_errors, reader=reader)


__all__ = ["reader_vocabulary", "run_data_check"]
