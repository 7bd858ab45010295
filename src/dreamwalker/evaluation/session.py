"""One evaluation of a benchmark split, from its request to its sealed results folder.

``evaluate(request, execution)`` is what ``dreamwalker eval`` and every experiments command
call: it rebuilds the world the benchmark was generated in, reads and selects the split's
episodes, checks every scene and checkpoint before any work, builds the run's identity
(``run_identity``: the digests of the files actually read and of every checkpoint's weights,
the agent's setting, the selection) and hands it to the runner, which refuses a folder of
another run. ``load_run`` rebuilds a finished run's setting from its ``config.json`` (for
``report``, ``verify`` and the probes).
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from ..agent_config import AgentConfig, CheckpointsConfig
from ..config import Config, from_dict
from ..config import preset as get_preset
from ..data.digest import file_digest as data_file_digest
from ..data.digest import recorded_digest
from ..data.io import read_episodes, read_ground_truth
from ..data.layout import episodes_file, ground_truth_file, scoring_episodes_file
from ..data.schema import Episode
from ..errors import UnknownEpisodeError
from ..execution import ExecutionConfig
from ..paths import ensure_output_dir
from ..world.scene import WorldConfig, scene_file
from . import language_check
from .agent_registry import AgentSpec, agent_spec
from .agents import agent_factory, build_agent, make_eval_env
from .errors import EvaluationError
from .run_identity import EpisodeSelection, RunIdentity, plain_json
from .runner import EvalConfig, EvalSummary, run_evaluation


@dataclass(frozen=True)
class EvalRequest:
    """What to evaluate: the agent ``agent`` with the whole setting ``config`` (its ``agent``
    field; the world follows the benchmark) on ``split`` of the benchmark folder ``data``,
    into ``out``. selection: which episodes. swap_instructions: give every episode another
    path's instruction (``language_check``). scene_dir: where mesh scene ids are. resume:
    go on from what ``out`` holds."""

    data: Path
    split: str
    agent: str
    out: Path
    config: Config = field(default_factory=lambda: get_preset("cpu"))
    selection: EpisodeSelection = field(default_factory=EpisodeSelection)
    swap_instructions: bool = False
    scene_dir: Path | None = None
    resume: bool = True


# --- the benchmark ----------------------------------------------------------------------------


def benchmark_config(data: Path, preset: str) -> Config:
    """The preset, with the house, navigation and viewpoint settings the benchmark in ``data``
    was generated with (from its ``benchmark.json``), so procedural scene ids rebuild the same
    houses. Rendering follows the preset."""
    return with_benchmark_world(get_preset(preset), data)


def with_benchmark_world(config: Config, data: Path) -> Config:
    """``config`` with the world the benchmark in ``data`` was generated in (rendering kept)."""
    manifest_path = Path(data) / "benchmark.json"
    if not manifest_path.is_file():
        return config
    stored = from_dict(WorldConfig, json.loads(manifest_path.read_text())["world"])
    return replace(config, world=replace(stored, render=config.world.render))


def split_episodes_file(data: Path, split: str) -> Path:
    """The file a split's episodes are scored from: a held-out split's goals file in the
    benchmark's scoring folder when it is there, else the split's episodes file."""
    scoring = scoring_episodes_file(data, split)
    path = scoring if scoring.is_file() else episodes_file(data, split)
    if not path.is_file():
        raise FileNotFoundError(f"no episodes for split {split!r}: {path} does not exist")
    return path


def split_episodes(data: Path, split: str) -> list[Episode]:
    """Episodes of a split for scoring (``split_episodes_file``). The runner hands agents only
    what they may see (``evaluation.episode_run``)."""
    return list(read_episodes(split_episodes_file(data, split)).episodes)


def split_ground_truth(data: Path, split: str) -> dict | None:
    """The split's ground truth (dense reference locations for nDTW), if the folder has it."""
    path = ground_truth_file(data, split)
    return read_ground_truth(path) if path.is_file() else None


def spread_episodes(episodes: list[Episode], count: int | None) -> list[Episode]:
    """``count`` episodes spread evenly over ``episodes`` (all of them when ``count`` is None or
    not smaller), in their order. Splits list a path's instructions together, so with fewer
    episodes than paths this takes one instruction of every few paths, from every house."""
    if count is None or count >= len(episodes):
        return list(episodes)
    picks = np.unique(np.floor(np.arange(count) * len(episodes) / count).astype(int))
    return [episodes[i] for i in picks]


def select_episodes(episodes: list[Episode], selection: EpisodeSelection) -> list[Episode]:
    """The episodes ``selection`` takes, in split order."""
    if selection.spread:
        return spread_episodes(episodes, selection.count)
    return list(episodes if selection.count is None else episodes[: selection.count])


# --- checkpoints ------------------------------------------------------------------------------


