"""``dreamwalker eval``: run an agent over a benchmark split."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..agent_config import AgentConfig
from ..checkpoint_kinds import KINDS, load
from ..config import Config, apply_overrides, from_dict, override
from ..config import preset as get_preset
from ..data.digest import recorded_digest
from ..data.io import read_episodes, read_ground_truth
from ..data.layout import episodes_file, ground_truth_file, scoring_episodes_file
from ..data.schema import Episode
from ..errors import UnknownEpisodeError
from ..evaluation import language_check
from ..evaluation.agents import (
    DISTANCE_AGENTS,
    WAYPOINT_AGENTS,
    agent_factory,
    build_agent,
    make_eval_env,
)
from ..evaluation.results_file import check_same_run
from ..evaluation.runner import EvalSummary, run_evaluation
from ..evaluation.tables import results_table_markdown
from ..paths import ensure_output_dir
from ..world.scene import WorldConfig, scene_file


def benchmark_config(data: Path, preset: str) -> Config:
    """The preset, with the house, navigation and viewpoint settings the benchmark in ``data``
    was generated with (from its ``benchmark.json``), so procedural scene ids rebuild the same
    houses. Rendering follows the preset."""
    config = get_preset(preset)
    manifest_path = Path(data) / "benchmark.json"
    if not manifest_path.is_file():
        return config
    stored = from_dict(WorldConfig, json.loads(manifest_path.read_text())["world"])
    world = replace(stored, render=config.world.render)
    return replace(config, world=world)


def split_episodes(data: Path, split: str) -> list[Episode]:
    """Episodes of a split for scoring: a held-out split is scored with its goals from the
    benchmark's scoring folder (``scoring/test/test_goals.json.gz``) when the folder has them.
    The runner hands agents only what they may see (``evaluation.episode_run``)."""
    scoring = scoring_episodes_file(data, split)
    path = scoring if scoring.is_file() else episodes_file(data, split)
    if not path.is_file():
        raise FileNotFoundError(f"no episodes for split {split!r}: {path} does not exist")
    return list(read_episodes(path).episodes)


def spread_episodes(episodes: list[Episode], count: int | None) -> list[Episode]:
    """``count`` episodes spread evenly over ``episodes`` (all of them when ``count`` is None or
    not smaller), in their order. Splits list a path's instructions together, so with fewer
    episodes than paths this takes one instruction of every few paths, from every house."""
    if count is None or count >= len(episodes):
        return list(episodes)
    if count <= 0:
        return []
    picks = np.unique(np.floor(np.arange(count) * len(episodes) / count).astype(int))
    return [episodes[i] for i in picks]


def split_ground_truth(data: Path, split: str) -> dict | None:
    """The split's ground truth (dense reference locations for nDTW), if the folder has it."""
    path = ground_truth_file(data, split)
    return read_ground_truth(path) if path.is_file() else None


