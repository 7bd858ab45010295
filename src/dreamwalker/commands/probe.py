"""``dreamwalker probe RUN``: how good ``F_d`` was where one run's agent planned.

Reads the ``distance_probe`` rows the runner stored in the run's ``episodes.jsonl`` (every
node of the agent's graph at every decision, beside its true distance, labelled after the
episode; ``evaluation.distance_probe``), summarises them with ``probe_metrics`` and writes the
summary as JSON (``RUN/distance_probe.json`` by default). The lines it prints are built from
the numbers they state.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from ..errors import DreamwalkerError
from ..evaluation.distance_probe import SIBLING_SLACK_M, probe_metrics
from ..evaluation.results_file import load_results
from ..paths import atomic_write_bytes

PROBE_JSON = "distance_probe.json"


class ProbeError(DreamwalkerError):
    """A results folder with nothing to probe."""


def run_probe(run: Path, out: Path | None = None) -> tuple[dict[str, Any], list[str]]:
    """Summarise the probe rows of the results folder ``run``; write them to ``out``
    (default ``run / PROBE_JSON``); return the summary and the lines to print."""
    run = Path(run)
    records = load_results(run)
    if not records:
        raise ProbeError(f"{run} holds no finished episodes ({run / 'episodes.jsonl'})")
    summary = probe_metrics(records)
    if not summary["decisions"]:
        raise ProbeError(
            f"{run / 'episodes.jsonl'}: no record has a 'distance_probe' field (only agents "
            "that read F_d, greedy and dreamwalker, record one)"
        )
    summary = {"run": str(run), "episodes": len(records), **summary}
    target = Path(out) if out is not None else run / PROBE_JSON
    atomic_write_bytes(target, (json.dumps(summary, indent=2) + "\n").encode("utf-8"))
    return summary, [*probe_lines(summary), f"wrote {target}"]


def _percent(value: float) -> str:
    return "–" if math.isnan(value) else f"{100 * value:.1f} %"


def _bin_name(low: float, high: float) -> str:
    return f"{low:g}+ m" if math.isinf(high) else f"{low:g}-{high:g} m"


def probe_lines(summary: dict[str, Any]) -> list[str]:
    """The summary in a few plain lines (distances in metres)."""
    lines = [
        f"{summary['decisions']} decisions of {summary['episodes']} episodes; "
        f"{summary['nodes']} node readings of known distance",
        f"F_d mean absolute error {summary['mae_m']:.2f} m (visited "
        f"{summary['visited_mae_m']:.2f}, candidates {summary['candidate_mae_m']:.2f}, "
        f"imagined {summary['imagined_mae_m']:.2f})",
        "by true distance: "
        + ", ".join(
            f"{_bin_name(row['true_from_m'], row['true_to_m'])}: bias {row['bias_m']:+.2f}"
            for row in summary["by_true_distance"]
        ),
        f"'within 3 m' on visited nodes ({summary['visited_samples']} readings, "
        f"{_percent(summary['visited_within_share'])} truly within): AUROC "
        f"{summary['within_auroc']:.3f}, balanced accuracy "
        f"{_percent(summary['within_balanced_accuracy'])}",
        f"sibling ranking ({summary['sibling_decisions']} decisions): the least F_d is truly "
        f"the nearest {_percent(summary['sibling_right'])} of the time (chance "
        f"{_percent(summary['sibling_chance'])}), within {SIBLING_SLACK_M:g} m of it "
        f"{_percent(summary['sibling_near'])}; it is on average "
        f"{summary['sibling_regret_m']:.2f} m further than the nearest",
    ]
    if summary.get("sibling_by_gap"):
        lines.append(
            "sibling ranking by the gap between the two nearest siblings: "
            + ", ".join(
                f"{_bin_name(row['gap_from_m'], row['gap_to_m'])}: {_percent(row['right'])} "
                f"right ({_percent(row['share'])} of decisions)"
                for row in summary["sibling_by_gap"]
            )
        )
    if summary.get("imagined_sibling_decisions"):
        lines.append(
            f"sibling ranking on imagined panoramas ({summary['imagined_sibling_decisions']} "
            "decisions where the search imagined every sibling): the least F_d once imagined "
            f"is truly the nearest {_percent(summary['imagined_sibling_right'])} of the time, "
            f"the least F_d of the real graph {_percent(summary['imagined_sibling_real_right'])}"
            f" (chance {_percent(summary['imagined_sibling_chance'])})"
        )
    if summary.get("chosen_sibling_decisions"):
        lines.append(
            f"the agent's own choice ({summary['chosen_sibling_decisions']} decisions after "
            "which it walked to a sibling): that sibling is truly the nearest "
            f"{_percent(summary['chosen_sibling_right'])} of the time, the least F_d of the "
            f"real graph {_percent(summary['chosen_sibling_real_right'])}"
        )
    return lines


__all__ = ["PROBE_JSON", "ProbeError", "probe_lines", "run_probe"]
