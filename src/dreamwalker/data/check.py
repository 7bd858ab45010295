"""``dreamwalker data check``: validate an R2R-CE episodes or ground-truth file and summarise it.

``check_file`` tells the two kinds apart by content (an object with ``episodes`` is an episodes
file; an object of objects is a ground-truth file), validates every episode independently and keeps
up to ``max_errors`` errors, and computes statistics over the episodes that are valid. Given the
vocabulary of the ``F_d`` that would read the file (``ReaderVocabulary``), it also counts the
instruction words that vocabulary lacks (``data.coverage``): the file's own vocabulary covers
its own words, so its ``unknown tokens`` say nothing about what ``F_d`` will read as ``<unk>``.
``format_report`` renders the result as plain text (no rich markup: field names such as
``goals[0]`` contain brackets).
"""

from __future__ import annotations

import math
import statistics
from collections import Counter
from collections.abc import Container, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

from dreamwalker.data.coverage import VocabularyCoverage, format_coverage, vocabulary_coverage
from dreamwalker.data.io import (
    parse_episode_list,
    parse_ground_truth_map,
    read_json,
    split_episode_file,
)
from dreamwalker.data.schema import UNK_INDEX, Episode, EpisodeSet, GroundTruth, Vocabulary
from dreamwalker.data.vocab import is_word, tokenize, vocabulary_from_dict
from dreamwalker.errors import EpisodeFormatError

DEFAULT_MAX_ERRORS = 20
TOP_SCENES = 10


class ReaderVocabulary(NamedTuple):
    """The vocabulary of the ``F_d`` that would read a file, and how to name it (the checkpoint,
    e.g. ``F_d distance_cpu``); ``open_words``: the words it reads beyond its vocabulary (the
    GloVe words, for an ``F_d`` with the open vocabulary), else None."""

    source: str
    vocabulary: Vocabulary
    open_words: Container[str] | None = None


@dataclass(frozen=True)
class NumberSummary:
    """Mean, median, minimum and maximum of a list of numbers."""

    count: int
    mean: float
    median: float
    minimum: float
    maximum: float


@dataclass(frozen=True)
class EpisodeStats:
    """Statistics of an episodes file.

    ``path_length`` is the straight-line length of the reference path (sum of its segments);
    ``instruction_words`` counts word tokens (punctuation left out); ``instruction_tokens`` counts
    the non-PAD ids of ``instruction_tokens``; ``unknown_tokens`` counts the UNK ids among them,
    against the file's own vocabulary.
    """

    episodes: int
    scenes: int
    top_scenes: tuple[tuple[str, int], ...]
    episodes_with_goals: int
    vocabulary_size: int | None
    path_viewpoints: NumberSummary | None
    geodesic_distance: NumberSummary | None
    path_length: NumberSummary | None
    instruction_words: NumberSummary | None
    distinct_words: int
    instruction_tokens: NumberSummary | None
    unknown_tokens: int


@dataclass(frozen=True)
class GroundTruthStats:
    """Statistics of a ground-truth file."""

    episodes: int
    actions: NumberSummary | None
    forward_steps: NumberSummary | None
    turns: NumberSummary | None


@dataclass(frozen=True)
class CheckReport:
    """What ``check_file`` found: the kind of file, its first errors (at most ``max_errors``
    of ``error_count``) and statistics of its valid part; ``coverage``, what the reader's
    vocabulary knows of the valid episodes' instructions, or ``coverage_note`` saying why it was
    not counted."""

    path: str
    kind: str  # "episodes", "ground_truth" or "unknown"
    errors: tuple[EpisodeFormatError, ...]
    error_count: int
    episode_stats: EpisodeStats | None = None
    ground_truth_stats: GroundTruthStats | None = None
    coverage: VocabularyCoverage | None = None
    coverage_note: str | None = None

    @property
    def ok(self) -> bool:
        """True when the file has no errors."""
        return self.error_count == 0

    @property
    def truncated(self) -> bool:
        """True when more errors were found than are kept."""
        return self.error_count > len(self.errors)


def check_file(
    path: str | Path, max_errors: int = DEFAULT_MAX_ERRORS, reader: ReaderVocabulary | None = None
) -> CheckReport:
    """Validate an R2R-CE episodes or ground-truth file and summarise it; never raises on a bad
    file (the errors are in the report). With ``reader``, an episodes file's report also has the
    ``coverage`` of its instructions by that vocabulary."""
    if max_errors < 1:
        raise ValueError(f"max_errors must be at least 1, got {max_errors}")
    name = str(path)
    try:
        data = read_json(path)
    except EpisodeFormatError as exc:
        return CheckReport(name, "unknown", (exc,), error_count=1)
    kind = detect_kind(data)
    if kind == "episodes":
        return _check_episodes(data, name, max_errors, reader)
    if kind == "ground_truth":
        return _check_ground_truth(data, name, max_errors)
    problem = "neither an episodes file (object with 'episodes') nor a ground-truth file"
    error = EpisodeFormatError(name, None, None, problem + " (object of episode id -> entry)")
    return CheckReport(name, "unknown", (error,), error_count=1)


