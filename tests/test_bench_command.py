"""``dreamwalker bench --only NAME --out FILE`` keeps the other benchmarks' recorded rows."""

from __future__ import annotations

from dreamwalker.commands.bench import recorded_results, results_markdown, write_results


def test_recorded_rows_are_read_back_and_kept_beside_new_ones(tmp_path):
    page = tmp_path / "benchmarks.md"
    page.write_text("# prose\n\n<!-- bench:start -->\nold\n<!-- bench:end -->\n\nmore prose\n")
    write_results(page, results_markdown({"alpha": {"a_ms": 1.5}, "beta": {"b": "x y"}}, "M"))
    recorded = recorded_results(page)
    assert recorded == {"alpha": {"a_ms": "1.5"}, "beta": {"b": "x y"}}
    merged = {**recorded, "beta": {"b": 2.25}}
    write_results(page, results_markdown(merged, "M2"))
    text = page.read_text()
    assert text.startswith("# prose") and text.endswith("more prose\n")
    assert recorded_results(page) == {"alpha": {"a_ms": "1.5"}, "beta": {"b": "2.25"}}
    assert "Machine: M2" in text
    assert recorded_results(tmp_path / "missing.md") == {}
