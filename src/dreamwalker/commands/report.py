"""``dreamwalker report RUN EPISODE``: an HTML page that shows how Dreamwalker planned one
episode of an evaluation run (the paper's Fig. 6).

The episode is rebuilt: agents and environments are deterministic per episode, so running the
run's Dreamwalker agent again (with ``keep_trees``) on the episode gives back the recorded
trajectory together with every decision's search tree. The page shows the episode's metrics
(recorded and rebuilt), a top-down map with Dreamwalker's and the greedy agent's paths, and per
decision the search tree, the root's Q and N per action and the imagined panoramas along the
two best branches beside the real ones the agent saw when it went there.
"""

from __future__ import annotations

import re
from contextlib import contextmanager
from dataclasses import asdict, dataclass
from html import escape
from pathlib import Path
from typing import Any

import numpy as np
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

from ..actions import MAX_EPISODE_ACTIONS
from ..evaluation.episode_run import reference_path, run_episode
from ..evaluation.results_file import load_results
from ..evaluation.session import RunSetup, load_run, split_ground_truth
from ..parallel import torch_threads
from ..planning.mcts import Edge, Node, SearchResult
from ..world_model.imagination import DreamState
from .report_drawing import (
    IMAGE_LOAD_CHECK,
    PAGE_STYLE,
    PageImages,
    figure_html,
    legend_html,
    metrics_table_html,
    q_table_html,
    save_episode_map,
    tree_svg,
)

BRANCH_STEPS = 3
"""Imagined steps shown per branch."""
TREE_NODES = 40
"""Most tree nodes drawn per decision."""


def write_episode_report(
    run_dir: Path, episode_id: str, out: Path | None = None, progress: bool = True
) -> Path:
    """Write the interpretability page of one episode of a Dreamwalker evaluation run; return
    the path of the HTML file.

    ``run_dir`` is a results folder written by ``dreamwalker eval`` with the ``dreamwalker``
    agent; ``episode_id`` one of its split's episodes. The episode is run again with the run's
    agent settings (and once with the greedy agent, for comparison) and the page shows: the
    instruction and the recorded and rebuilt metrics (and whether the rebuilt trajectory equals
    the one in ``episodes.jsonl``), a top-down map with both paths and the numbered decision
    points, and for every decision the search tree (nodes coloured by V, edges by Q), the root's
    Q and N per action, and the imagined panoramas along the best and the runner-up branch
    beside the real panoramas seen later at those waypoints.

    The page goes to ``out`` (default ``run_dir/report/episode_<id>.html``) and its images to
    the folder beside it named after it (``episode_<id>_files/``), linked by relative paths, so
    the two can be moved together; that folder also holds each searched decision's tree as a
    standalone ``tree_K.svg`` (K from 1). ``progress`` shows progress bars on the console.

    Raises ``FileNotFoundError`` when ``run_dir`` is not a results folder, ``ValueError`` when
    its agent is not Dreamwalker and ``KeyError`` when the split has no such episode.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"run folder {run_dir} does not exist")
    setup = load_run(run_dir)
    if setup.agent != "dreamwalker":
        raise ValueError(
            f"{run_dir}: the report explains Dreamwalker's planning, but this run's agent is "
            f"{setup.agent!r}; give a run of `dreamwalker eval --agent dreamwalker`"
        )
    episode = setup.episode(episode_id)
    name = re.sub(r"[^A-Za-z0-9_.-]", "_", str(episode.episode_id))
    out = Path(out) if out is not None else run_dir / "report" / f"episode_{name}.html"
    files = out.parent / f"{out.stem}_files"
    files.mkdir(parents=True, exist_ok=True)
    recorded = _recorded_record(run_dir, episode.episode_id)
    with torch_threads(1), _progress(progress) as bar:
        episode_run = _rebuild(setup, episode, recorded, bar)
        page = _page(setup, episode_run, recorded, files, bar)
    out.write_text(page, encoding="utf-8")
    return out


def report_trees(page: Path) -> list[Path]:
    """The standalone tree files (``tree_K.svg``) written beside the report ``page``, in
    decision order."""
    files = Path(page).parent / f"{Path(page).stem}_files"
    return sorted(files.glob("tree_*.svg"), key=lambda path: int(path.stem.split("_")[1]))


# --- rebuilding the episode ----------------------------------------------------------------


@dataclass
class _EpisodeRun:
    """The rebuilt episode: Dreamwalker's record and agent (trees kept), the greedy agent's
    record, the episode and its scene."""

    episode: Any
    record: dict
    agent: Any
    greedy: dict
    scene: Any


class _Watched:
    """An agent that reports each action it takes to ``on_act``."""

    def __init__(self, agent, on_act):
        self.agent = agent
        self.on_act = on_act
        self.privileged = getattr(agent, "privileged", False)

    def reset(self, episode) -> None:
        self.agent.reset(episode)

    def act(self, observations) -> int:
        action = self.agent.act(observations)
        self.on_act()
        return action


def _recorded_record(run_dir: Path, episode_id) -> dict | None:
    """The episode's line of ``episodes.jsonl``, or None when the run has none for it."""
    for row in load_results(run_dir):
        if str(row.get("episode_id")) == str(episode_id):
            return row
    return None


