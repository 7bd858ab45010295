"""The comparisons ``experiments paper`` claims, each a row against the run it is compared with.

Every claimed comparison is ``row − reference`` of a metric (SR unless said) on the same
episodes, with a claimed sign, judged by ``evaluation.paired`` (house bootstrap,
docs/protocol.md):

- Table 1: on each split, in SR and in SPL, Dreamwalker (the preset's agent) against three
  references, Dreamwalker claimed higher than each: tuned greedy (greedy selection with its
  stop rules tuned on val_unseen; the headline pair), Dreamwalker at horizon 0 (the same agent
  and stop rules with no look-ahead: what planning adds) and greedy selection as shipped (its
  stop rules as shipped; kept as the shipped baseline, the one the paper's Greedy Selection
  row is set beside).
- Table 2: each variant against Dreamwalker with learned imagination; the claimed sign is the
  sign of the paper's difference (perfect higher, copy memory and greedy lower); ``F_d``
  after its second phase is claimed better than after the first alone (the paper adopts it):
  higher when the reference uses the first, lower for the first when the reference uses both.
- Tables 3 and 4: each sweep value against the default (50 iterations, the preset's horizon),
  with the sign of the paper's difference; for values the paper has no number for, the larger
  setting is claimed higher. Table 4's horizon 0 is Dreamwalker at horizon 0.
- Fig. 3: each share of true distances against none (claimed higher).
- Beyond the paper: each stop radius against 3 m, imagined rollouts against fast ones, and the
  patience stop against Dreamwalker without it on the same split; each probe's hypothesis is
  that the change helps (claimed higher).

Specs are read by their attributes (``agent``, ``split``, ``iterations``, ...), as
``paper_experiments.RunSpec`` has them.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..evaluation.paired import PairedDifference, compare_records

PAPER_VAL_UNSEEN_SR = {
    "table2": {"learned": 49, "perfect": 54, "copy_memory": 27, "greedy": 42},
    "table3": {10: 44, 30: 46, 50: 49, 70: 50},
    "table4": {0: 42, 2: 47, 4: 49, 6: 48},
}
"""The paper's val_unseen SR (%) in Tables 2-4 (R2R-CE)."""


@dataclass(frozen=True)
class Comparison:
    """``row − reference`` of ``metric`` (``sr`` or ``spl``), claimed ``greater`` or
    ``less``; names as the page shows them."""

    row: Any
    reference: Any
    claim: str
    row_name: str
    reference_name: str
    metric: str = "sr"

    @property
    def ident(self) -> tuple[str, str, str, str]:
        """``(row key, reference key, claim, metric)``: the same comparison in two tables is
        one."""
        return (self.row.key, self.reference.key, self.claim, self.metric)

    def judge(self, episodes: Mapping[str, Sequence[Mapping]]) -> PairedDifference | None:
        """The paired difference on the runs' episode records, or ``None`` while either run
        is not finished (absent from ``episodes``)."""
        if self.row.key not in episodes or self.reference.key not in episodes:
            return None
        return compare_records(
            episodes[self.row.key],
            episodes[self.reference.key],
            metric=self.metric,
            claim=self.claim,
            names=(self.row.key, self.reference.key),
        )


SECOND_PHASE_ROW = "second-phase F_d"
FIRST_PHASE_ROW = "first-phase F_d"


def phase_row_name(distance: str) -> str:
    """The Table 2 row name of Dreamwalker with the ``F_d`` checkpoint ``distance``: shipped
    second-phase checkpoints end in ``_imagined`` (``distance_PRESET_imagined``)."""
    return SECOND_PHASE_ROW if Path(distance).stem.endswith("_imagined") else FIRST_PHASE_ROW


def variant(spec) -> str:
    """Table 2's variant of a run: its imagination, or ``greedy``."""
    return spec.imagination if spec.agent == "dreamwalker" else "greedy"


def sweep_value(spec, field: str) -> int:
    """A sweep row's iterations or horizon (every sweep row is a Dreamwalker run)."""
    return getattr(spec, field)


def sweep_claim(value: int, default: int, paper: Mapping[int, int]) -> str:
    """The claimed sign of ``SR(value) − SR(default)``: the paper's, where it has both
    numbers and they differ; else the larger setting is claimed higher."""
    if value in paper and default in paper and paper[value] != paper[default]:
        return "greater" if paper[value] > paper[default] else "less"
    return "greater" if value > default else "less"


def higher_or_lower(claim: str) -> str:
    return "higher" if claim == "greater" else "lower"


DREAMWALKER_ROW = "Dreamwalker"
TUNED_GREEDY_ROW = "tuned greedy"
HORIZON_0_ROW = "Dreamwalker at horizon 0"
SHIPPED_GREEDY_ROW = "greedy selection as shipped"


def table1_role(spec) -> str:
    """A Table 1 run's row name: its agent's (the comparisons' names), with Dreamwalker at
    horizon 0 apart from Dreamwalker."""
    if spec.agent == "dreamwalker":
        return HORIZON_0_ROW if spec.horizon == 0 else DREAMWALKER_ROW
    return {"greedy": SHIPPED_GREEDY_ROW, "tuned-greedy": TUNED_GREEDY_ROW}.get(
        spec.agent, spec.agent
    )


TABLE1_REFERENCES = (TUNED_GREEDY_ROW, HORIZON_0_ROW, SHIPPED_GREEDY_ROW)
"""What Table 1 compares Dreamwalker with, the headline pair first."""
TABLE1_METRICS = ("sr", "spl")


