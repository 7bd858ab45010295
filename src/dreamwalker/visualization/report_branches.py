"""The branches of a search tree that the episode report shows: from a root action, the most
visited path of imagined steps, each beside the real view the agent later saw there."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..planning.mcts import Edge, Node, SearchResult
from ..world_model.imagination import DreamState

BRANCH_STEPS = 3
"""Imagined steps shown per branch."""


@dataclass(frozen=True)
class BranchStep:
    """One imagined step of a branch: the edge taken, the tree node reached, its imagined
    panorama, and the real panorama there (graph node id, state, how it was matched: "same
    graph node" or "nearest real view, D m away") if any."""

    edge: Edge
    node: Node
    dream: DreamState
    real_node: int | None
    real: DreamState | None
    match: str


def ranked_actions(result: SearchResult) -> list[int]:
    """The root's actions with a Q, best first as the search ranks them (Q, then visits, then
    the lower id)."""
    return sorted(result.q, key=lambda a: (-result.q[a], -result.visits.get(a, 0), a))


def _next_edge(node: Node) -> Edge | None:
    """The most visited non-stop edge of ``node`` with an imagined child (ties: higher Q)."""
    edges = [
        e
        for e in node.edges.values()
        if not e.stop and e.child is not None and not e.child.terminal
    ]
    return max(edges, key=lambda e: (e.visits, e.q, -e.action), default=None)


def _real_view(dream: DreamState, node_id: int, root: Node, real: dict[int, DreamState]):
    """The real panorama the agent saw after this decision where ``dream`` was imagined:
    ``(node id, state, how)`` or ``(None, None, "")``. A node of the root's graph is matched
    by id; a node created in imagination by the nearest later real view within the graph's
    merge radius (metres)."""
    later = {n: d for n, d in real.items() if n not in root.state.dreams}
    if node_id < root.state.graph.num_nodes and node_id in later:
        return node_id, later[node_id], "same graph node"
    if not later:
        return None, None, ""
    xz = dream.position[[0, 2]]
    gaps = {n: float(np.linalg.norm(d.position[[0, 2]] - xz)) for n, d in later.items()}
    nearest = min(gaps, key=lambda n: (gaps[n], n))
    if gaps[nearest] <= root.state.graph.config.merge_radius_m:
        return nearest, later[nearest], f"nearest real view, {gaps[nearest]:.2f} m away"
    return None, None, ""


def branch(edge: Edge, root: Node, real: dict[int, DreamState]) -> list[BranchStep]:
    """Up to ``BRANCH_STEPS`` imagined steps from the root edge ``edge``, following the most
    visited non-stop edge at each node (none when ``edge`` is a stop). ``real``: every real
    view the agent has seen in the episode, by graph node id."""
    steps: list[BranchStep] = []
    while edge is not None and not edge.stop and edge.child is not None:
        node = edge.child
        graph = node.state.graph
        dream = node.state.dreams[graph.current]
        real_node, real_state, how = _real_view(dream, graph.current, root, real)
        steps.append(BranchStep(edge, node, dream, real_node, real_state, how))
        if len(steps) >= BRANCH_STEPS:
            break
        edge = _next_edge(node)
    return steps


__all__ = ["BRANCH_STEPS", "BranchStep", "branch", "ranked_actions"]