def resolved_checkpoints(spec: AgentSpec, setting: AgentConfig, preset: str) -> AgentConfig:
    """``setting`` with every checkpoint the agent loads named: one left ``None`` becomes the
    preset's shipped one (by its bare name, which holds no machine's path), so the run's
    workers and its record read the same file."""
    from ..checkpoint_io import portable_name
    from ..checkpoint_kinds import resolve

    named = {  # a missing shipped one fails here, naming the command that trains it
        kind: getattr(setting.checkpoints, kind) or portable_name(resolve(kind, None, preset))
        for kind in spec.checkpoints(setting)
    }
    return replace(setting, checkpoints=replace(setting.checkpoints, **named))


def check_checkpoints(spec: AgentSpec, setting: AgentConfig, preset: str) -> None:
    """Load every checkpoint the agent will need once, so a bad one fails in one line before
    any work starts."""
    from ..checkpoint_kinds import load

    for kind in spec.checkpoints(setting):
        load(kind, getattr(setting.checkpoints, kind), preset)


def checkpoint_digests(spec: AgentSpec, setting: AgentConfig, preset: str) -> dict[str, str]:
    """The SHA-256 (16 hex digits) of every checkpoint file the agent loads, by kind (empty
    for agents without learned parts): the digest its card records, which every load checks
    (``check_checkpoints`` runs first), or the file's own for a card from before digests."""
    from ..checkpoint_io import DIGEST_FIELD, file_digest
    from ..checkpoint_kinds import load_card, resolve

    checkpoints: CheckpointsConfig = setting.checkpoints
    found = {}
    for kind in spec.checkpoints(setting):
        path = resolve(kind, getattr(checkpoints, kind), preset)
        # Loading checked the file against its card's digest; an older card has none.
        recorded = load_card(kind, path).get(DIGEST_FIELD)
        found[kind] = (recorded or file_digest(path))[:16]
    return found


# --- identity and the run -----------------------------------------------------------------------


def run_identity(request: EvalRequest, config: Config, episodes_path: Path) -> RunIdentity:
    """The identity of the run ``request`` asks for, with ``config`` its resolved setting
    (benchmark world, named checkpoints) and ``episodes_path`` the episodes file read."""
    spec = agent_spec(request.agent)
    read = spec.fields_read - {"checkpoints"}  # the weights count by digest, not by name
    setting = {k: v for k, v in plain_json(asdict(config.agent)).items() if k in read}
    truth = ground_truth_file(request.data, request.split)
    return RunIdentity(
        split=request.split,
        agent=request.agent,
        setting=setting,
        checkpoints=checkpoint_digests(spec, config.agent, config.preset),
        benchmark=recorded_digest(request.data),
        episodes_file=data_file_digest(episodes_path),
        ground_truth_file=data_file_digest(truth) if truth.is_file() else None,
        world=plain_json({"world": asdict(config.world), "env": asdict(config.env)}),
        swap_instructions=request.swap_instructions,
        selection=request.selection,
    )


@dataclass(frozen=True)
class PreparedRun:
    """A request made ready to run: its resolved ``config``, the selected ``episodes`` and
    the ``EvalConfig`` the runner takes."""

    config: Config
    episodes: list[Episode]
    eval_config: EvalConfig


def prepare(request: EvalRequest) -> PreparedRun:
    """Everything ``evaluate`` checks and builds before the first episode: the benchmark's
    world, the selected episodes, every scene and checkpoint (each a one-line error), and the
    run's identity."""
    spec = agent_spec(request.agent)  # an unknown name fails here
    asked = with_benchmark_world(request.config, request.data)
    config = replace(asked, agent=resolved_checkpoints(spec, asked.agent, asked.preset))
    path = split_episodes_file(request.data, request.split)
    episodes = select_episodes(list(read_episodes(path).episodes), request.selection)
    if not episodes:
        raise EvaluationError(f"{path}: split {request.split!r} has no episodes to evaluate")
    if request.swap_instructions:
        episodes = language_check.swap_instructions(episodes)
    for scene_id in sorted({episode.scene_id for episode in episodes}):
        scene_file(scene_id, request.scene_dir)  # fail before any work if a scene is missing
    check_checkpoints(spec, config.agent, config.preset)
    eval_config = EvalConfig(
        identity=run_identity(request, config, path),
        output_dir=str(request.out),
        resume=request.resume,
        source={
            "data": str(request.data),
            "scene_dir": None if request.scene_dir is None else str(request.scene_dir),
            "preset": config.preset,
        },
        config=json.loads(asked.to_json()),  # as asked: the identity names the weights
    )
    return PreparedRun(config, episodes, eval_config)