def _rebuild(setup: RunSetup, episode, recorded: dict | None, bar) -> _EpisodeRun:
    """Run the episode again with the run's Dreamwalker (keeping its trees) and the greedy
    agent."""
    reference = reference_path(episode, split_ground_truth(setup.data, setup.split))
    env = setup.make_env()
    agent = setup.build_agent(env)
    agent.keep_trees = True
    total = len((recorded or {}).get("actions") or []) or MAX_EPISODE_ACTIONS
    with bar("Dreamwalker (actions)", total) as advance:
        record = run_episode(env, _Watched(agent, advance), episode, reference)
    scene = env.scene
    greedy_agent = setup.build_agent(env, "greedy")
    with bar("greedy agent (actions)", MAX_EPISODE_ACTIONS) as advance:
        greedy = run_episode(env, _Watched(greedy_agent, advance), episode, reference)
    return _EpisodeRun(episode, record, agent, greedy, scene)


class _Bar:
    """``bar(description, total)`` is a context yielding ``advance()`` (one more done); the
    bar ends full, at the count reached (``total`` is a guess for an agent's actions)."""

    def __init__(self, progress: Progress | None):
        self.progress = progress

    @contextmanager
    def __call__(self, description: str, total: int):
        progress = self.progress
        if progress is None:
            yield lambda: None
            return
        task = progress.add_task(description, total=total)
        done = [0]

        def advance() -> None:
            done[0] += 1
            progress.update(task, completed=done[0])

        yield advance
        progress.update(task, total=max(done[0], 1), completed=max(done[0], 1))


@contextmanager
def _progress(enabled: bool):
    if not enabled:
        yield _Bar(None)
        return
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn())
    with Progress(*columns) as progress:
        yield _Bar(progress)


def _trajectory_check(record: dict, recorded: dict | None) -> tuple[str, str]:
    """``(state, sentence)``: whether the rebuilt trajectory equals the recorded one; state is
    ``match``, ``differs`` or ``unrecorded``."""
    if recorded is None:
        return "unrecorded", "The run's episodes.jsonl has no line for this episode."
    if record["actions"] == recorded.get("actions") and record["trajectory"] == recorded.get(
        "trajectory"
    ):
        return "match", (
            f"The rebuilt trajectory equals the recorded one ({len(record['actions'])} actions)."
        )
    mine, theirs = record["trajectory"], recorded.get("trajectory") or []
    first = next(
        (i for i, (a, b) in enumerate(zip(mine, theirs, strict=False)) if a != b),
        min(len(mine), len(theirs)),
    )
    return "differs", (
        f"The rebuilt trajectory DIFFERS from the recorded one: {len(mine)} vs "
        f"{len(theirs)} positions, first difference at position {first}. The trees below "
        "explain the rebuilt episode, not the recorded one."
    )


# --- branches along the tree ---------------------------------------------------------------


@dataclass(frozen=True)
class _Step:
    """One imagined step of a branch: the edge taken, the tree node reached, its imagined
    panorama, and the real panorama there (node id, state, how it was matched) if any."""

    edge: Edge
    node: Node
    dream: DreamState
    real_node: int | None
    real: DreamState | None
    match: str