def detect_kind(data: Any) -> str:
    """``episodes``, ``ground_truth`` or ``unknown`` from a decoded file's shape."""
    if isinstance(data, dict) and "episodes" in data:
        return "episodes"
    if isinstance(data, dict) and data and all(isinstance(v, dict) for v in data.values()):
        return "ground_truth"
    return "unknown"


def _check_episodes(
    data: Any, path: str, max_errors: int, reader: ReaderVocabulary | None
) -> CheckReport:
    """Validate an episodes file, collecting errors, and compute its statistics (and, with
    ``reader``, its coverage)."""
    errors: list[EpisodeFormatError] = []
    try:
        raw_episodes, raw_vocab = split_episode_file(data, path)
    except EpisodeFormatError as exc:
        errors.append(exc)
        raw_episodes, raw_vocab = data.get("episodes"), data.get("instruction_vocab")
    vocab = _vocabulary_or_error(raw_vocab, path, errors)
    num_vocab = None if vocab is None else vocab.num_vocab
    episodes, episode_errors = parse_episode_list(raw_episodes, path, num_vocab, None)
    errors.extend(episode_errors)
    stats = episode_stats(EpisodeSet(tuple(episodes), vocab))
    coverage = None
    if reader is not None:
        texts = (ep.instruction.instruction_text for ep in episodes)
        coverage = vocabulary_coverage(
            texts, reader.vocabulary, reader.source, open_words=reader.open_words
        )
    return _report(path, "episodes", errors, max_errors, episode_stats=stats, coverage=coverage)


def _vocabulary_or_error(
    raw: Any, path: str, errors: list[EpisodeFormatError]
) -> Vocabulary | None:
    """The file's vocabulary, or None (with the error appended) when it is absent or bad."""
    if raw is None:
        return None
    try:
        return vocabulary_from_dict(raw, path)
    except EpisodeFormatError as exc:
        errors.append(exc)
        return None


def _check_ground_truth(data: Any, path: str, max_errors: int) -> CheckReport:
    """Validate a ground-truth file, collecting errors, and compute its statistics."""
    entries, errors = parse_ground_truth_map(data, path, None)
    stats = ground_truth_stats(list(entries.values()))
    return _report(path, "ground_truth", errors, max_errors, ground_truth_stats=stats)


def _report(
    path: str, kind: str, errors: list[EpisodeFormatError], max_errors: int, **stats: Any
) -> CheckReport:
    """A CheckReport keeping the first ``max_errors`` errors and counting all."""
    return CheckReport(path, kind, tuple(errors[:max_errors]), len(errors), **stats)


def summarize(values: Sequence[float]) -> NumberSummary | None:
    """NumberSummary of ``values``, None when there are none."""
    if not values:
        return None
    return NumberSummary(
        count=len(values),
        mean=statistics.fmean(values),
        median=float(statistics.median(values)),
        minimum=float(min(values)),
        maximum=float(max(values)),
    )


def polyline_length(points: Sequence[Sequence[float]]) -> float:
    """The length of the straight segments joining ``points`` in order."""
    return sum(math.dist(a, b) for a, b in zip(points, points[1:], strict=False))


def episode_stats(episode_set: EpisodeSet) -> EpisodeStats:
    """Statistics of a set of (valid) episodes."""
    episodes = episode_set.episodes
    scenes = Counter(ep.scene_id for ep in episodes)
    top = sorted(scenes.items(), key=lambda item: (-item[1], item[0]))[:TOP_SCENES]
    paths = [ep.reference_path for ep in episodes if ep.reference_path is not None]
    geodesic = [ep.geodesic_distance for ep in episodes if ep.geodesic_distance is not None]
    words = [
        [t for t in tokenize(ep.instruction.instruction_text) if is_word(t)] for ep in episodes
    ]
    tokens = [_non_pad(ep) for ep in episodes]
    vocab = episode_set.vocab
    return EpisodeStats(
        episodes=len(episodes),
        scenes=len(scenes),
        top_scenes=tuple(top),
        episodes_with_goals=sum(1 for ep in episodes if ep.goals),
        vocabulary_size=None if vocab is None else vocab.num_vocab,
        path_viewpoints=summarize([len(p) for p in paths]),
        geodesic_distance=summarize([float(g) for g in geodesic]),
        path_length=summarize([polyline_length(p) for p in paths]),
        instruction_words=summarize([len(w) for w in words]),
        distinct_words=len({w for ws in words for w in ws}),
        instruction_tokens=summarize([len(t) for t in tokens]),
        unknown_tokens=sum(t.count(UNK_INDEX) for t in tokens),
    )


