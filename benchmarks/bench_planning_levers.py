"""Mental planning with the planner's levers: seconds per Dreamwalker decision at the ``cpu``
preset's search (50 iterations, horizon 2, the step cost) with the agent's rules before the
levers (frontier scope, the search's stop, the paper's reward; the ``cpu`` agent of
2026-12-21) and with the preset's rules now, alternating in one run, each twice, on the same
episodes and setup as ``bench_planning`` (one torch thread, at most ``DECISIONS`` decisions per
episode). ``ratio`` is now / before: the issue's goal is at most 1.2.

Run as ``python benchmarks/bench_planning_levers.py [--quick]`` or ``dreamwalker bench --only
planning_levers``.
"""

from __future__ import annotations

import importlib.util
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from dreamwalker.config import preset
from dreamwalker.parallel import torch_threads
from dreamwalker.world.env import VLNCEEnv

BEFORE_LEVERS = {"scope": "frontier", "stop_probability": None}
BEFORE_LEVERS_SEARCH = {"reward": "best", "root_choice": "visits", "root_stops": True}
"""The ``cpu`` agent's rules before the planner's levers (2026-12-21)."""


def _planning():
    """``bench_planning`` beside this file (its episodes and its timed loop)."""
    path = Path(__file__).with_name("bench_planning.py")
    spec = importlib.util.spec_from_file_location("dreamwalker_bench_planning_shared", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def run(quick: bool = False) -> dict:
    planning = _planning()
    count, decisions = (1, 4) if quick else (2, planning.DECISIONS)
    horizon = preset("cpu").agent.search.horizon
    out: dict[str, float | str] = {"search": f"50 iterations, horizon {horizon}"}
    out["decisions"] = decisions
    with tempfile.TemporaryDirectory() as tmp, torch_threads(1):
        episodes = planning._episodes(Path(tmp), count)
        config = preset("cpu")
        env = VLNCEEnv(config.world, config.env)
        out["episodes"] = len(episodes)
        before, now = [], []
        for _ in range(2):
            search = {"horizon": horizon, **BEFORE_LEVERS_SEARCH}
            seconds, _ = planning._plan(
                env, episodes, search, True, decisions, agent_fields=BEFORE_LEVERS
            )
            before.append(seconds)
            seconds, _ = planning._plan(env, episodes, {"horizon": horizon}, True, decisions)
            now.append(seconds)
    out["before_levers_s_per_step"] = round(float(np.mean(before)), 4)
    out["preset_agent_s_per_step"] = round(float(np.mean(now)), 4)
    out["ratio"] = round(float(np.mean(now) / np.mean(before)), 3)
    return out


if __name__ == "__main__":
    print(json.dumps(run("--quick" in sys.argv), indent=2))
