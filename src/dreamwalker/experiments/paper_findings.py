"""The findings of ``experiments paper``: each of the paper's claims judged by paired SR
differences on our runs (Table 1: SR and SPL).

Every sentence is built from the numbers it states: the claim is the list of claimed signs
(``paper_comparisons``), each part is ``row − reference`` with its house-bootstrap interval
and verdict (``evaluation.paired``), and a claim of several parts gets the combined verdict
(holds only if every part holds, fails if one fails). A claim is judged once all its runs are
done; Table 1 split by split, one claim per reference: tuned greedy (the headline pair),
Dreamwalker at horizon 0, and greedy selection as shipped. Verdicts on val_seen and val_unseen
are development results; only those on test are claims (docs/protocol.md).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..evaluation.paired import PairedDifference, combined_verdict
from .paper_comparisons import (
    FIRST_PHASE_ROW,
    HORIZON_0_ROW,
    PAPER_VAL_UNSEEN_SR,
    SECOND_PHASE_ROW,
    SHIPPED_GREEDY_ROW,
    TUNED_GREEDY_ROW,
    Comparison,
)

PHASE_ROWS = (FIRST_PHASE_ROW, SECOND_PHASE_ROW)

HELD_OUT_SPLIT = "test"

Results = Mapping[tuple[str, str, str], PairedDifference]
"""Paired differences by ``Comparison.ident``."""


def split_role(split: str) -> str:
    """``test (held out)`` or ``val_unseen (development)``."""
    return f"{split} ({'held out' if split == HELD_OUT_SPLIT else 'development'})"


def part_sentence(comparison: Comparison, result: PairedDifference) -> str:
    """``perfect − learned (claimed higher): +3.1 SR [−2.0, +8.4] over 96 episodes in 6
    houses: undecided``."""
    return result.describe_claim(comparison.row_name, comparison.reference_name)


def claim_sentence(comparisons: Sequence[Comparison]) -> str:
    """``perfect > learned, copy memory < learned``, from the claimed signs."""
    return ", ".join(
        f"{c.row_name} {'>' if c.claim == 'greater' else '<'} {c.reference_name}"
        for c in comparisons
    )


def judged_finding(
    title: str, comparisons: Sequence[Comparison], results: Results, paper: str = ""
) -> str | None:
    """A claim of several parts, once every part is judged: the claim, the paper's numbers,
    the combined verdict, one sub-item per part."""
    if not comparisons or any(c.ident not in results for c in comparisons):
        return None
    splits = ", ".join(
        split_role(split) for split in dict.fromkeys(c.row.split for c in comparisons)
    )
    head = f"- **{title}, {splits}**: claimed SR {claim_sentence(comparisons)}"
    head += f" (the paper: {paper})." if paper else "."
    if len(comparisons) > 1:
        verdict = combined_verdict([results[c.ident].verdict for c in comparisons])
        head += f" All {len(comparisons)} parts together: {verdict}."
    lines = [head]
    lines += [f"  - {part_sentence(c, results[c.ident])}." for c in comparisons]
    return "\n".join(lines)


def table1_titles() -> dict[str, tuple[str, str]]:
    """Each Table 1 reference's finding title and what the paper says of the pair."""
    paper = PAPER_VAL_UNSEEN_SR["table2"]
    return {
        TUNED_GREEDY_ROW: (
            "Table 1, Dreamwalker against tuned greedy (the headline pair)",
            "the paper has no tuned greedy",
        ),
        HORIZON_0_ROW: (
            "Table 1, Dreamwalker against itself at horizon 0 (what look-ahead adds)",
            "the paper's Table 1 has no horizon-0 row",
        ),
        SHIPPED_GREEDY_ROW: (
            "Table 1, Dreamwalker against greedy selection as shipped (the shipped baseline)",
            f"the paper, val_unseen SR: Dreamwalker {paper['learned']} against its greedy "
            f"selection {paper['greedy']}",
        ),
    }


def table1_findings(comparisons: Sequence[Comparison], results: Results) -> list[str]:
    """Dreamwalker against each Table 1 reference (the headline pair first), split by split
    (held-out test first), each split's SR part then its SPL part; a reference with no part
    judged yet is left out."""
    found = []
    for reference, (title, paper) in table1_titles().items():
        done = [c for c in comparisons if c.reference_name == reference and c.ident in results]
        if not done:
            continue
        done.sort(key=lambda c: (c.row.split != HELD_OUT_SPLIT, c.row.split, c.metric != "sr"))
        metrics = " and ".join(dict.fromkeys(c.metric.upper() for c in done))
        lines = [
            f"- **{title}**: claimed {metrics} {claim_sentence(done[:1])} on each split ({paper})."
        ]
        lines += [
            f"  - {split_role(c.row.split)}: {part_sentence(c, results[c.ident])}." for c in done
        ]
        found.append("\n".join(lines))
    return found


def sweep_paper(table: str, field: str) -> str:
    numbers = PAPER_VAL_UNSEEN_SR[table]
    return ", ".join(f"{field} {k}: {v}" for k, v in numbers.items())


def findings(comparisons: Mapping[str, Sequence[Comparison]], results: Results) -> list[str]:
    """The findings, one markdown list item (with sub-items) each, for the claims whose runs
    are done."""
    t2 = PAPER_VAL_UNSEEN_SR["table2"]
    candidates = [
        *table1_findings(comparisons.get("table1", []), results),
        judged_finding(
            "Table 2, imagination variants",
            [c for c in comparisons.get("table2", []) if c.row_name not in PHASE_ROWS],
            results,
            paper=f"perfect {t2['perfect']}, learned {t2['learned']}, copy memory "
            f"{t2['copy_memory']}, greedy {t2['greedy']}",
        ),
        judged_finding(
            "Table 2, F_d's second training phase",
            [c for c in comparisons.get("table2", []) if c.row_name in PHASE_ROWS],
            results,
            paper="adopted without a number of its own",
        ),
        judged_finding(
            "Table 3, search iterations",
            comparisons.get("table3", []),
            results,
            paper=sweep_paper("table3", "iterations"),
        ),
        judged_finding(
            "Table 4, planning horizon",
            comparisons.get("table4", []),
            results,
            paper=sweep_paper("table4", "horizon"),
        ),
        judged_finding(
            "Fig. 3, true distances in place of F_d",
            comparisons.get("fig3", []),
            results,
            paper="SR rises with the share of true distances",
        ),
    ]
    return [c for c in candidates if c is not None]


def probe_finding(title: str, comparisons: Sequence[Comparison], results: Results) -> str:
    """The verdict sentences under a beyond-the-paper table (its hypothesis: the change
    helps), or a note that its runs are not done."""
    return judged_finding(title, comparisons, results) or f"- **{title}**: not all runs done yet."


__all__ = ["findings", "part_sentence", "probe_finding", "split_role"]
