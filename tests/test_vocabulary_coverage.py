"""Unknown words counted against the vocabulary of the F_d that reads them (``data.coverage``),
in ``dreamwalker data check`` and ``dreamwalker docs``: a handmade episode file whose numbers
are known exactly, and the real R2R-CE train split against the shipped F_d."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from dreamwalker.checkpoint_io import SHIPPED_DIR
from dreamwalker.commands.data_check import reader_vocabulary, run_data_check
from dreamwalker.data.check import ReaderVocabulary, check_file, format_report
from dreamwalker.data.coverage import vocabulary_coverage
from dreamwalker.data.io import write_episodes
from dreamwalker.data.schema import Episode, EpisodeSet, Goal, Instruction, Vocabulary
from dreamwalker.data.vocab import build_vocabulary, encode
from dreamwalker.experiments.docs_tables import benchmark_markdown
from test_cli import invoke

TEXTS = (
    "Walk to the door.",
    "Walk past the sofa and stop.",
    "Stop at the sofa, then walk to the sofa.",
)
# Tokens as F_d reads them (lower-cased, the comma deleted, "." a token):
#   1: walk to the door .                     -> all known
#   2: walk past the sofa and stop .          -> past, sofa, and unknown
#   3: stop at the sofa then walk to the sofa . -> at, sofa, then, sofa unknown
READER_WORDS = ("<pad>", "<unk>", ".", "door", "stop", "the", "to", "walk")


def _episode_file(path: Path) -> Path:
    """Three episodes with ``TEXTS``, their tokens numbered by the file's own vocabulary (which
    therefore knows every word)."""
    own = build_vocabulary(TEXTS)
    episodes = tuple(
        Episode(
            episode_id=i + 1,
            trajectory_id=i + 1,
            scene_id="house/00000",
            start_position=(0.0, 0.0, 0.0),
            start_rotation=(0.0, 0.0, 0.0, 1.0),
            instruction=Instruction(text, encode(text, own)),
            goals=(Goal((1.0, 0.0, 1.0)),),
            reference_path=((0.0, 0.0, 0.0), (1.0, 0.0, 1.0)),
            info={"geodesic_distance": 1.5},
        )
        for i, text in enumerate(TEXTS)
    )
    write_episodes(EpisodeSet(episodes, own), path)
    return path


def _distance_checkpoint(folder: Path, words) -> Path:
    """A copy of the shipped test F_d whose card lists ``words`` as its vocabulary."""
    weights = folder / "fd.safetensors"
    shutil.copy(SHIPPED_DIR / "distance_test.safetensors", weights)
    card = json.loads((SHIPPED_DIR / "distance_test.json").read_text())
    card["vocabulary"] = list(words)
    weights.with_suffix(".json").write_text(json.dumps(card))
    return weights


def test_coverage_counts_types_tokens_and_covered_instructions_exactly():
    coverage = vocabulary_coverage(TEXTS, Vocabulary(READER_WORDS), "F_d handmade")
    assert (coverage.types, coverage.unknown_types) == (11, 5)
    assert (coverage.tokens, coverage.unknown_tokens) == (22, 7)
    assert (coverage.instructions, coverage.covered_instructions) == (3, 1)
    assert coverage.unknown_type_share == pytest.approx(5 / 11)
    assert coverage.unknown_token_share == pytest.approx(7 / 22)
    assert coverage.covered_share == pytest.approx(1 / 3)
    assert coverage.top_unknown == (("sofa", 3), ("and", 1), ("at", 1), ("past", 1), ("then", 1))
    assert coverage.vocabulary_size == len(READER_WORDS)


def test_pad_and_unk_are_never_known_words():
    coverage = vocabulary_coverage(["<unk>"], Vocabulary(("<pad>", "<unk>")), "none")
    assert coverage.unknown_tokens == coverage.tokens > 0
    empty = vocabulary_coverage([], Vocabulary(("<pad>", "<unk>")), "none")
    assert (empty.unknown_type_share, empty.unknown_token_share, empty.covered_share) == (0, 0, 1)


def test_data_check_counts_against_the_reading_f_d_not_the_files_own_vocabulary(tmp_path):
    episodes = _episode_file(tmp_path / "handmade.json.gz")
    fd = _distance_checkpoint(tmp_path, READER_WORDS)
    result = invoke("data", "check", episodes, "--distance", fd)
    assert result.exit_code == 0, result.output
    lines = [line.strip() for line in result.output.splitlines()]
    assert "distinct words: 10; unknown tokens (against the file's own vocabulary): 0" in lines
    assert f"against F_d {fd} (8 words, tokenised as F_d reads them):" in lines
    assert "unknown word types: 5 of 11 (45.5 %)" in lines
    assert "unknown tokens: 7 of 22 (31.8 %)" in lines
    assert "instructions fully covered: 1 of 3 (33.3 %)" in lines
    assert "most frequent unknown: sofa (3), and (1), at (1), past (1), then (1)" in lines


def test_data_check_reads_the_shipped_f_d_of_the_preset_by_default(tmp_path):
    episodes = _episode_file(tmp_path / "handmade.json.gz")
    report = run_data_check(episodes, 20, preset="test")
    assert report.coverage is not None and report.coverage.source == "F_d distance_test"
    shipped = json.loads((SHIPPED_DIR / "distance_test.json").read_text())["vocabulary"]
    expected = vocabulary_coverage(TEXTS, Vocabulary(tuple(shipped)), "F_d distance_test")
    assert report.coverage == expected
    # A shipped name reads that checkpoint's card.
    named = run_data_check(episodes, 20, preset="test", distance="distance_cpu_imagined")
    assert named.coverage.source == "F_d distance_cpu_imagined"


def test_a_missing_f_d_leaves_the_check_running_and_says_why(tmp_path):
    episodes = _episode_file(tmp_path / "handmade.json.gz")
    report = run_data_check(episodes, 20, preset="paper")
    assert report.ok and report.coverage is None
    assert "distance_paper.safetensors" in report.coverage_note
    assert "dreamwalker train distance --preset paper" in report.coverage_note
    assert "not counted" in format_report(report)


def test_docs_tabulate_what_the_f_d_knows_of_each_split(tmp_path):
    episodes = _episode_file(tmp_path / "handmade.json.gz")
    reader = reader_vocabulary(_distance_checkpoint(tmp_path, READER_WORDS), "test")
    page = benchmark_markdown(tmp_path / "no_benchmark", real=episodes, reader=reader)
    name = "R2R-CE handmade.json.gz (real, for comparison)"
    statistics, coverage = [line for line in page.splitlines() if line.startswith(f"| {name} |")]
    assert statistics.endswith("| 10 | 0 |")  # the file's own vocabulary knows every word
    assert coverage == (
        f"| {name} | 45.5 % (5 of 11) | 31.8 % | 33.3 % "
        "| sofa (3), and (1), at (1), past (1), then (1) |"
    )
    assert f"## Words {reader.source} does not know" in page


def test_the_real_train_split_is_far_from_covered_by_the_shipped_f_d(shared_data):
    """The shipped cpu F_d (385 words, trained on generated instructions) against real R2R-CE
    instructions: the file's own vocabulary counts 232 unknown tokens, the F_d's far more."""
    path = shared_data / "r2r_ce_train" / "train.json.gz"
    if not path.is_file():
        pytest.skip("the real train split is not in the shared data")
    reader = reader_vocabulary(None, "cpu")
    report = check_file(path, reader=reader)
    coverage = report.coverage
    assert report.episode_stats.unknown_tokens == 232
    assert coverage.instructions == 10819 and coverage.vocabulary_size == 385
    assert coverage.unknown_type_share > 0.8 and coverage.covered_share < 0.25
    assert coverage.unknown_tokens > 100 * report.episode_stats.unknown_tokens
    assert coverage.top_unknown[0][0] == "stairs"
    assert isinstance(reader, ReaderVocabulary)
