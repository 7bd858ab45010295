"""The rows of ``experiments planning``: the paper's agent, then each lever of planning added
in turn (``planning_rows``), each with the ``F_d`` checkpoint it plans with
(``checkpoint_paths``) and the paired claims between them (``claimed_pairs``); the page and the
sweep are ``experiments.planning``."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..planning.mcts import SearchConfig
from .paired_section import ClaimedPair


@dataclass(frozen=True)
class DistanceLever:
    """An ``F_d`` beyond the DAgger rounds: ``label`` names it on the page (``+ label``),
    ``key`` its rows (``dw_KEY``, ``greedy_KEY``), ``checkpoint`` its weights."""

    key: str
    label: str
    checkpoint: Path

    @classmethod
    def parse(cls, text: str) -> DistanceLever:
        """``LABEL=CHECKPOINT``; the key is the label's words joined by underscores."""
        label, sep, path = text.partition("=")
        words = "".join(c if c.isalnum() else " " for c in label.lower()).split()
        if not sep or not words or not path.strip():
            raise ValueError(f"--lever must be LABEL=CHECKPOINT, got {text!r}")
        return cls("_".join(words), label.strip(), Path(path.strip()))


@dataclass(frozen=True)
class PlanningDistances:
    """Where the rows' ``F_d`` come from: ``round_K.safetensors`` (K = 0 .. ``rounds``) of the
    ``dreamwalker train distance`` run folder ``distance_run``, the regression checkpoint
    ``regression`` (the paper's), and the ``levers`` beyond them, in order."""

    distance_run: Path
    regression: Path
    rounds: int
    levers: tuple[DistanceLever, ...] = ()


@dataclass(frozen=True)
class PlanningRow:
    """One run: ``agent`` with ``F_d`` ``distance`` (a key of the checkpoints given) and the
    ``settings`` (``--set`` assignments); paired with the run ``versus`` (a key)."""

    key: str
    label: str
    agent: str
    distance: str
    settings: tuple[str, ...]
    versus: str | None = None


PAPER_HORIZON = SearchConfig().horizon


def _settings(
    literal: bool, final_stop: bool, step_cost_per_m: float = 0.0, horizon: int = PAPER_HORIZON
) -> tuple[str, ...]:
    """A Dreamwalker row's ``--set`` assignments: the search (literal or fixed), the final
    stop, the step cost and the horizon."""
    return (
        f"agent.search.literal={str(literal).lower()}",
        f"agent.loop.final_stop={str(final_stop).lower()}",
        f"agent.search.step_cost_per_m={step_cost_per_m:g}",
        f"agent.search.horizon={horizon}",
    )


PAPER = _settings(literal=True, final_stop=False)
FIXED = _settings(literal=False, final_stop=False)
FINAL = _settings(literal=False, final_stop=True)


