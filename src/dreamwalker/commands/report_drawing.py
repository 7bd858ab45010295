"""Pictures and page pieces for ``dreamwalker report``: a search tree as an inline SVG, the
episode's top-down map and panorama PNGs, the tables, legend and style of the page.

The tree is drawn in layers (root on top, one row per imagined step). Nodes are circles
coloured by ``V`` on a diverging red-white-blue scale (red: bad, blue: good) that is shared with
the edges, coloured by ``Q``; a stop edge is dashed and ends in a square (its terminal child).
Only the ``max_nodes`` most visited nodes are drawn, so that big trees stay readable: a node is
drawn only when its parent is, and the hidden ones are counted in the caption.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from html import escape
from pathlib import Path
from urllib.parse import quote

import numpy as np
from PIL import Image

from ..planning.mcts import Edge, Node, SearchConfig, SearchResult
from ..world.topdown import save_png, topdown_map
from ..world_model.imagination import DreamState

NEGATIVE = (178, 24, 43)
NEUTRAL = (247, 247, 247)
POSITIVE = (33, 102, 172)
CHOSEN = (255, 170, 0)
SLOT_PX = 38
LAYER_PX = 78
RADIUS_PX = 13
MARGIN_PX = 30


def diverging_color(value: float, limit: float) -> str:
    """``value`` on the red-white-blue scale over ``[-limit, limit]`` as ``#rrggbb``."""
    t = 0.0 if limit <= 0 or not math.isfinite(value) else max(-1.0, min(1.0, value / limit))
    end = POSITIVE if t > 0 else NEGATIVE
    rgb = [round(n + (e - n) * abs(t)) for n, e in zip(NEUTRAL, end, strict=True)]
    return "#{:02x}{:02x}{:02x}".format(*rgb)


@dataclass
class _Drawn:
    """A tree node placed on the picture: the node, the edge that led to it (None at the
    root), its drawn children and its position."""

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
    item.y = MARGIN_PX + depth * LAYER_PX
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


def _edge_svg(parent: _Drawn, child: _Drawn, limit: float, chosen: bool) -> str:
    edge = child.edge
    assert edge is not None
    width = 1.5 + 1.5 * math.log1p(edge.visits)
    dash = ' stroke-dasharray="5,4"' if edge.stop else ""
    kind = "stop" if edge.stop else "go"
    title = f"{kind} {edge.action}: Q={edge.q:.3f}, N={edge.visits}, reward={edge.reward:.3f}" + (
        " (chosen)" if chosen else ""
    )
    line = f'x1="{parent.x:.1f}" y1="{parent.y:.1f}" x2="{child.x:.1f}" y2="{child.y:.1f}"'
    parts = []
    if chosen:
        halo = "#{:02x}{:02x}{:02x}".format(*CHOSEN)
        parts.append(f'<line {line} stroke="{halo}" stroke-width="{width + 7:.1f}"/>')
    parts.append(
        f'<line class="edge {kind}" {line} stroke="{diverging_color(edge.q, limit)}" '
        f'stroke-width="{width:.1f}"{dash}><title>{escape(title)}</title></line>'
    )
    return "".join(parts)


