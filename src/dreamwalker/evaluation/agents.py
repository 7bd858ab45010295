"""Agents by name, built in a form worker processes can pickle.

``agent_factory(name, agent_config, preset)`` returns a top-level callable ``env -> Agent``
that the runner sends to its workers, and ``make_eval_env`` the environment they run in (with
predicted or true semantics). What each agent is, reads and needs is in ``agent_registry``;
privileged agents (the oracle, perfect-distance, perfect imagination, the true-distance probe)
read the environment's scene or geodesics, all others only observations and the instruction.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

from ..agent_config import AgentConfig
from ..protocols import Agent
from ..world.env import EnvConfig, VLNCEEnv
from ..world.scene import WorldConfig
from .agent_registry import AGENT_NAMES, agent_spec


def build_agent(
    name: str, env: VLNCEEnv, agent: AgentConfig | None = None, preset: str = "cpu"
) -> Agent:
    """Build the named agent for ``env`` from its whole setting ``agent`` (default: the
    ``AgentConfig`` defaults); checkpoints left ``None`` there are the shipped ones of
    ``preset``. Only privileged agents are handed ``env``'s scene or geodesics."""
    return agent_spec(name).build(env, agent or AgentConfig(), preset)


def agent_factory(name: str, agent: AgentConfig | None = None, preset: str = "cpu"):
    """A picklable ``env -> Agent`` for the runner's workers (an unknown name fails here)."""
    agent_spec(name)
    return partial(build_agent, name, agent=agent or AgentConfig(), preset=preset)


def make_eval_env(
    world: WorldConfig,
    env_config: EnvConfig,
    scene_dir: str | Path | None,
    semantics: str = "predicted",
    segmenter: str | None = None,
    preset: str = "cpu",
):
    """The evaluation environment (picklable through ``functools.partial``): ``VLNCEEnv``, its
    observations' ``semantic`` predicted by the segmenter (``segmenter``, default the shipped
    one of ``preset``) unless ``semantics`` is ``ground-truth``."""
    env = VLNCEEnv(world, env_config, scene_dir)
    if semantics == "ground-truth":
        return env
    from ..perception.predicted_semantics import predicted_semantics_env

    return predicted_semantics_env(env, segmenter, preset)


__all__ = ["AGENT_NAMES", "agent_factory", "build_agent", "make_eval_env"]
