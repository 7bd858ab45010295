"""Pieces of the episode report's HTML page: its header table of the settings that differ from
the preset, the metrics and Q tables, figures, the legend of the trees, the style, and the
folder of images beside the page."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, is_dataclass
from html import escape
from pathlib import Path
from urllib.parse import quote

from ..config import Config
from ..config import preset as get_preset
from ..planning.mcts import SearchConfig, SearchResult
from ..world_model.imagination import DreamState
from .panorama import equirect_picture, save_picture


def _flatten(value, prefix: str = "") -> dict[str, object]:
    """A nested dataclass or dict as ``{"a.b.c": leaf}``; lists and tuples are leaves (as
    lists, so that a run's JSON-loaded config compares equal to a preset's tuples)."""
    if is_dataclass(value) and not isinstance(value, type):
        value = asdict(value)
    if isinstance(value, dict):
        out: dict[str, object] = {}
        for key in sorted(value, key=str):
            out.update(_flatten(value[key], f"{prefix}{key}."))
        return out
    return {prefix[:-1]: json.loads(json.dumps(value))}


def preset_differences(config: Config) -> list[tuple[str, object, object]]:
    """The settings of ``config`` that differ from its preset's
    (``dreamwalker.config.preset(config.preset)``): ``(dotted name, preset value, run value)``
    sorted by name; a setting only one side has shows ``None`` on the other."""
    mine, theirs = _flatten(config), _flatten(get_preset(config.preset))
    return [
        (name, theirs.get(name), mine.get(name))
        for name in sorted(set(mine) | set(theirs))
        if mine.get(name) != theirs.get(name)
    ]


def _setting_text(value) -> str:
    return "—" if value is None else json.dumps(value) if not isinstance(value, str) else value


def settings_table_html(config: Config) -> str:
    """The run's settings that differ from its preset as a small table (setting, preset value,
    this run's value), or a sentence when there are none."""
    differences = preset_differences(config)
    name = escape(config.preset)
    if not differences:
        return f'<p class="settings">Every setting is the <b>{name}</b> preset\'s.</p>'
    rows = "".join(
        f"<tr><th>{escape(key)}</th><td>{escape(_setting_text(old))}</td>"
        f"<td>{escape(_setting_text(new))}</td></tr>"
        for key, old, new in differences
    )
    return (
        f'<table class="settings"><caption>Settings that differ from the {name} preset'
        f"</caption><tr><th>setting</th><th>{name} preset</th><th>this run</th></tr>{rows}"
        "</table>"
    )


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
    """Saves the page's pictures in its files folder (``folder``, beside the page) and gives
    their relative ``src``; each real view is written once."""

    def __init__(self, folder: Path):
        self.folder = folder
        self._real: dict[int, str] = {}

    def src(self, name: str) -> str:
        """The relative URL of file ``name`` of the folder, seen from the page beside it."""
        return quote(f"{self.folder.name}/{name}")

    def panorama(self, dream: DreamState, name: str) -> str:
        """Save ``dream``'s equirectangular panorama (its covered rows, labelled by heading) as
        ``name``; return its ``src``."""
        picture = equirect_picture(
            dream.panorama.rgb[0].detach().cpu().numpy(),
            dream.panorama.valid[0].detach().cpu().numpy(),
        )
        save_picture(picture, self.folder / name)
        return self.src(name)

    def tree(self, svg: str, decision: int) -> Path:
        """Save decision ``decision``'s tree (``tree_svg``) as a standalone ``tree_K.svg``."""
        path = self.folder / f"tree_{decision}.svg"
        path.write_text('<?xml version="1.0" encoding="utf-8"?>\n' + svg + "\n", "utf-8")
        return path

    def real(self, node: int, dream: DreamState) -> str:
        """The ``src`` of the real view at graph node ``node`` (saved on first use)."""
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
table.settings th, table.settings td { text-align: left; font-size: 0.9em; }
table.settings caption { text-align: left; font-size: 0.9em; color: #444; }
tr.chosen { background: #ffe2a8; font-weight: bold; }
.row, .steps { display: flex; gap: 1.5em; align-items: flex-start; flex-wrap: wrap; }
.tree { overflow-x: auto; max-width: 100%; }
figure { margin: 0.3em 0; }
figure img { width: 384px; display: block; border: 1px solid #999; }
figure.map img { width: auto; max-width: 100%; }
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
        "Inside each node: the action (graph node id) and the visit count N. Hover for "
        "values.</p>"
        "<p>The imagined panoramas follow the root's best and runner-up actions by Q, then at "
        "each state the most visited non-stop action; beside each, the real panorama the agent "
        "saw when it later went to that waypoint, if it did. Panoramas show the rows the "
        "cameras cover, with what lies ahead in the middle; the band above names each view's "
        "direction (degrees clockwise of the agent's heading).</p></div>"
    )


__all__ = [
    "IMAGE_LOAD_CHECK",
    "METRICS",
    "PAGE_STYLE",
    "PageImages",
    "figure_html",
    "legend_html",
    "metrics_table_html",
    "preset_differences",
    "q_table_html",
    "settings_table_html",
]