def run_eval_summary(
    *,
    data: Path,
    split: str,
    agent: str,
    out: Path,
    config: Config | None = None,
    preset: str = "cpu",
    workers: int = 2,
    resume: bool = True,
    max_episodes: int | None = None,
    spread: bool = False,
    scene_dir: Path | None = None,
    swap_instructions: bool = False,
    backend: str = "local",
    address: str | None = None,
) -> EvalSummary:
    """Evaluate the agent named ``agent`` on one split of the benchmark in ``data``; returns
    the runner's summary. Its whole setting is ``config.agent`` (default: ``preset``'s), with
    the world the benchmark was generated in; the results folder records the resolved config.
    ``swap_instructions`` gives every episode another path's instruction
    (``evaluation.language_check``). ``max_episodes`` takes the first episodes, or with
    ``spread`` that many spread evenly over the split (one per path where it can, across all
    houses). ``backend`` and ``address`` say where the episodes run (``run_evaluation``)."""
    config = config or get_preset(preset)
    config = replace(config, world=benchmark_config(data, config.preset).world)
    settings = config.agent
    make_agent = agent_factory(agent, settings, config.preset)  # an unknown name fails here
    episodes = split_episodes(data, split)
    episodes = spread_episodes(episodes, max_episodes) if spread else episodes[:max_episodes]
    if swap_instructions:
        episodes = language_check.swap_instructions(episodes)
    for scene_id in sorted({episode.scene_id for episode in episodes}):
        scene_file(scene_id, scene_dir)  # fail before any work if a scene is missing
    check_checkpoints(agent, settings, config.preset)
    folder = ensure_output_dir(out)
    make_env = partial(
        make_eval_env,
        config.world,
        config.env,
        scene_dir,
        settings.semantics,
        settings.checkpoints.segmenter,
        config.preset,
    )
    return run_evaluation(
        episodes,
        make_env,
        make_agent,
        folder,
        agent_kwargs=recorded_agent_kwargs(agent, config),
        benchmark={
            "data": str(data),
            "digest": recorded_digest(data),
            "preset": config.preset,
            "scene_dir": None if scene_dir is None else str(scene_dir),
            "swap_instructions": swap_instructions,
            "episodes": "spread" if spread else "first",
            "max_episodes": max_episodes,
        },
        workers=workers,
        resume=resume,
        progress=True,
        split=split,
        agent=agent,
        ground_truth=split_ground_truth(data, split),
        resolved_config=json.loads(config.to_json()),
        backend=backend,
        address=address,
    )


def recorded_agent_kwargs(agent: str, config: Config) -> dict[str, Any]:
    """What a results folder records as the agent's arguments: the preset, the whole agent
    setting and the digests of the checkpoints it reads (``checkpoint_digests``)."""
    settings = config.agent
    return {
        "preset": config.preset,
        "agent": asdict(settings),
        **_digests_entry(checkpoint_digests(agent, settings, config.preset)),
    }


def check_finished_run(folder: Path, *, split: str, agent: str, config: Config) -> None:
    """Refuse a results folder that ``run_eval_summary`` with these arguments would not resume
    (another split, agent, agent setting or checkpoint), naming the first field that differs,
    so a finished folder is never reused for a run it is not."""
    check_same_run(
        folder, split=split, agent=agent, agent_kwargs=recorded_agent_kwargs(agent, config)
    )


def eval_config(preset: str, fields: dict, assignments: list[str] | tuple = ()) -> Config:
    """The preset's config with each ``{dotted field: value}`` of ``fields`` that is not
    ``None`` set (paths become strings), then every ``"field=value"`` of ``assignments``."""
    config = get_preset(preset)
    for path, value in fields.items():
        if value is not None:
            config = override(config, path, str(value) if isinstance(value, Path) else value)
    return apply_overrides(config, assignments)


def check_checkpoints(agent: str, settings: AgentConfig, preset: str) -> None:
    """Load every checkpoint the agent will need once, so a bad one fails in one line before
    any work starts."""
    checkpoints = settings.checkpoints
    if agent in WAYPOINT_AGENTS:
        load("waypoints", checkpoints.waypoints, preset)
    if agent in DISTANCE_AGENTS:
        load("distance", checkpoints.distance, preset)
    if agent == "dreamwalker":
        load("synthesizer", checkpoints.synthesizer, preset)
    if settings.semantics == "predicted":
        load("segmenter", checkpoints.segmenter, preset)


def _digests_entry(digests: dict[str, str]) -> dict[str, dict[str, str]]:
    # Left out when empty, so the folders of agents without learned parts keep their key set.
    return {"checkpoint_digests": digests} if digests else {}


