"""``dreamwalker bench --only NAME --out FILE`` keeps the other benchmarks' recorded rows, each
with the machine it was measured on."""

from __future__ import annotations

from dreamwalker.commands.bench import recorded_results, results_markdown, write_results


def test_recorded_rows_are_read_back_and_kept_beside_new_ones(tmp_path):
    page = tmp_path / "benchmarks.md"
    page.write_text("# prose\n\n<!-- bench:start -->\nold\n<!-- bench:end -->\n\nmore prose\n")
    first = {"alpha": {"machine": "M", "a_ms": 1.5}, "beta": {"machine": "M", "b": "x y"}}
    write_results(page, results_markdown(first))
    assert "Machine: M\n" in page.read_text()
    recorded = recorded_results(page)
    assert recorded == {
        "alpha": {"machine": "M", "a_ms": "1.5"},
        "beta": {"machine": "M", "b": "x y"},
    }
    merged = {**recorded, "beta": {"machine": "M2", "b": 2.25}}
    write_results(page, results_markdown(merged))
    text = page.read_text()
    assert text.startswith("# prose") and text.endswith("more prose\n")
    assert recorded_results(page) == {
        "alpha": {"machine": "M", "a_ms": "1.5"},
        "beta": {"machine": "M2", "b": "2.25"},
    }
    assert "Machine: M2" not in text and "different machines" in text, "no single machine line"
    assert recorded_results(tmp_path / "missing.md") == {}


def test_rows_recorded_before_machine_rows_take_the_section_machine(tmp_path):
    page = tmp_path / "benchmarks.md"
    page.write_text(
        "<!-- bench:start -->\nMachine: Old CPU, 2 cores\n\n| benchmark | measure | value |\n"
        "|---|---|---|\n| alpha | a_ms | 3 |\n<!-- bench:end -->\n"
    )
    assert recorded_results(page) == {"alpha": {"machine": "Old CPU, 2 cores", "a_ms": "3"}}