def planning_rows(
    rounds: int,
    step_cost_per_m: float = 0.0,
    horizon: int = PAPER_HORIZON,
    levers: Sequence[DistanceLever] = (),
) -> list[PlanningRow]:
    """The ablation's runs for a ``train distance`` run of ``rounds`` DAgger rounds; a
    ``step_cost_per_m`` above 0 and a ``horizon`` other than the paper's (the preset's) are
    added as the last levers, and the horizon-0 row then uses the step cost too. Each of the
    ``levers`` (``F_d`` checkpoints) adds a Dreamwalker row with the preset agent's settings,
    paired with the row before, and a greedy row on it (after the rows above)."""
    last = f"round_{rounds}"
    rows = [
        PlanningRow(
            "dw_paper", "Dreamwalker, the paper's agent", "dreamwalker", "regression", PAPER
        ),
        PlanningRow(
            "dw_search", "Dreamwalker + search fix", "dreamwalker", "regression", FIXED, "dw_paper"
        ),  # fmt: skip
        PlanningRow(
            "dw_final", "Dreamwalker + final stop", "dreamwalker", "regression", FINAL, "dw_search"
        ),  # fmt: skip
        PlanningRow(
            "dw_round_0",
            "Dreamwalker + calibrated stop",
            "dreamwalker",
            "round_0",
            FINAL,
            "dw_final",
        ),  # fmt: skip
    ]
    for k in range(1, rounds + 1):
        before = rows[-1].key
        rows.append(
            PlanningRow(
                f"dw_round_{k}",
                f"Dreamwalker + DAgger round {k}",
                "dreamwalker",
                f"round_{k}",
                FINAL,
                before,
            )  # fmt: skip
        )
    if step_cost_per_m > 0:
        rows.append(
            PlanningRow(
                "dw_step_cost",
                f"Dreamwalker + step cost {step_cost_per_m:g}/m",
                "dreamwalker",
                last,
                _settings(False, True, step_cost_per_m),
                rows[-1].key,
            )  # fmt: skip
        )
    if horizon != PAPER_HORIZON:
        rows.append(
            PlanningRow(
                f"dw_horizon_{horizon}",
                f"Dreamwalker + horizon {horizon}",
                "dreamwalker",
                last,
                _settings(False, True, step_cost_per_m, horizon),
                rows[-1].key,
            )  # fmt: skip
        )
    dw_last = rows[-1].key
    rows += [
        PlanningRow(
            "greedy_regression",
            "greedy, regression F_d",
            "greedy",
            "regression",
            ("agent.loop.final_stop=false",),
            "dw_paper",
        ),  # fmt: skip
        PlanningRow(
            "greedy_round_0",
            "greedy, calibrated F_d",
            "greedy",
            "round_0",
            ("agent.loop.final_stop=true",),
            "dw_round_0",
        ),  # fmt: skip
        PlanningRow(
            f"greedy_{last}",
            f"greedy, F_d of DAgger round {rounds}",
            "greedy",
            last,
            ("agent.loop.final_stop=true",),
            dw_last,
        ),  # fmt: skip
        PlanningRow(
            "dw_horizon_0",
            f"Dreamwalker at horizon 0, F_d of round {rounds}",
            "dreamwalker",
            last,
            _settings(False, True, step_cost_per_m, horizon=0),
            dw_last,
        ),  # fmt: skip
    ]
    before = dw_last
    for lever in levers:
        rows += [
            PlanningRow(
                f"dw_{lever.key}",
                f"Dreamwalker + {lever.label}",
                "dreamwalker",
                lever.key,
                _settings(False, True, step_cost_per_m, horizon),
                before,
            ),  # fmt: skip
            PlanningRow(
                f"greedy_{lever.key}",
                f"greedy, F_d with {lever.label}",
                "greedy",
                lever.key,
                ("agent.loop.final_stop=true",),
                f"dw_{lever.key}",
            ),  # fmt: skip
        ]
        before = f"dw_{lever.key}"
    return rows


def checkpoint_paths(
    distance_run: Path,
    regression: Path,
    rounds: int,
    needed: Sequence[str] | None = None,
    levers: Sequence[DistanceLever] = (),
) -> dict[str, Path]:
    """The ``F_d`` of each row's ``distance`` key; ``FileNotFoundError`` naming a missing one
    of the ``needed`` keys (default: all)."""
    paths = {"regression": Path(regression)}
    for k in range(rounds + 1):
        paths[f"round_{k}"] = Path(distance_run) / f"round_{k}.safetensors"
    for lever in levers:
        if lever.key in paths:
            raise ValueError(f"--lever {lever.label!r}: its key {lever.key!r} is taken")
        paths[lever.key] = lever.checkpoint
    for name in paths if needed is None else needed:
        if not paths[name].is_file():
            raise FileNotFoundError(f"{paths[name]}: the F_d checkpoint for {name!r} is missing")
    return paths


def claimed_pairs(rows: Sequence[PlanningRow]) -> list[ClaimedPair]:
    """Each row against its ``versus`` (a lever claimed to help; greedy and horizon 0 claimed
    to lose to planning), then every Dreamwalker row with levers against the paper's agent
    (the levers so far together, claimed to help)."""
    labels = {row.key: row.label for row in rows}
    pairs = []
    for row in rows:
        if row.versus is None:
            continue
        lever = row.agent == "dreamwalker" and row.key != "dw_horizon_0"
        claim = "greater" if lever else "less"  # greedy and horizon 0 against planning
        for metric in ("sr", "spl"):
            pairs.append(ClaimedPair(row.label, labels[row.versus], claim, metric))
    first = rows[0]
    for row in rows[2:]:
        if row.agent == "dreamwalker" and row.key != "dw_horizon_0":
            for metric in ("sr", "spl"):
                pairs.append(ClaimedPair(row.label, first.label, "greater", metric))
    return pairs


__all__ = [
    "FINAL",
    "FIXED",
    "PAPER",
    "PAPER_HORIZON",
    "DistanceLever",
    "PlanningDistances",
    "PlanningRow",
    "checkpoint_paths",
    "claimed_pairs",
    "planning_rows",
]
