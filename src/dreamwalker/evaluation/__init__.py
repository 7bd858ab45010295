"""Evaluate agents on episode splits: the runner, baseline agents and results tables.

``run_evaluation`` (in ``runner``) drives an agent over episodes into a resumable results
folder; ``agent_factory`` builds a named baseline agent for it; ``results_table_markdown``
formats aggregate metrics.
"""

from __future__ import annotations

from .agents import AGENT_NAMES, agent_factory
from .baselines import ForwardAgent, OracleAgent, RandomAgent
from .runner import EvalConfig, EvalSummary, load_results, run_evaluation
from .tables import results_table_markdown

__all__ = [
    "AGENT_NAMES",
    "EvalConfig",
    "EvalSummary",
    "ForwardAgent",
    "OracleAgent",
    "RandomAgent",
    "agent_factory",
    "load_results",
    "results_table_markdown",
    "run_evaluation",
]
