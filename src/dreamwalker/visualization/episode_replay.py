"""Replaying one episode of an evaluation run for its report.

Agents and environments are deterministic per episode, so running the run's Dreamwalker agent
again (with ``keep_trees``) gives back the recorded trajectory together with every decision's
search tree; tuned greedy (``--agent tuned-greedy``) runs the episode too, for comparison. Progress bars (rich) count
each agent's actions.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

from ..actions import MAX_EPISODE_ACTIONS
from ..evaluation.episode_run import reference_path, run_episode
from ..evaluation.results_file import load_results

# ``RunSetup`` and ``split_ground_truth`` are moving to ``evaluation.session`` (issue 25).
from ..evaluation.session import RunSetup, split_ground_truth


@dataclass
class EpisodeReplay:
    """The replayed episode: Dreamwalker's record (``run_episode``'s dict: actions, trajectory
    ``[T, 3]`` metres, metrics) and agent (its ``records`` and ``searches`` kept), tuned greedy's
    record, the episode and its scene."""

    episode: Any
    record: dict
    agent: Any
    greedy: dict
    scene: Any


class _Watched:
    """An agent that reports each action it takes to ``on_act``."""

    def __init__(self, agent, on_act: Callable[[], None]):
        self.agent = agent
        self.on_act = on_act
        self.privileged = getattr(agent, "privileged", False)

    def reset(self, episode) -> None:
        self.agent.reset(episode)

    def act(self, observations) -> int:
        action = self.agent.act(observations)
        self.on_act()
        return action


class Bars:
    """``bars(description, total)`` is a context yielding ``advance()`` (one more done); the
    bar ends full, at the count reached (``total`` may be a guess). Silent without a rich
    ``Progress``."""

    def __init__(self, progress: Progress | None):
        self.progress = progress

    @contextmanager
    def __call__(self, description: str, total: int) -> Iterator[Callable[[], None]]:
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
def progress_bars(enabled: bool) -> Iterator[Bars]:
    """``Bars`` on the console when ``enabled``, silent ones otherwise."""
    if not enabled:
        yield Bars(None)
        return
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn())
    with Progress(*columns) as progress:
        yield Bars(progress)


def recorded_record(run_dir: Path, episode_id) -> dict | None:
    """The episode's line of the run's ``episodes.jsonl``, or None when it has none."""
    for row in load_results(run_dir):
        if str(row.get("episode_id")) == str(episode_id):
            return row
    return None


def replay_episode(setup: RunSetup, episode, recorded: dict | None, bars: Bars) -> EpisodeReplay:
    """Run ``episode`` again with the run's Dreamwalker (keeping its trees) and with tuned greedy
    (``--agent tuned-greedy``); ``recorded`` (the episode's recorded line, if any) sizes the first bar."""
    reference = reference_path(episode, split_ground_truth(setup.data, setup.split))
    env = setup.make_env()
    agent = setup.build_agent(env)
    agent.keep_trees = True
    total = len((recorded or {}).get("actions") or []) or MAX_EPISODE_ACTIONS
    with bars("Dreamwalker (actions)", total) as advance:
        record = run_episode(env, _Watched(agent, advance), episode, reference)
    scene = env.scene
    # The fair comparison: greedy selection with its rules tuned as hard as the planner's.
    greedy_agent = setup.build_agent(env, "tuned-greedy")
    with bars("tuned greedy (actions)", MAX_EPISODE_ACTIONS) as advance:
        greedy = run_episode(env, _Watched(greedy_agent, advance), episode, reference)
    return EpisodeReplay(episode, record, agent, greedy, scene)


def trajectory_check(record: dict, recorded: dict | None) -> tuple[str, str]:
    """``(state, sentence)``: whether the replayed trajectory equals the recorded one; state
    is ``match``, ``differs`` or ``unrecorded``."""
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


__all__ = [
    "Bars",
    "EpisodeReplay",
    "progress_bars",
    "recorded_record",
    "replay_episode",
    "trajectory_check",
]
