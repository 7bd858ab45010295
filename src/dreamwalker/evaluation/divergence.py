"""Where two agents part: the first decision at which their choices differ, in the episodes
one of them solves and the other does not.

Two waypoint agents with the same waypoint predictor and node features, run on the same
episode, build the same graph and see the same ``F_d`` for as long as they choose the same
nodes. So the decisions of two runs can be laid side by side (each record's
``distance_probe``: one row per traced decision, with the node chosen, whether to stop there,
``F_d``, the stop probabilities, and the true distance of every node, labelled by the scorer
after the episode) until the first decision where the choices differ, the **parting**. What
each agent chose there says why one of them won:

- ``kind``: ``"A stops"`` (A stops, B walks on), ``"B stops"``, ``"both move"`` (to different
  candidates), ``"both stop"`` (at different visited nodes), or ``"A ended"`` / ``"B ended"``
  (one agent's traced decisions end there: a final stop or the decision budget, which is not
  traced);
- per agent: the node, whether it was among the candidates next to the agent (``scope``:
  ``stop``, ``neighbour`` or ``frontier``), its true distance to the goal (m), its ``F_d`` and
  stop probability, and for a searching agent the search's statistics at the root: the chosen
  action's ``Q``, visits ``N`` and reward, the same for the other agent's choice when the
  search tried it, and the best stop's known value.

Scorer-side only: the true distances were added by the runner after each episode; no agent
read them. An analysis of finished runs; it runs no agent.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from ..actions import SUCCESS_DISTANCE_M
from .paired import PairingError

SAME_PLACE_M = 0.05
"""Two decisions stand at the same place when their current nodes are this close (m)."""


@dataclass(frozen=True)
class Choice:
    """What one agent chose at the parting (``None`` where it has no such value)."""

    node: int | None
    stop: bool
    scope: str
    """``stop``, ``neighbour`` (a candidate next to the agent), ``frontier`` or ``ended``."""
    true_m: float | None
    fd_m: float | None
    stop_p: float | None
    q: float | None = None
    n: int | None = None
    reward: float | None = None
    other_q: float | None = None
    """The search's ``Q`` of the other agent's choice (None when not tried or no search)."""
    other_n: int | None = None
    best_stop_value: float | None = None


@dataclass(frozen=True)
class Parting:
    """The first decision at which two runs of an episode part (see the module docstring)."""

    episode_id: str
    scene_id: str
    winner: str
    """``"A"`` or ``"B"``: the run that succeeded."""
    decision: int
    kind: str
    here_true_m: float | None
    """True distance (m) from the node the agents stood on to the goal."""
    a: Choice
    b: Choice


def _success(record: Mapping[str, Any]) -> bool:
    metrics = record.get("metrics") or {}
    return float(metrics.get("sr", 0.0)) > 0.5


def _value(values: Sequence[Any] | None, index: int | None) -> Any:
    if values is None or index is None or not 0 <= index < len(values):
        return None
    return values[index]


def _root_stats(row: Mapping[str, Any]) -> dict[int, Mapping[str, Any]]:
    return {int(entry["node"]): entry for entry in row.get("root") or ()}


def _choice(row: Mapping[str, Any] | None, other: Mapping[str, Any] | None) -> Choice:
    """One agent's choice at a traced decision ``row`` (None: its trace ended), with its
    search's view of the ``other`` agent's choice."""
    if row is None:
        return Choice(None, True, "ended", None, None, None)
    node = row.get("chosen")
    if node is None:
        raise PairingError("a decision trace has no chosen node: rerun with this version")
    node = int(node)
    stop = bool(row.get("chosen_stop"))
    near = set(int(s) for s in row.get("siblings") or ())
    scope = "stop" if stop else ("neighbour" if node in near else "frontier")
    stats = _root_stats(row)
    mine = stats.get(node, {})
    other_node = None if other is None else other.get("chosen")
    theirs = stats.get(int(other_node), {}) if other_node is not None else {}
    stop_values = [float(e["q"]) for e in stats.values() if e.get("stop")]
    return Choice(
        node,
        stop,
        scope,
        _value(row.get("true"), node),
        _value(row.get("fd"), node),
        _value(row.get("stop"), node),
        mine.get("q"),
        mine.get("n"),
        mine.get("reward"),
        theirs.get("q"),
        theirs.get("n"),
        max(stop_values) if stop_values else None,
    )


def _same_place(row_a: Mapping[str, Any], row_b: Mapping[str, Any]) -> bool:
    xa = row_a["xz"][int(row_a["current"])]
    xb = row_b["xz"][int(row_b["current"])]
    return math.dist(xa, xb) <= SAME_PLACE_M


def _kind(a: Choice, b: Choice) -> str:
    if a.scope == "ended" or b.scope == "ended":
        return "A ended" if a.scope == "ended" else "B ended"
    if a.stop and b.stop:
        return "both stop"
    if a.stop or b.stop:
        return "A stops" if a.stop else "B stops"
    return "both move"


def parting(record_a: Mapping[str, Any], record_b: Mapping[str, Any], winner: str) -> Parting:
    """The parting of one episode's two records (``winner``: which succeeded)."""
    rows_a = list(record_a.get("distance_probe") or ())
    rows_b = list(record_b.get("distance_probe") or ())
    k = 0
    while k < len(rows_a) and k < len(rows_b):
        ra, rb = rows_a[k], rows_b[k]
        same = (ra.get("chosen"), bool(ra.get("chosen_stop"))) == (
            rb.get("chosen"),
            bool(rb.get("chosen_stop")),
        )
        if not same or not _same_place(ra, rb):
            break
        k += 1
    ra = rows_a[k] if k < len(rows_a) else None
    rb = rows_b[k] if k < len(rows_b) else None
    a, b = _choice(ra, rb), _choice(rb, ra)
    here_row = ra or rb
    here = None if here_row is None else _value(here_row.get("true"), int(here_row["current"]))
    return Parting(
        str(record_a["episode_id"]),
        str(record_a["scene_id"]),
        winner,
        k,
        _kind(a, b),
        here,
        a,
        b,
    )