def checkpoint_digests(agent: str, settings: AgentConfig, preset: str) -> dict[str, str]:
    """The SHA-256 (16 hex digits) of every checkpoint file the agent's results depend on, by
    kind (empty for agents without learned parts). Recorded with a run, so that a folder made
    with other weights (a shipped checkpoint retrained since, say) is never resumed."""
    from ..checkpoint_io import checkpoint_path, file_digest

    checkpoints = settings.checkpoints
    needed: dict[str, tuple[str | None, Path]] = {}
    if agent in WAYPOINT_AGENTS:
        needed["waypoints"] = (checkpoints.waypoints, KINDS["waypoints"].shipped_path(preset))
        if settings.semantics == "predicted":
            needed["segmenter"] = (checkpoints.segmenter, KINDS["segmenter"].shipped_path(preset))
    if agent in DISTANCE_AGENTS:
        needed["distance"] = (checkpoints.distance, KINDS["distance"].shipped_path(preset))
    if agent == "dreamwalker" and settings.imagination == "learned":
        needed["synthesizer"] = (checkpoints.synthesizer, KINDS["synthesizer"].shipped_path(preset))
    return {
        kind: file_digest(checkpoint_path(given) if given else shipped)[:16]
        for kind, (given, shipped) in needed.items()
    }


def run_eval(**kwargs) -> str:
    """Evaluate (arguments as ``run_eval_summary``) and return the summary as a markdown table."""
    summary = run_eval_summary(**kwargs)
    return results_table_markdown({kwargs["agent"]: summary.metrics})


@dataclass(frozen=True)
class RunSetup:
    """What ``dreamwalker eval`` recorded in a results folder, rebuilt: the benchmark folder,
    split, the run's whole ``config`` (its ``agent`` field is the agent's setting), the agent's
    name, the split's episodes (scoring goals included) and the folder the scenes are under."""

    run_dir: Path
    data: Path
    split: str
    config: Config
    agent: str
    episodes: list[Episode]
    scene_dir: Path | None

    def episode(self, episode_id: str) -> Episode:
        """The episode with this id; ``UnknownEpisodeError`` (a ``KeyError``) naming the run and
        split when it is not there."""
        for episode in self.episodes:
            if str(episode.episode_id) == str(episode_id):
                return episode
        raise UnknownEpisodeError(
            f"{self.run_dir}: split {self.split!r} of {self.data} has no episode {episode_id!r}"
        )

    def make_env(self):
        """The environment the run was evaluated in (with its semantics setting)."""
        settings = self.config.agent
        return make_eval_env(
            self.config.world,
            self.config.env,
            self.scene_dir,
            settings.semantics,
            settings.checkpoints.segmenter,
            self.config.preset,
        )

    def build_agent(self, env, name: str | None = None):
        """The run's agent (or the agent ``name``) with the run's agent setting."""
        return build_agent(name or self.agent, env, self.config.agent, self.config.preset)


def load_run(run_dir: Path) -> RunSetup:
    """Rebuild the setting of a ``dreamwalker eval`` results folder from its ``config.json``.
    Raises ``FileNotFoundError`` / ``ValueError`` naming the file and the field when the folder
    was not written by ``dreamwalker eval`` (or by a version that did not record it)."""
    path = Path(run_dir) / "config.json"
    if not path.is_file():
        raise FileNotFoundError(f"{run_dir} is not a results folder: {path} does not exist")
    try:
        recorded = json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as error:
        raise ValueError(f"{path}: not valid JSON ({error})") from None
    benchmark = recorded.get("benchmark") or {}
    if "data" not in benchmark:
        raise ValueError(
            f"{path}: field 'benchmark.data' is missing (the run predates it, or was not written "
            "by `dreamwalker eval`); rerun the evaluation"
        )
    for field_name in ("split", "agent", "config"):
        if not recorded.get(field_name):
            raise ValueError(
                f"{path}: field {field_name!r} is missing (the run predates it); rerun the "
                "evaluation"
            )
    try:
        config = from_dict(Config, recorded["config"])
    except (TypeError, ValueError) as error:
        raise ValueError(f"{path}: field 'config': {error}") from None
    data = Path(benchmark["data"])
    scene_dir = benchmark.get("scene_dir")
    split = str(recorded["split"])
    episodes = split_episodes(data, split)
    if benchmark.get("swap_instructions"):
        episodes = language_check.swap_instructions(episodes)
    return RunSetup(
        run_dir=Path(run_dir),
        data=data,
        split=split,
        config=config,
        agent=str(recorded["agent"]),
        episodes=episodes,
        scene_dir=None if scene_dir is None else Path(scene_dir),
    )
