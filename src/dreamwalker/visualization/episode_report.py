"""The HTML page that shows how Dreamwalker planned one episode of an evaluation run (the
paper's Fig. 6): the run's settings that differ from its preset, the instruction, the recorded
and rebuilt metrics, a top-down map with Dreamwalker's and tuned greedy's paths, and per
decision the search tree, the root's Q and N per action and the imagined panoramas along the
two best branches beside the real ones the agent saw when it went there.
"""

from __future__ import annotations

import re
from html import escape
from pathlib import Path

import numpy as np

# ``load_run`` and ``RunSetup`` are moving to ``evaluation.session`` (issue 25).
from ..evaluation.session import RunSetup, load_run
from ..parallel import torch_threads
from ..paths import ensure_output_dir
from ..planning.mcts import Edge
from .episode_map import save_episode_map
from .episode_replay import (
    EpisodeReplay,
    progress_bars,
    recorded_record,
    replay_episode,
    trajectory_check,
)
from .report_branches import branch, ranked_actions
from .report_page import (
    IMAGE_LOAD_CHECK,
    PAGE_STYLE,
    PageImages,
    figure_html,
    legend_html,
    metrics_table_html,
    q_table_html,
    settings_table_html,
)
from .search_tree import tree_svg

TREE_NODES = 40
"""Most tree nodes drawn per decision."""