def partings(
    records_a: Sequence[Mapping[str, Any]], records_b: Sequence[Mapping[str, Any]]
) -> list[Parting]:
    """The parting of every shared episode that exactly one run solves, in episode-id order.
    The runs must hold the same episodes with decision traces (``PairingError`` otherwise)."""
    keyed_a = {str(r["episode_id"]): r for r in records_a}
    keyed_b = {str(r["episode_id"]): r for r in records_b}
    if keyed_a.keys() != keyed_b.keys():
        raise PairingError("the two runs hold different episodes: run both on the same ones")
    out = []
    for episode_id in sorted(keyed_a):
        ra, rb = keyed_a[episode_id], keyed_b[episode_id]
        won_a, won_b = _success(ra), _success(rb)
        if won_a == won_b:
            continue
        if "distance_probe" not in ra or "distance_probe" not in rb:
            raise PairingError(
                f"episode {episode_id}: a run has no decision traces (distance_probe); "
                "divergence needs two waypoint agents with F_d on a split with goals"
            )
        out.append(parting(ra, rb, "A" if won_a else "B"))
    return out


def _mean(values: Sequence[float | None]) -> float | None:
    known = [float(v) for v in values if v is not None]
    return sum(known) / len(known) if known else None


def summarise(found: Sequence[Parting]) -> dict[str, Any]:
    """Per winner: how many partings of each kind, and over the partings where both moved the
    mean true distance of each agent's choice, how often the winner's choice was truly nearer,
    and the mean search statistics of each choice. Plain JSON."""
    summary: dict[str, Any] = {}
    for winner in ("A", "B"):
        mine = [p for p in found if p.winner == winner]
        moves = [p for p in mine if p.kind == "both move"]
        nearer = [
            p
            for p in moves
            if None not in (p.a.true_m, p.b.true_m)
            and ((p.a.true_m < p.b.true_m) == (winner == "A"))
        ]
        stops = [p for p in mine if p.kind in ("A stops", "B stops")]
        stop_within = [
            p
            for p in stops
            if (p.a if p.a.stop else p.b).true_m is not None
            and (p.a if p.a.stop else p.b).true_m < SUCCESS_DISTANCE_M
        ]
        summary[winner] = {
            "episodes": len(mine),
            "kinds": dict(sorted(Counter(p.kind for p in mine).items())),
            "scopes_a": dict(sorted(Counter(p.a.scope for p in mine).items())),
            "scopes_b": dict(sorted(Counter(p.b.scope for p in mine).items())),
            "first_decision_mean": _mean([p.decision for p in mine]),
            "both_move": len(moves),
            "winner_nearer": len(nearer),
            "true_a_m": _mean([p.a.true_m for p in moves]),
            "true_b_m": _mean([p.b.true_m for p in moves]),
            "q_a": _mean([p.a.q for p in moves]),
            "q_a_of_b": _mean([p.a.other_q for p in moves]),
            "n_a": _mean([p.a.n for p in moves]),
            "n_a_of_b": _mean([p.a.other_n for p in moves]),
            "one_stops": len(stops),
            "stop_within_radius": len(stop_within),
        }
    return summary


def parting_json(found: Sequence[Parting]) -> list[dict[str, Any]]:
    """Every parting as plain JSON."""
    return [asdict(p) for p in found]


__all__ = ["SAME_PLACE_M", "Choice", "Parting", "parting", "parting_json", "partings", "summarise"]
