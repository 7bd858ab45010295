"""A search tree of ``planning.mcts`` as an SVG picture.

The tree is drawn in layers (root on top, one row per imagined step). States are circles
coloured by ``V`` on a diverging red-white-blue scale (red: bad, blue: good) that is shared with
the edges, coloured by ``Q``; a stop edge is dashed and ends in a square (its terminal child).
Each node carries its own two labels inside its shape: the action (graph node id; ``root`` at
the top) and the visit count ``N=…``. Edges end at the node borders, so no label ever lies on
an edge. Only the ``max_nodes`` most visited nodes are drawn, so that big trees stay
readable: a node is drawn only when its parent is, and the hidden ones are counted in the
caption.

Units: every coordinate is SVG user units (pixels at 100 % zoom).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from html import escape

from ..planning.mcts import Edge, Node

NEGATIVE = (178, 24, 43)
NEUTRAL = (247, 247, 247)
POSITIVE = (33, 102, 172)
CHOSEN = (255, 170, 0)
SLOT_PX = 42
"""Horizontal distance between neighbouring leaves."""
LAYER_PX = 78
"""Vertical distance between tree depths."""
RADIUS_PX = 18
"""Radius of a state's circle; half the side of a stop's square."""
MARGIN_PX = 30


def diverging_color(value: float, limit: float) -> str:
    """``value`` on the red-white-blue scale over ``[-limit, limit]`` as ``#rrggbb``."""
    t = 0.0 if limit <= 0 or not math.isfinite(value) else max(-1.0, min(1.0, value / limit))
    end = POSITIVE if t > 0 else NEGATIVE
    rgb = [round(n + (e - n) * abs(t)) for n, e in zip(NEUTRAL, end, strict=True)]
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def _text_color(fill: str) -> str:
    """Black on light fills, white on dark ones (relative luminance below 0.4)."""
    r, g, b = (int(fill[i : i + 2], 16) / 255 for i in (1, 3, 5))
    return "#000" if 0.2126 * r + 0.7152 * g + 0.0722 * b >= 0.4 else "#fff"


@dataclass
class _Drawn:
    """A tree node placed on the picture: the node, the edge that led to it (None at the
    root), its drawn children and its centre ``(x, y)``."""

    node: Node
    edge: Edge | None
    children: list[_Drawn] = field(default_factory=list)
    x: float = 0.0
    y: float = 0.0


def _all_nodes(root: Node) -> list[tuple[Node, Edge | None, Node | None]]:
    """Every (node, edge into it, parent) of the tree, breadth first, edges by action id."""
    out: list[tuple[Node, Edge | None, Node | None]] = [(root, None, None)]
    i = 0
    while i < len(out):
        node = out[i][0]
        for _, edge in sorted(node.edges.items()):
            if edge.child is not None:
                out.append((edge.child, edge, node))
        i += 1
    return out


def _keep_most_visited(root: Node, max_nodes: int) -> tuple[_Drawn, int, int]:
    """The drawn tree of the ``max_nodes`` most visited nodes (parents before children), the
    number of nodes drawn and of nodes in the whole tree."""
    everything = _all_nodes(root)
    order = sorted(range(len(everything)), key=lambda i: (-everything[i][0].visits, i))
    drawn: dict[int, _Drawn] = {id(root): _Drawn(root, None)}
    for i in order:
        node, edge, parent = everything[i]
        if len(drawn) >= max_nodes:
            break
        if parent is None or id(parent) not in drawn or id(node) in drawn:
            continue
        item = _Drawn(node, edge)
        drawn[id(node)] = item
        drawn[id(parent)].children.append(item)
    for item in drawn.values():
        item.children.sort(key=lambda c: c.edge.action if c.edge is not None else -1)
    return drawn[id(root)], len(drawn), len(everything)


def _place(item: _Drawn, depth: int, next_slot: list[int]) -> None:
    """Leaves get consecutive slots left to right; a parent sits above its children's middle."""
    item.y = MARGIN_PX + RADIUS_PX + depth * LAYER_PX
    if not item.children:
        item.x = MARGIN_PX + next_slot[0] * SLOT_PX
        next_slot[0] += 1
        return
    for child in item.children:
        _place(child, depth + 1, next_slot)
    item.x = (item.children[0].x + item.children[-1].x) / 2


def _walk(item: _Drawn):
    yield item
    for child in item.children:
        yield from _walk(child)


def _border_distance(item: _Drawn, ux: float, uy: float) -> float:
    """Distance from ``item``'s centre to its shape's border along the unit direction."""
    if item.node.terminal:  # a square of half side RADIUS_PX
        return RADIUS_PX / max(abs(ux), abs(uy), 1e-9)
    return float(RADIUS_PX)


def _edge_segment(parent: _Drawn, child: _Drawn) -> tuple[float, float, float, float]:
    """``(x1, y1, x2, y2)``: the edge from ``parent`` to ``child`` between their borders."""
    dx, dy = child.x - parent.x, child.y - parent.y
    length = math.hypot(dx, dy)
    ux, uy = dx / length, dy / length
    a = _border_distance(parent, ux, uy)
    b = _border_distance(child, ux, uy)
    return (parent.x + a * ux, parent.y + a * uy, child.x - b * ux, child.y - b * uy)