def table1_comparisons(plan: Mapping[str, Sequence]) -> list[Comparison]:
    """On each split, Dreamwalker against tuned greedy, Dreamwalker at horizon 0 and greedy
    selection as shipped (in that order, where the split has the row), SR then SPL, each
    claimed higher."""
    found = []
    specs = plan.get("table1", [])
    for split in dict.fromkeys(s.split for s in specs):
        rows = {table1_role(s): s for s in specs if s.split == split}
        planner = rows.get(DREAMWALKER_ROW)
        if planner is None:
            continue
        found += [
            Comparison(planner, rows[name], "greater", DREAMWALKER_ROW, name, metric)
            for name in TABLE1_REFERENCES
            if name in rows
            for metric in TABLE1_METRICS
        ]
    return found


def table2_comparisons(plan: Mapping[str, Sequence]) -> list[Comparison]:
    """Each Table 2 row against learned imagination with the preset agent's ``F_d``."""
    specs = plan.get("table2", [])
    learned = next((s for s in specs if variant(s) == "learned" and s.distance is None), None)
    if learned is None:
        return []
    paper = PAPER_VAL_UNSEEN_SR["table2"]
    found = []
    for spec in specs:
        if spec.key == learned.key:
            continue
        if spec.distance is not None:
            # The paper adopts F_d after its second phase: claimed better than the first alone.
            name = phase_row_name(spec.distance)
            claim = "greater" if name == SECOND_PHASE_ROW else "less"
        else:
            name = variant(spec).replace("_", " ")
            claim = "greater" if paper[variant(spec)] > paper["learned"] else "less"
        found.append(Comparison(spec, learned, claim, name, "learned"))
    return found


def sweep_comparisons(plan: Mapping[str, Sequence], table: str, default: int) -> list[Comparison]:
    """Each value of the iteration (``table3``) or horizon (``table4``) sweep against the
    default value."""
    field = "iterations" if table == "table3" else "horizon"
    specs = plan.get(table, [])
    reference = next((s for s in specs if sweep_value(s, field) == default), None)
    if reference is None:
        return []
    paper = PAPER_VAL_UNSEEN_SR[table]
    return [
        Comparison(
            spec,
            reference,
            sweep_claim(sweep_value(spec, field), default, paper),
            f"{field} {sweep_value(spec, field)}",
            f"{field} {default}",
        )
        for spec in specs
        if spec.key != reference.key
    ]


def fig3_comparisons(plan: Mapping[str, Sequence]) -> list[Comparison]:
    """Each share of true distances against the learned ``F_d`` alone (p = 0)."""
    specs = plan.get("fig3", [])
    learned = next((s for s in specs if s.true_distance_fraction == 0.0), None)
    if learned is None:
        return []
    return [
        Comparison(spec, learned, "greater", f"p = {spec.true_distance_fraction:g}", "p = 0")
        for spec in specs
        if spec.key != learned.key
    ]


def probe_comparisons(plan: Mapping[str, Sequence], table: str) -> list[Comparison]:
    """Beyond the paper: each probe row against the default run it changes (``stop``: 3 m,
    ``rollout``: fast, ``patience``: Dreamwalker without it on the same split), claimed
    higher."""
    specs = plan.get(table, [])
    found = []
    if table == "patience":
        for spec in specs:
            if spec.patience is None:
                continue
            plain = next(
                s
                for s in specs
                if s.agent == "dreamwalker" and s.patience is None and s.split == spec.split
            )
            name = f"Dreamwalker + patience {spec.patience} ({spec.split})"
            found.append(Comparison(spec, plain, "greater", name, "Dreamwalker"))
        return found
    attribute, default_name = {"stop": ("stop_radius_m", "3 m"), "rollout": ("rollout", "fast")}[
        table
    ]
    reference = next((s for s in specs if getattr(s, attribute) is None), None)
    if reference is None:
        return []
    for spec in specs:
        value = getattr(spec, attribute)
        if value is None:
            continue
        name = f"{value:g} m" if table == "stop" else str(value)
        found.append(Comparison(spec, reference, "greater", name, default_name))
    return found


def plan_comparisons(
    plan: Mapping[str, Sequence], default_iterations: int, default_horizon: int
) -> dict[str, list[Comparison]]:
    """Every claimed comparison, by table (the plan's table names)."""
    return {
        "table1": table1_comparisons(plan),
        "table2": table2_comparisons(plan),
        "table3": sweep_comparisons(plan, "table3", default_iterations),
        "table4": sweep_comparisons(plan, "table4", default_horizon),
        "fig3": fig3_comparisons(plan),
        "stop": probe_comparisons(plan, "stop"),
        "rollout": probe_comparisons(plan, "rollout"),
        "patience": probe_comparisons(plan, "patience"),
    }


def judged(
    comparisons: Mapping[str, Sequence[Comparison]], episodes: Mapping[str, Sequence[Mapping]]
) -> dict[tuple[str, str, str], PairedDifference]:
    """The paired difference of every comparison whose runs are done, by ``comparison.ident``
    (row key, reference key, claim)."""
    results = {}
    for table in comparisons.values():
        for comparison in table:
            if comparison.ident not in results:
                result = comparison.judge(episodes)
                if result is not None:
                    results[comparison.ident] = result
    return results


__all__ = [
    "PAPER_VAL_UNSEEN_SR",
    "TABLE1_METRICS",
    "TABLE1_REFERENCES",
    "Comparison",
    "higher_or_lower",
    "judged",
    "plan_comparisons",
    "sweep_value",
    "table1_role",
    "variant",
]