def _ranked_actions(result: SearchResult) -> list[int]:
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
    merge radius."""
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


def _branch(edge: Edge, root: Node, real: dict[int, DreamState]) -> list[_Step]:
    """Up to ``BRANCH_STEPS`` imagined steps from the root edge ``edge``, following the most
    visited non-stop edge at each node (none when ``edge`` is a stop)."""
    steps: list[_Step] = []
    while edge is not None and not edge.stop and edge.child is not None:
        node = edge.child
        graph = node.state.graph
        dream = node.state.dreams[graph.current]
        real_node, real_state, how = _real_view(dream, graph.current, root, real)
        steps.append(_Step(edge, node, dream, real_node, real_state, how))
        if len(steps) >= BRANCH_STEPS:
            break
        edge = _next_edge(node)
    return steps


# --- the page ------------------------------------------------------------------------------


def _seen_at(records, node: int, after: int) -> str:
    later = [k for k in range(after + 1, len(records)) if records[k].node == node]
    return f"seen at decision {later[0] + 1}" if later else "seen on the last arrival"


def _branch_html(
    title: str, key: str, edge: Edge, t: int, run: _EpisodeRun, images: PageImages
) -> str:
    """One branch of decision ``t`` from the root edge ``edge``: per imagined step the imagined
    panorama and, below it, the real one seen later at that waypoint (or "not visited")."""
    records, root = run.agent.records, run.agent.searches[t].root
    head = f"<h4>{escape(title)}</h4>"
    if edge.stop:
        note = f"a stop at node {edge.action} (Q={edge.q:.3f}): nothing is imagined"
        return f'<div class="branch">{head}<p>{escape(note)}</p></div>'
    cells = []
    for k, step in enumerate(_branch(edge, root, run.agent.observed), start=1):
        imagined = step.dream.imagined_steps
        caption = (
            f"step {k}: node {step.edge.action}, Q={step.edge.q:.3f}, V={step.node.value:.3f}, "
            f"N={step.node.visits}; imagined {imagined} step{'s' if imagined != 1 else ''} "
            "from a real view"
        )
        cell = figure_html(
            images.panorama(step.dream, f"d{t + 1:02d}_{key}_{k}.png"), caption, "dream"
        )
        if step.real is None:
            cell += '<p class="not-visited">real view: not visited</p>'
        else:
            real_caption = (
                f"real view at node {step.real_node} ({step.match}; "
                f"{_seen_at(records, step.real_node, t)})"
            )
            cell += figure_html(images.real(step.real_node, step.real), real_caption, "real")
        cells.append(f'<div class="step">{cell}</div>')
    return f'<div class="branch">{head}<div class="steps">{"".join(cells)}</div></div>'


def _decision_html(t: int, run: _EpisodeRun, images: PageImages) -> str:
    """Decision ``t``'s section: facts, tree, Q/N table, the real view now and two branches."""
    record, result = run.agent.records[t], run.agent.searches[t]
    if result is None:
        return (
            f'<section id="decision-{t + 1}"><h2>Decision {t + 1}</h2><p>The agent stands at node '
            f"{record.node} after {record.actions_before} actions. Final stop: the budget was "
            f"about to run out, so it walks to node {record.decision.node}, the visited node "
            "with the best stop score, and stops there, without a search.</p></section>"
        )
    decision, root = record.decision, result.root
    verb = "stop at" if decision.stop else "go to"
    facts = (
        f"The agent stands at node {record.node} after {record.actions_before} actions. "
        f"Chosen: <b>{verb} node {decision.node}</b>{' (a stop)' if decision.stop else ''}. "
        f"Root: N={root.visits}, V={root.value:.3f}, D(s)={root.d_value:.2f} m; "
        f"{result.transitions} transitions imagined."
    )
    now = root.state.dreams.get(record.node)
    here = ""
    if now is not None:
        caption = f"real view at node {record.node} (now)"
        here = figure_html(images.real(record.node, now), caption, "real")
    ranked = _ranked_actions(result)
    edges = [root.edges[a] for a in ranked if a in root.edges]
    names = (("best", "best"), ("runner-up", "second"))
    branches = "".join(
        _branch_html(f"{name} branch: {'stop' if e.stop else 'go'} {e.action}", key, e, t, run,
                     images)
        for (name, key), e in zip(names, edges, strict=False)
    )  # fmt: skip
    if not edges:
        branches = "<p>This search imagined nothing (horizon 0: greedy on F<sub>d</sub>).</p>"
    tree = tree_svg(root, decision.node, t + 1, TREE_NODES)
    images.tree(tree, t + 1)
    return (
        f'<section class="decision" id="decision-{t + 1}"><h2>Decision {t + 1}</h2>'
        f'<p>{facts}</p><div class="row"><div class="tree">{tree}</div>'
        f"<div>{q_table_html(result, ranked, decision.node)}{here}</div></div>"
        f"{branches}</section>"
    )