def write_episode_report(
    run_dir: Path, episode_id: str, out: Path | None = None, progress: bool = True
) -> Path:
    """Write the interpretability page of one episode of a Dreamwalker evaluation run; return
    the path of the HTML file.

    ``run_dir`` is a results folder written by ``dreamwalker eval`` with the ``dreamwalker``
    agent; ``episode_id`` one of its split's episodes. The episode is run again with the run's
    agent settings (and once with tuned greedy, for comparison); see the module docstring
    for what the page shows.

    The page goes to ``out`` (default ``run_dir/report/episode_<id>.html``) and its images to
    the folder beside it named after it (``episode_<id>_files/``), linked by relative paths, so
    the two can be moved together; that folder also holds each searched decision's tree as a
    standalone ``tree_K.svg`` (K from 1). ``progress`` shows progress bars on the console.

    Raises ``FileNotFoundError`` when ``run_dir`` is not a results folder, ``ValueError`` when
    its agent is not Dreamwalker, ``KeyError`` when the split has no such episode and
    ``OutputFolderError`` when the page's folder cannot be written; all before the replay.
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
    ensure_output_dir(out.parent)
    files = ensure_output_dir(out.parent / f"{out.stem}_files")
    recorded = recorded_record(run_dir, episode.episode_id)
    with torch_threads(1), progress_bars(progress) as bars:
        replay = replay_episode(setup, episode, recorded, bars)
        state = trajectory_check(replay.record, recorded)
        images = PageImages(files)
        with bars("drawing decisions", len(replay.agent.records)) as advance:
            figure = _map_html(replay, images)
            sections = []
            for t in range(len(replay.agent.records)):
                sections.append(_decision_html(t, replay, images))
                advance()
    metrics = {
        "recorded (episodes.jsonl)": None if recorded is None else recorded.get("metrics"),
        "rebuilt": replay.record["metrics"],
        "tuned greedy": replay.greedy["metrics"],
    }
    page = _page(setup, replay, state, metrics_table_html(metrics), figure, sections)
    out.write_text(page, encoding="utf-8")
    return out


def report_trees(page: Path) -> list[Path]:
    """The standalone tree files (``tree_K.svg``) written beside the report ``page``, in
    decision order."""
    files = Path(page).parent / f"{Path(page).stem}_files"
    return sorted(files.glob("tree_*.svg"), key=lambda path: int(path.stem.split("_")[1]))


def _seen_at(records, node: int, after: int) -> str:
    later = [k for k in range(after + 1, len(records)) if records[k].node == node]
    return f"seen at decision {later[0] + 1}" if later else "seen on the last arrival"


def _branch_html(
    title: str, key: str, edge: Edge, t: int, replay: EpisodeReplay, images: PageImages
) -> str:
    """One branch of decision ``t`` from the root edge ``edge``: per imagined step the imagined
    panorama and, below it, the real one seen later at that waypoint (or "not visited")."""
    records, root = replay.agent.records, replay.agent.searches[t].root
    head = f"<h4>{escape(title)}</h4>"
    if edge.stop:
        note = f"a stop at node {edge.action} (Q={edge.q:.3f}): nothing is imagined"
        return f'<div class="branch">{head}<p>{escape(note)}</p></div>'
    cells = []
    for k, step in enumerate(branch(edge, root, replay.agent.observed), start=1):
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


def _decision_html(t: int, replay: EpisodeReplay, images: PageImages) -> str:
    """Decision ``t``'s section: facts, tree, Q/N table, the real view now and two branches."""
    record, result = replay.agent.records[t], replay.agent.searches[t]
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
    ranked = ranked_actions(result)
    edges = [root.edges[a] for a in ranked if a in root.edges]
    names = (("best", "best"), ("runner-up", "second"))
    branches = "".join(
        _branch_html(f"{name} branch: {'stop' if e.stop else 'go'} {e.action}", key, e, t,
                     replay, images)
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


def _map_html(replay: EpisodeReplay, images: PageImages) -> str:
    """The map figure: both agents' paths, the reference path, start, goal and the decision
    points (a node decided at more than once is named by each decision)."""
    episode = replay.episode
    groups: dict[int, list[int]] = {}
    where: dict[int, np.ndarray] = {}
    for t, record in enumerate(replay.agent.records):
        groups.setdefault(record.node, []).append(t + 1)
        where.setdefault(record.node, np.asarray(record.position)[[0, 2]])
    points = {",".join(map(str, ts)): where[node] for node, ts in groups.items()}
    reference = None
    if episode.reference_path:
        reference = np.asarray(episode.reference_path, dtype=np.float64)[:, [0, 2]]
    goal = episode.goal_position
    save_episode_map(
        replay.scene,
        {
            "Dreamwalker": np.asarray(replay.record["trajectory"])[:, [0, 2]],
            "tuned greedy": np.asarray(replay.greedy["trajectory"])[:, [0, 2]],
        },
        reference,
        np.asarray(episode.start_position)[[0, 2]],
        None if goal is None else np.asarray(goal)[[0, 2]],
        points,
        images.folder / "map.png",
    )
    caption = (
        "Top-down map: Dreamwalker's rebuilt path and tuned greedy's path beside the "
        "reference path (each path keeps its own lane, so shared corridors show every path), "
        "the start and goal, and the decision points numbered by decision (a node decided at "
        "more than once lists each). The key and a scale bar are below the map."
    )
    return figure_html(images.src("map.png"), caption, "map")


def _page(
    setup: RunSetup,
    replay: EpisodeReplay,
    state: tuple[str, str],
    metrics: str,
    figure: str,
    sections: list[str],
) -> str:
    """The whole page: header, settings, instruction, metrics, trajectory check, map, legend
    and the decision ``sections``."""
    episode = replay.episode
    check, sentence = state
    title = f"Dreamwalker, episode {episode.episode_id}"
    links = " ".join(f'<a href="#decision-{t}">{t}</a>' for t in range(1, len(sections) + 1))
    return (
        f'<!DOCTYPE html><html><head><meta charset="utf-8"><title>{escape(title)}</title>'
        f"{PAGE_STYLE}</head><body><h1>{escape(title)}</h1>"
        f"<p>Run <code>{escape(str(setup.run_dir))}</code> (split {escape(setup.split)}, "
        f"scene {escape(str(episode.scene_id))}, preset {escape(setup.config.preset)}).</p>"
        f"{settings_table_html(setup.config)}"
        f'<blockquote class="instruction">{escape(episode.instruction.instruction_text)}'
        f"</blockquote>{metrics}"
        f'<p id="trajectory-check" class="check-{check}" data-trajectory="{check}">'
        f"{escape(sentence)}</p>{figure}{legend_html(replay.agent.search_config)}"
        f'<p class="nav">Decisions: {links}</p>{"".join(sections)}{IMAGE_LOAD_CHECK}'
        "</body></html>"
    )


__all__ = ["TREE_NODES", "report_trees", "write_episode_report"]
