"""Every agent ``dreamwalker eval`` can run, in one registry.

An ``AgentSpec`` says what an agent is: its name, how it is built from its setting, which
``AgentConfig`` fields its behaviour depends on, which checkpoints it loads and whether it is
privileged (reads the simulator's scene, geodesics or ground-truth semantics). The CLI's
choices and help text, a results folder's identity (``evaluation.run_identity``), the
checkpoint checks before a run and the privileged-access test all read this table, so adding
an agent is one entry here.

Builders take ``(env, setting, preset)`` and return a ``protocols.Agent``; they import their
agent's module when called, so reading the registry loads no network code.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields, replace

from ..agent_config import AgentConfig, GreedyConfig
from ..protocols import Agent

Builder = Callable[..., Agent]
"""``build(env, setting: AgentConfig, preset: str) -> Agent``."""


_DREAMWALKER_FIELDS = frozenset(f.name for f in fields(AgentConfig)) - {
    "greedy",
    "tuned_greedy",
    "forward_steps",
}
_WAYPOINT_LOOP = frozenset({"seed", "semantics", "checkpoints", "loop", "engine"})


@dataclass(frozen=True)
class AgentSpec:
    """One agent of the registry.

    name: what ``--agent`` takes. summary: one line for help texts. build: the builder.
    fields_read: the ``AgentConfig`` fields its behaviour depends on; a results folder is the
    same run as another setting when these agree (a change to Dreamwalker's search does not
    make a greedy folder stale). checkpoints: the checkpoint kinds it loads for a setting (``checkpoint_kinds.KINDS``).
    privileged: whether, with that setting, it reads what a real agent cannot (the scene,
    geodesic distances, ground-truth semantics).
    """

    name: str
    summary: str
    build: Builder
    fields_read: frozenset[str]
    checkpoints: Callable[[AgentConfig], tuple[str, ...]]
    privileged: Callable[[AgentConfig], bool]


# --- builders -------------------------------------------------------------------------------


def _build_random(env, setting: AgentConfig, preset: str) -> Agent:
    from .baselines import RandomAgent

    return RandomAgent(seed=setting.seed)


def _build_forward(env, setting: AgentConfig, preset: str) -> Agent:
    from .baselines import ForwardAgent

    return ForwardAgent(num_forward=setting.forward_steps)


def _build_oracle(env, setting: AgentConfig, preset: str) -> Agent:
    from .baselines import OracleAgent
    from .scene_access import SceneFollower

    return OracleAgent(env, SceneFollower(env))


def _waypoint_predictor(setting: AgentConfig, preset: str):
    from ..checkpoint_kinds import load, resolve
    from ..onnx_engine import accelerate_waypoint_predictor

    given = setting.checkpoints.waypoints
    predictor = load("waypoints", given, preset, fresh=True)  # the engine swaps its parts
    weights = resolve("waypoints", given, preset)
    return accelerate_waypoint_predictor(predictor, weights, setting.engine)


def _distance_function(setting: AgentConfig, preset: str):
    from ..checkpoint_kinds import load, resolve
    from ..onnx_engine import accelerate_distance

    given = setting.checkpoints.distance
    distance = load("distance", given, preset, fresh=True)  # the engine swaps its parts
    weights = resolve("distance", given, preset)
    if setting.open_vocabulary:
        distance.open_vocabulary()
    return accelerate_distance(distance, weights, setting.engine)


def _build_perfect_distance(env, setting: AgentConfig, preset: str) -> Agent:
    from ..planning.agents import PerfectDistanceAgent

    return PerfectDistanceAgent(env, _waypoint_predictor(setting, preset), setting.loop)


def _greedy_with(rules: GreedyConfig, setting: AgentConfig, preset: str) -> Agent:
    from ..planning.agents import GreedyAgent

    return GreedyAgent(
        _distance_function(setting, preset),
        _waypoint_predictor(setting, preset),
        replace(setting.loop, final_stop=rules.final_stop),
        stop_radius_m=rules.stop_radius_m,
        patience=rules.patience,
        stop_probability=rules.stop_probability,
        scope=rules.scope,
    )


def _build_greedy(env, setting: AgentConfig, preset: str) -> Agent:
    return _greedy_with(setting.greedy, setting, preset)


def _build_tuned_greedy(env, setting: AgentConfig, preset: str) -> Agent:
    return _greedy_with(setting.tuned_greedy, setting, preset)


def _build_dreamwalker(env, setting: AgentConfig, preset: str) -> Agent:
    from ..planning.dreamwalker_agent import DreamwalkerAgent, DreamwalkerRules
    from .scene_access import build_imagination

    predictor = _waypoint_predictor(setting, preset)
    probe = setting.true_distance_fraction > 0
    return DreamwalkerAgent(
        _distance_function(setting, preset),
        predictor,
        build_imagination(setting, env, predictor, preset),
        replace(setting.search, seed=setting.seed),
        setting.loop,
        true_distance_fraction=setting.true_distance_fraction,
        env=env if probe else None,  # the probe alone reads the simulator
        rules=DreamwalkerRules(
            setting.patience,
            setting.stop_probability,
            setting.arrival_reuse_m,
            setting.scope,
            setting.true_distance_stop,
        ),
    )


# --- what each agent needs and sees ---------------------------------------------------------


def _none(setting: AgentConfig) -> tuple[str, ...]:
    return ()


def _with_segmenter(kinds: tuple[str, ...]) -> Callable[[AgentConfig], tuple[str, ...]]:
    """The ``kinds``, plus the segmenter when the agent sees predicted semantics."""

    def needed(setting: AgentConfig) -> tuple[str, ...]:
        return kinds + (("segmenter",) if setting.semantics == "predicted" else ())

    return needed


def _never(setting: AgentConfig) -> bool:
    return False


def _always(setting: AgentConfig) -> bool:
    return True


def _sees_ground_truth(setting: AgentConfig) -> bool:
    return setting.semantics == "ground-truth"


def _dreamwalker_privileged(setting: AgentConfig) -> bool:
    return (
        _sees_ground_truth(setting)
        or setting.imagination == "perfect"
        or setting.true_distance_fraction > 0
    )


AGENTS: dict[str, AgentSpec] = {
    spec.name: spec
    for spec in (
        AgentSpec(
            "random",
            "uniformly random actions",
            _build_random,
            frozenset({"seed"}),
            _none,
            _never,
        ),
        AgentSpec(
            "forward",
            "walks straight ahead, then stops",
            _build_forward,
            frozenset({"forward_steps"}),
            _none,
            _never,
        ),
        AgentSpec(
            "oracle",
            "follows the shortest path to the goal (privileged)",
            _build_oracle,
            frozenset(),
            _none,
            _always,
        ),
        AgentSpec(
            "perfect-distance",
            "learned waypoints, true distances (privileged)",
            _build_perfect_distance,
            _WAYPOINT_LOOP,
            _with_segmenter(("waypoints",)),
            _always,
        ),
        AgentSpec(
            "greedy",
            "greedy selection by F_d",
            _build_greedy,
            _WAYPOINT_LOOP | {"greedy", "open_vocabulary"},
            _with_segmenter(("waypoints", "distance")),
            _sees_ground_truth,
        ),
        AgentSpec(
            "tuned-greedy",
            "greedy selection by F_d, its stop rules tuned on val_unseen",
            _build_tuned_greedy,
            _WAYPOINT_LOOP | {"tuned_greedy", "open_vocabulary"},
            _with_segmenter(("waypoints", "distance")),
            _sees_ground_truth,
        ),
        AgentSpec(
            "dreamwalker",
            "MCTS in imagination",
            _build_dreamwalker,
            _DREAMWALKER_FIELDS,
            _with_segmenter(("waypoints", "distance", "synthesizer")),
            _dreamwalker_privileged,
        ),
    )
}
"""The agents by name, in the order help texts list them."""

AGENT_NAMES = tuple(AGENTS)


def agent_spec(name: str) -> AgentSpec:
    """The registry's entry for ``name``; a ``ValueError`` listing the agents when unknown."""
    try:
        return AGENTS[name]
    except KeyError:
        raise ValueError(
            f"unknown agent {name!r}; choose one of {', '.join(AGENT_NAMES)}"
        ) from None


def agents_help() -> str:
    """The agents and what each is, for ``--agent``'s help text."""
    return "; ".join(f"{spec.name} ({spec.summary})" for spec in AGENTS.values())


def fields_read_by(agent: str) -> frozenset[str]:
    """The ``AgentConfig`` fields the named agent reads."""
    return agent_spec(agent).fields_read


__all__ = [
    "AGENTS",
    "AGENT_NAMES",
    "AgentSpec",
    "agent_spec",
    "agents_help",
    "fields_read_by",
]