def _map_html(run: _EpisodeRun, images: PageImages) -> str:
    episode = run.episode
    groups: dict[int, list[int]] = {}
    where: dict[int, np.ndarray] = {}
    for t, record in enumerate(run.agent.records):
        groups.setdefault(record.node, []).append(t + 1)
        where.setdefault(record.node, np.asarray(record.position)[[0, 2]])
    points = {",".join(map(str, ts)): where[node] for node, ts in groups.items()}
    reference = None
    if episode.reference_path:
        reference = np.asarray(episode.reference_path, dtype=np.float64)[:, [0, 2]]
    goal = episode.goal_position
    save_episode_map(
        run.scene,
        {
            "Dreamwalker": np.asarray(run.record["trajectory"])[:, [0, 2]],
            "greedy": np.asarray(run.greedy["trajectory"])[:, [0, 2]],
        },
        reference,
        np.asarray(episode.start_position)[[0, 2]],
        None if goal is None else np.asarray(goal)[[0, 2]],
        points,
        images.folder / "map.png",
    )
    ends = "the reference path in dark blue from the green start to the red goal"
    if reference is None:
        ends = "the start and goal (named points)"
    caption = (
        "Top-down map: Dreamwalker's rebuilt path and the greedy agent's path (legend below the "
        f"map), {ends}, and the decision points (yellow, numbered by decision; a node decided "
        "at more than once lists each)."
    )
    return figure_html(images.src("map.png"), caption, "map")


def _page(setup: RunSetup, run: _EpisodeRun, recorded: dict | None, files: Path, bar) -> str:
    episode = run.episode
    images = PageImages(files)
    state, sentence = _trajectory_check(run.record, recorded)
    metrics = {
        "recorded (episodes.jsonl)": None if recorded is None else recorded.get("metrics"),
        "rebuilt": run.record["metrics"],
        "greedy agent": run.greedy["metrics"],
    }
    sections = []
    with bar("drawing decisions", len(run.agent.records)) as advance:
        map_figure = _map_html(run, images)
        for t in range(len(run.agent.records)):
            sections.append(_decision_html(t, run, images))
            advance()
    title = f"Dreamwalker, episode {episode.episode_id}"
    links = " ".join(f'<a href="#decision-{t}">{t}</a>' for t in range(1, len(sections) + 1))
    return (
        f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{escape(title)}</title>'
        f"{PAGE_STYLE}</head><body><h1>{escape(title)}</h1>"
        f"<p>Run <code>{escape(str(setup.run_dir))}</code> (split {escape(setup.split)}, "
        f"scene {escape(str(episode.scene_id))}); agent settings "
        f"<code>{escape(str(asdict(setup.config.agent)))}</code>.</p>"
        f'<blockquote class="instruction">{escape(episode.instruction.instruction_text)}'
        f"</blockquote>{metrics_table_html(metrics)}"
        f'<p id="trajectory-check" class="check-{state}" data-trajectory="{state}">'
        f"{escape(sentence)}</p>{map_figure}{legend_html(run.agent.search_config)}"
        f'<p class="nav">Decisions: {links}</p>{"".join(sections)}{IMAGE_LOAD_CHECK}'
        "</body></html>"
    )


__all__ = ["report_trees", "write_episode_report"]
