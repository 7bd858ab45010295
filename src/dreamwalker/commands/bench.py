"""``dreamwalker bench``: run the benchmarks in ``benchmarks/`` and record what they measured.

Each ``benchmarks/bench_*.py`` has ``run(quick: bool) -> dict[str, float | str]`` whose keys
carry their units (``render_64px_ms``, ``steps_per_s``). Results print as a table and, with
``--out``, are written as markdown with the machine they were measured on.
"""

from __future__ import annotations

import importlib.util
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from ..machine import machine_description
from ..paths import ensure_output_dirs


def find_benchmarks() -> Path:
    """The ``benchmarks/`` folder: beside the source checkout, or under the current folder."""
    here = Path(__file__).resolve()
    for candidate in (here.parents[3] / "benchmarks", Path.cwd() / "benchmarks"):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("no benchmarks/ folder: run `dreamwalker bench` from a checkout")


def _load(path: Path):
    spec = importlib.util.spec_from_file_location(f"dreamwalker_bench_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


START, END = "<!-- bench:start -->", "<!-- bench:end -->"
MACHINE = "machine"
"""The measure naming the machine a benchmark ran on (``machine_description``)."""


def results_markdown(results: dict[str, dict]) -> str:
    """The rows as a markdown table. Each benchmark's ``machine`` row says where it ran; the
    line above the table names the machine when all ran on one, else says they differ."""
    machines = {str(values.get(MACHINE, "unknown")) for values in results.values()}
    if len(machines) == 1:
        head = f"Machine: {next(iter(machines))}"
    else:
        head = "Machines: the benchmarks below ran on different machines (each one's `machine` row)"
    lines = [head, "", "| benchmark | measure | value |", "|---|---|---|"]
    for name, values in results.items():
        for key, value in values.items():
            shown = f"{value:.4g}" if isinstance(value, float) else str(value)
            lines.append(f"| {name} | {key} | {shown} |")
    return "\n".join(lines) + "\n"


def write_results(path: Path, markdown: str) -> None:
    """Write ``markdown`` between the bench markers of ``path`` (keeping the prose around
    them), or as the whole file when it has no markers."""
    path.parent.mkdir(parents=True, exist_ok=True)
    text = path.read_text() if path.is_file() else ""
    if START in text and END in text:
        head, rest = text.split(START, 1)
        tail = rest.split(END, 1)[1]
        text = f"{head}{START}\n{markdown}{END}{tail}"
    else:
        text = markdown
    path.write_text(text)


def recorded_results(path: Path) -> dict[str, dict[str, str]]:
    """The rows already between the bench markers of ``path``: ``{benchmark: {measure: value
    text}}`` (empty when there are none). A benchmark recorded without a ``machine`` row gets
    the section's ``Machine:`` line as its machine."""
    text = path.read_text() if path.is_file() else ""
    if START not in text or END not in text:
        return {}
    section = text.split(START, 1)[1].split(END, 1)[0]
    rows: dict[str, dict[str, str]] = {}
    machine = "unknown"
    for line in section.splitlines():
        if line.startswith("Machine: "):
            machine = line.removeprefix("Machine: ").strip()
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 3 and line.startswith("|") and cells[0] not in ("benchmark", "---"):
            rows.setdefault(cells[0], {})[cells[1]] = cells[2]
    return {name: {MACHINE: machine, **values} for name, values in rows.items()}


def run_bench(*, quick: bool, out: Path | None, only: str | None) -> dict[str, dict]:
    """Run the benchmarks (those whose name holds ``only``), print their table and write it to
    ``out`` (checked writable before any benchmark runs)."""
    ensure_output_dirs(None if out is None else Path(out).parent)
    console = Console()
    folder = find_benchmarks()
    results: dict[str, dict] = {}
    for path in sorted(folder.glob("bench_*.py")):
        name = path.stem.removeprefix("bench_")
        if only and only not in name:
            continue
        started = time.perf_counter()
        console.print(f"[bold]{name}[/] ...")
        results[name] = _load(path).run(quick=quick)
        console.print(f"  done in {time.perf_counter() - started:.1f} s")
    table = Table("benchmark", "measure", "value")
    for name, values in results.items():
        for key, value in values.items():
            table.add_row(name, key, f"{value:.4g}" if isinstance(value, float) else str(value))
    console.print(table)
    if out is not None:
        # With --only, the other benchmarks' rows already in the file are kept as they were,
        # with the machine they were measured on.
        machine = machine_description()
        fresh = {name: {MACHINE: machine, **values} for name, values in results.items()}
        merged = {**recorded_results(out), **fresh} if only else fresh
        write_results(out, results_markdown(dict(sorted(merged.items()))))
        console.print(f"wrote {out}")
    return results