def _node_svg(item: _Drawn, limit: float) -> str:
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
    text = (
        f'<text x="{item.x:.1f}" y="{item.y + 4:.1f}" text-anchor="middle" '
        f'font-size="{10 if edge is None else 11}">{escape(label)}</text>'
        f'<text x="{item.x:.1f}" y="{item.y + r + 12:.1f}" text-anchor="middle" '
        f'font-size="10" fill="#444">N={node.visits}</text>'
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
    docstring); the root edge of action ``chosen`` is highlighted."""
    top, shown, total = _keep_most_visited(root, max_nodes)
    _place(top, 0, [0])
    items = list(_walk(top))
    values = [i.node.value for i in items if not i.node.terminal]
    values += [i.edge.q for i in items if i.edge is not None]
    limit = max([abs(v) for v in values if math.isfinite(v)] + [1e-6])
    width = max(i.x for i in items) + MARGIN_PX + 10
    width = max(width, 2 * MARGIN_PX + 170)
    bottom = max(i.y for i in items) + RADIUS_PX + 20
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


def save_equirect_png(rgb, path: Path, min_width_px: int = 384) -> Path:
    """Write an equirectangular ``rgb`` ``[1, H, W, 3]`` (or ``[H, W, 3]``) in 0..1 as a PNG,
    enlarged by a whole factor (nearest neighbour) to at least ``min_width_px`` wide."""
    array = np.asarray(rgb.detach().cpu().numpy() if hasattr(rgb, "detach") else rgb)
    array = array.reshape(array.shape[-3:])
    pixels = (np.clip(array, 0.0, 1.0) * 255).round().astype(np.uint8)
    scale = max(1, math.ceil(min_width_px / pixels.shape[1]))
    image = Image.fromarray(pixels)
    if scale > 1:
        image = image.resize((pixels.shape[1] * scale, pixels.shape[0] * scale), Image.NEAREST)
    path.parent.mkdir(parents=True, exist_ok=True)
    image.save(path)
    return path


def save_episode_map(
    scene,
    paths: dict[str, np.ndarray],
    reference_xz: np.ndarray | None,
    start_xz: np.ndarray,
    goal_xz: np.ndarray | None,
    decision_points: dict[str, np.ndarray],
    path: Path,
) -> Path:
    """The scene's top-down map with the agents' planar ``paths`` (name -> ``[N, 2]``), the
    reference path (start and goal marked at its ends) and the named decision points; with no
    reference path, the start and goal are named points."""
    points = {name: tuple(np.asarray(xz, dtype=np.float64)) for name, xz in decision_points.items()}
    if reference_xz is None or len(reference_xz) == 0:
        points["start"] = tuple(np.asarray(start_xz, dtype=np.float64))
        if goal_xz is not None:
            points["goal"] = tuple(np.asarray(goal_xz, dtype=np.float64))
    image = topdown_map(
        scene.layout,
        scene.navigator.grid,
        scene.mesh,
        path_xz=reference_xz,
        extra_paths=paths,
        points=points,
    )
    return save_png(image, path)


# --- pieces of the page ------------------------------------------------------------------

METRICS = (("ne", "NE (m)"), ("sr", "SR"), ("osr", "OSR"), ("spl", "SPL"), ("ndtw", "nDTW"),
           ("tl", "TL (m)"), ("steps", "steps"))  # fmt: skip


def _fmt(value) -> str:
    if value is None:
        return "—"
    if isinstance(value, int):
        return str(value)
    return "nan" if not math.isfinite(float(value)) else f"{float(value):.2f}"


def metrics_table_html(rows: dict[str, dict | None]) -> str:
    """One row of episode metrics per name (``None``: a row of dashes)."""
    head = "".join(f"<th>{label}</th>" for _, label in METRICS)
    body = []
    for name, metrics in rows.items():
        cells = "".join(
            f"<td>{_fmt(None if metrics is None else metrics.get(k))}</td>" for k, _ in METRICS
        )
        body.append(f"<tr><th>{escape(name)}</th>{cells}</tr>")
    return f'<table class="metrics"><tr><th></th>{head}</tr>{"".join(body)}</table>'


class PageImages:
    """Saves the page's PNGs (and each tree as an SVG file) in its files folder and gives their
    relative ``src``."""

    def __init__(self, folder: Path):
        self.folder = folder
        self._real: dict[int, str] = {}

    def src(self, name: str) -> str:
        """The relative URL of file ``name`` of the folder, seen from the page beside it."""
        return quote(f"{self.folder.name}/{name}")

    def panorama(self, dream: DreamState, name: str) -> str:
        save_equirect_png(dream.panorama.rgb, self.folder / name)
        return self.src(name)

    def tree(self, svg: str, decision: int) -> Path:
        """Save decision ``decision``'s tree (``tree_svg``) as a standalone ``tree_K.svg``."""
        path = self.folder / f"tree_{decision}.svg"
        path.write_text('<?xml version="1.0" encoding="utf-8"?>\n' + svg + "\n", "utf-8")
        return path

    def real(self, node: int, dream: DreamState) -> str:
        if node not in self._real:
            self._real[node] = self.panorama(dream, f"real_node_{node}.png")
        return self._real[node]


def figure_html(src: str, caption: str, kind: str) -> str:
    """An ``<img>`` with its caption, of CSS class ``kind``."""
    return (
        f'<figure class="{kind}"><img src="{escape(src)}" alt="{escape(caption)}">'
        f"<figcaption>{escape(caption)}</figcaption></figure>"
    )