def _non_pad(ep: Episode) -> list[int]:
    """The episode's instruction token ids without PAD (id 0)."""
    return [t for t in ep.instruction.instruction_tokens if t != 0]


def ground_truth_stats(entries: Sequence[GroundTruth]) -> GroundTruthStats:
    """Statistics of (valid) ground-truth entries."""
    return GroundTruthStats(
        episodes=len(entries),
        actions=summarize([len(gt.actions) for gt in entries]),
        forward_steps=summarize([gt.forward_steps for gt in entries]),
        turns=summarize([sum(1 for a in gt.actions if a in (2, 3)) for gt in entries]),
    )


# ----------------------------------------------------------------------------- text


def format_report(report: CheckReport) -> str:
    """The report as plain text: verdict, statistics, then the errors."""
    lines = [f"{report.path}: {_kind_name(report.kind)}, {_verdict(report)}"]
    if report.episode_stats is not None:
        lines += _episode_lines(report.episode_stats)
        if report.coverage is not None:
            lines.append("  instruction words unknown to the F_d that reads them:")
            lines += format_coverage(report.coverage, indent="    ")
        elif report.coverage_note is not None:
            lines.append(
                f"  instruction words unknown to F_d: not counted ({report.coverage_note})"
            )
    if report.ground_truth_stats is not None:
        lines += _ground_truth_lines(report.ground_truth_stats)
    if report.errors:
        shown = f" (first {len(report.errors)} shown)" if report.truncated else ""
        lines.append(f"errors{shown}:")
        lines += [f"  - {error}" for error in report.errors]
    return "\n".join(lines)


def _kind_name(kind: str) -> str:
    """Human name of a file kind."""
    return {"episodes": "episodes file", "ground_truth": "ground-truth file"}.get(
        kind, "unknown file"
    )


def _verdict(report: CheckReport) -> str:
    """``OK`` or the number of errors found."""
    if report.ok:
        return "OK"
    return f"{report.error_count} error(s); statistics cover the valid entries only"


def _summary_line(label: str, summary: NumberSummary | None, unit: str = "") -> str:
    """One line ``label: mean .. (median .., min .., max ..)``, or ``n/a``."""
    if summary is None:
        return f"  {label}: n/a"
    return (
        f"  {label}: mean {summary.mean:.2f}{unit}, median {summary.median:g}{unit}, "
        f"min {summary.minimum:g}{unit}, max {summary.maximum:g}{unit}"
    )


def _episode_lines(stats: EpisodeStats) -> list[str]:
    """Lines describing EpisodeStats."""
    vocab = "none" if stats.vocabulary_size is None else f"{stats.vocabulary_size} words"
    goals = _goals_line(stats)
    lines = [
        f"  episodes: {stats.episodes} in {stats.scenes} scene(s); goals: {goals}; vocabulary: {vocab}",
        _summary_line("reference path viewpoints", stats.path_viewpoints),
        _summary_line("reference path length (straight segments)", _round(stats.path_length), " m"),
        _summary_line("geodesic distance", _round(stats.geodesic_distance), " m"),
        _summary_line("instruction words", stats.instruction_words),
        _summary_line("instruction tokens (non-pad)", stats.instruction_tokens),
        f"  distinct words: {stats.distinct_words}; unknown tokens (against the file's own "
        f"vocabulary): {stats.unknown_tokens}",
    ]
    lines.append(f"  episodes per scene (top {TOP_SCENES}):")
    lines += [f"    {n:6d}  {scene}" for scene, n in stats.top_scenes]
    return lines


def _goals_line(stats: EpisodeStats) -> str:
    """Whether goals are present: all, none (a test split) or some."""
    if stats.episodes and stats.episodes_with_goals == stats.episodes:
        return "present"
    if stats.episodes_with_goals == 0:
        return "absent (test split)"
    return f"present in {stats.episodes_with_goals} of {stats.episodes}"


def _round(summary: NumberSummary | None) -> NumberSummary | None:
    """A summary with values rounded to centimetres, for display."""
    if summary is None:
        return None
    return NumberSummary(
        summary.count,
        round(summary.mean, 2),
        round(summary.median, 2),
        round(summary.minimum, 2),
        round(summary.maximum, 2),
    )


def _ground_truth_lines(stats: GroundTruthStats) -> list[str]:
    """Lines describing GroundTruthStats."""
    return [
        f"  episodes: {stats.episodes}",
        _summary_line("actions per episode", stats.actions),
        _summary_line("forward steps", stats.forward_steps),
        _summary_line("turns", stats.turns),
    ]