def _edge_svg(parent: _Drawn, child: _Drawn, limit: float, chosen: bool) -> str:
    edge = child.edge
    assert edge is not None
    width = 1.5 + 1.5 * math.log1p(edge.visits)
    dash = ' stroke-dasharray="5,4"' if edge.stop else ""
    kind = "stop" if edge.stop else "go"
    title = f"{kind} {edge.action}: Q={edge.q:.3f}, N={edge.visits}, reward={edge.reward:.3f}" + (
        " (chosen)" if chosen else ""
    )
    x1, y1, x2, y2 = _edge_segment(parent, child)
    line = f'x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}"'
    parts = []
    if chosen:
        halo = "#{:02x}{:02x}{:02x}".format(*CHOSEN)
        parts.append(
            f'<line class="chosen" {line} stroke="{halo}" stroke-width="{width + 7:.1f}"/>'
        )
    parts.append(
        f'<line class="edge {kind}" {line} stroke="{diverging_color(edge.q, limit)}" '
        f'stroke-width="{width:.1f}"{dash}><title>{escape(title)}</title></line>'
    )
    return "".join(parts)


def _node_svg(item: _Drawn, limit: float) -> str:
    """The node's shape with its action label and ``N=`` label inside it."""
    node, edge, r = item.node, item.edge, RADIUS_PX
    label = "root" if edge is None else str(edge.action)
    if node.terminal:
        assert edge is not None
        color = diverging_color(edge.reward, limit)
        title = f"stop at {edge.action}: reward={edge.reward:.3f}, N={node.visits}"
        shape = (
            f'<rect class="node terminal" x="{item.x - r:.1f}" y="{item.y - r:.1f}" '
            f'width="{2 * r}" height="{2 * r}" fill="{color}" stroke="#333"/>'
        )
    else:
        color = diverging_color(node.value, limit)
        title = f"{label}: V={node.value:.3f}, N={node.visits}, depth {node.depth}"
        shape = (
            f'<circle class="node" cx="{item.x:.1f}" cy="{item.y:.1f}" r="{r}" '
            f'fill="{color}" stroke="#333"/>'
        )
    ink = _text_color(color)
    visits = f"N={node.visits}"
    small = min(9.0, 45.0 / len(visits))  # at most 27 px wide: inside the shape
    text = (
        f'<text class="action" x="{item.x:.1f}" y="{item.y - 1:.1f}" text-anchor="middle" '
        f'font-size="{10 if edge is None else 11}" font-weight="bold" fill="{ink}">'
        f"{escape(label)}</text>"
        f'<text class="visits" x="{item.x:.1f}" y="{item.y + 9:.1f}" text-anchor="middle" '
        f'font-size="{small:g}" fill="{ink}">{visits}</text>'
    )
    return f"<g><title>{escape(title)}</title>{shape}{text}</g>"


def _legend_svg(x: float, y: float, limit: float, key: int) -> str:
    stops = "".join(
        f'<stop offset="{k / 4:.2f}" stop-color="{diverging_color(limit * (k / 2 - 1), limit)}"/>'
        for k in range(5)
    )
    return (
        f'<defs><linearGradient id="vq-scale-{key}" x1="0" x2="1">{stops}'
        "</linearGradient></defs>"
        f'<g class="legend" font-size="10"><rect x="{x}" y="{y}" width="150" height="10" '
        f'fill="url(#vq-scale-{key})" stroke="#999"/>'
        f'<text x="{x}" y="{y + 22}">{-limit:.2f}</text>'
        f'<text x="{x + 75}" y="{y + 22}" text-anchor="middle">0 (V, Q)</text>'
        f'<text x="{x + 150}" y="{y + 22}" text-anchor="end">{limit:+.2f}</text></g>'
    )


def tree_svg(root: Node, chosen: int | None, decision: int, max_nodes: int = 40) -> str:
    """The search tree under ``root`` as an inline ``<svg class="search-tree">`` (see the module
    docstring); the root edge of action ``chosen`` is highlighted in orange. ``decision`` (from
    1) is recorded as ``data-decision`` and keys the colour scale's gradient id, so several
    trees can share a page."""
    top, shown, total = _keep_most_visited(root, max_nodes)
    _place(top, 0, [0])
    items = list(_walk(top))
    values = [i.node.value for i in items if not i.node.terminal]
    values += [i.edge.q for i in items if i.edge is not None]
    limit = max([abs(v) for v in values if math.isfinite(v)] + [1e-6])
    width = max(i.x for i in items) + RADIUS_PX + MARGIN_PX
    width = max(width, 2 * MARGIN_PX + 170)
    bottom = max(i.y for i in items) + RADIUS_PX + 12
    height = bottom + 52
    edges = "".join(
        _edge_svg(item, child, limit, item is top and child.edge.action == chosen)
        for item in items
        for child in item.children
    )
    nodes = "".join(_node_svg(item, limit) for item in items)
    caption = f"{shown} of {total} tree nodes drawn (most visited first)"
    return (
        f'<svg class="search-tree" data-decision="{decision}" xmlns="http://www.w3.org/2000/svg" '
        f'width="{width:.0f}" height="{height:.0f}" viewBox="0 0 {width:.0f} {height:.0f}" '
        f'font-family="sans-serif">{edges}{nodes}'
        f"{_legend_svg(MARGIN_PX - 10, bottom + 4, limit, decision)}"
        f'<text x="{MARGIN_PX - 10}" y="{bottom + 44:.0f}" font-size="10" '
        f'fill="#555">{escape(caption)}</text></svg>'
    )


__all__ = ["diverging_color", "tree_svg"]