def q_table_html(result: SearchResult, order: list[int], chosen: int) -> str:
    """The root's ``Q`` and ``N`` per action of a search ``result`` (actions in ``order``) with
    each action's kind (go or stop), reward (where the tree has the edge) and ``F_d``; the
    ``chosen`` action's row is highlighted."""
    root = result.root
    rows = []
    for action in order:
        edge = root.edges.get(action)
        stop = edge.stop if edge is not None else bool(root.state.graph.is_visited(action))
        reward = "—" if edge is None else f"{edge.reward:.3f}"
        mark = ' class="chosen"' if action == chosen else ""
        rows.append(
            f"<tr{mark}><td>{action}</td><td>{'stop' if stop else 'go'}</td>"
            f"<td>{result.q[action]:.3f}</td><td>{result.visits.get(action, 0)}</td>"
            f"<td>{reward}</td><td>{float(root.distances[action]):.2f}</td></tr>"
        )
    return (
        '<table class="q"><tr><th>action</th><th></th><th>Q</th><th>N</th><th>R</th>'
        f"<th>F<sub>d</sub> (m)</th></tr>{''.join(rows)}</table>"
    )


IMAGE_LOAD_CHECK = """<script>
window.addEventListener("load", function () {
  var images = Array.prototype.slice.call(document.images);
  var loaded = images.filter(function (i) { return i.complete && i.naturalWidth > 0; });
  document.body.dataset.imagesLoaded = loaded.length + "/" + images.length;
});
</script>"""

PAGE_STYLE = """<style>
body { font-family: sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0; }
td, th { border: 1px solid #ccc; padding: 2px 8px; text-align: right; }
tr.chosen { background: #ffe2a8; font-weight: bold; }
.row, .steps { display: flex; gap: 1.5em; align-items: flex-start; flex-wrap: wrap; }
.tree { overflow-x: auto; max-width: 100%; }
figure { margin: 0.3em 0; }
figure img { image-rendering: pixelated; width: 384px; display: block; border: 1px solid #999; }
figure.map img { width: auto; max-width: 100%; image-rendering: auto; }
figcaption { font-size: 0.8em; color: #444; max-width: 384px; }
.not-visited { color: #888; font-style: italic; width: 384px; }
section.decision { border-top: 2px solid #ddd; margin-top: 1.5em; }
.check-match { color: #060; } .check-differs { color: #b00; font-weight: bold; }
.legend-text { font-size: 0.9em; max-width: 60em; }
</style>"""


def legend_html(c: SearchConfig) -> str:
    """What V, Q, the colours and the shapes mean, with the search's settings ``c``."""
    return (
        '<div class="legend-text"><p><b>How to read the trees.</b> Each decision runs '
        f"{c.iterations} MCTS simulations of at most {c.horizon} imagined steps in the world "
        "model. <b>V(s)</b> is the mean discounted return of the simulations through a state "
        "(its own rollout averaged with its children's backed-up values); "
        f"<b>Q(s, a) = R(s, a) + γ·V(s')</b> with γ = {c.gamma}, where R of a go is the decrease "
        "of D(s) = min F<sub>d</sub> over the visited nodes and R of a stop is "
        f"+{c.stop_reward} within {c.stop_radius_m} m of the goal (by F<sub>d</sub>) and "
        f"−{c.stop_reward} otherwise. Circles are states, coloured by V; lines are actions, "
        "coloured by Q and thicker with more visits; dashed lines to squares are stops (the "
        "square is coloured by its reward); the orange halo marks the chosen root action. "
        "Labels: the action (graph node id) and the visit count N. Hover for values.</p>"
        "<p>The imagined panoramas follow the root's best and runner-up actions by Q, then at "
        "each state the most visited non-stop action; beside each, the real panorama the agent "
        "saw when it later went to that waypoint, if it did.</p></div>"
    )


__all__ = [
    "IMAGE_LOAD_CHECK",
    "PAGE_STYLE",
    "PageImages",
    "diverging_color",
    "figure_html",
    "legend_html",
    "metrics_table_html",
    "q_table_html",
    "save_episode_map",
    "save_equirect_png",
    "tree_svg",
]