def evaluate(request: EvalRequest, execution: ExecutionConfig | None = None) -> EvalSummary:
    """Evaluate ``request`` (see the module doc) and return the runner's summary."""
    execution = execution or ExecutionConfig()
    agent_spec(request.agent)  # an unknown name fails before any folder is made
    ensure_output_dir(request.out)  # and an unwritable folder before any work
    prepared = prepare(request)
    config = prepared.config
    make_env = partial(
        make_eval_env,
        config.world,
        config.env,
        request.scene_dir,
        config.agent.semantics,
        config.agent.checkpoints.segmenter,
        config.preset,
    )
    return run_evaluation(
        prepared.eval_config,
        execution,
        prepared.episodes,
        make_env,
        agent_factory(request.agent, config.agent, config.preset),
        split_ground_truth(request.data, request.split),
    )


def check_finished_run(request: EvalRequest) -> None:
    """Refuse ``request.out`` when ``evaluate(request)`` would not resume it (it holds
    another run's results), naming the first field that differs, so a finished folder is
    never reused for a run it is not."""
    from .results_file import resumed_run_id

    resumed_run_id(Path(request.out), prepare(request).eval_config.identity)


# --- a finished run -----------------------------------------------------------------------------


@dataclass(frozen=True)
class RunSetup:
    """What ``dreamwalker eval`` recorded in a results folder, rebuilt: the benchmark folder,
    split, the run's whole ``config`` (its ``agent`` field is the agent's setting), the agent's
    name, the split's episodes as the run had them (selection and swap applied), the folder
    the scenes are under and the recorded identity."""

    run_dir: Path
    data: Path
    split: str
    config: Config
    agent: str
    episodes: list[Episode]
    scene_dir: Path | None
    identity: dict[str, Any] = field(default_factory=dict)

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

    def request(self, out: Path, count: int | None = None) -> EvalRequest:
        """A request that reruns this run (its first ``count`` selected episodes) into
        ``out``."""
        recorded = EpisodeSelection(**self.identity.get("selection", {}))
        selection = recorded if count is None else _first_of(recorded, count)
        return EvalRequest(
            data=self.data,
            split=self.split,
            agent=self.agent,
            out=out,
            config=self.config,
            selection=selection,
            swap_instructions=bool(self.identity.get("swap_instructions")),
            scene_dir=self.scene_dir,
            resume=False,
        )


def _first_of(selection: EpisodeSelection, count: int) -> EpisodeSelection:
    """A selection of the first ``count`` episodes ``selection`` takes (only without spread,
    where the first of a smaller spread are other episodes)."""
    if selection.spread:
        raise ValueError("the first N episodes of a spread selection are not a selection")
    wanted = count if selection.count is None else min(count, selection.count)
    return EpisodeSelection(count=wanted)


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
    source = recorded.get("source") or {}
    if "data" not in source:
        raise ValueError(
            f"{path}: field 'source.data' is missing (the run predates it, or was not written "
            "by `dreamwalker eval`); rerun the evaluation"
        )
    for field_name in ("split", "agent", "config", "identity"):
        if not recorded.get(field_name):
            raise ValueError(
                f"{path}: field {field_name!r} is missing (the run predates it); rerun the "
                "evaluation"
            )
    try:
        config = from_dict(Config, recorded["config"])
    except (TypeError, ValueError) as error:
        raise ValueError(f"{path}: field 'config': {error}") from None
    data = Path(source["data"])
    scene_dir = source.get("scene_dir")
    split = str(recorded["split"])
    identity = dict(recorded["identity"])
    selection = EpisodeSelection(**identity.get("selection", {}))
    episodes = select_episodes(split_episodes(data, split), selection)
    if identity.get("swap_instructions"):
        episodes = language_check.swap_instructions(episodes)
    return RunSetup(
        run_dir=Path(run_dir),
        data=data,
        split=split,
        config=config,
        agent=str(recorded["agent"]),
        episodes=episodes,
        scene_dir=None if scene_dir is None else Path(scene_dir),
        identity=identity,
    )


def eval_config(preset: str, fields: dict, assignments: list[str] | tuple = ()) -> Config:
    """The preset's config with each ``{dotted field: value}`` of ``fields`` that is not
    ``None`` set (paths become strings), then every ``"field=value"`` of ``assignments``."""
    from ..config import apply_overrides, override

    config = get_preset(preset)
    for path, value in fields.items():
        if value is not None:
            config = override(config, path, str(value) if isinstance(value, Path) else value)
    return apply_overrides(config, assignments)


__all__ = [
    "EvalRequest",
    "PreparedRun",
    "RunSetup",
    "benchmark_config",
    "check_finished_run",
    "eval_config",
    "evaluate",
    "load_run",
    "prepare",
    "select_episodes",
    "split_episodes",
    "split_ground_truth",
    "spread_episodes",
    "with_benchmark_world",
]
