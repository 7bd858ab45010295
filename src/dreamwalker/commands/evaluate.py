"""``dreamwalker eval``: run an agent over a benchmark split (``evaluation.session``)."""

from __future__ import annotations

from ..evaluation.session import EvalRequest, evaluate
from ..evaluation.tables import results_table_markdown
from ..execution import ExecutionConfig


def run_eval(request: EvalRequest, execution: ExecutionConfig) -> str:
    """Evaluate ``request`` and return its summary as a markdown table."""
    summary = evaluate(request, execution)
    return results_table_markdown({request.agent: summary.metrics})
