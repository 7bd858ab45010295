"""Mental planning with a grounding lever's ``F_d``: seconds per Dreamwalker decision at the
``cpu`` preset's agent and search with the shipped ``F_d`` and with a lever's ``F_d``
(``DREAMWALKER_BENCH_DISTANCE``, default the cross-modal transformer,
``runs/grounding/distance_transformer.safetensors``, trained by the command in
``experiments/grounding.py``), alternating in one run, each twice, on the same episodes and
setup as ``bench_planning`` (one torch thread, at most ``DECISIONS`` decisions per episode).
``ratio`` is lever / shipped: issue 27's goal is at most 1.2. Skipped (one key saying so) when
the lever's checkpoint is not there.

Run as ``python benchmarks/bench_grounding.py [--quick]`` or ``dreamwalker bench --only
grounding``.
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from dreamwalker.config import preset
from dreamwalker.parallel import torch_threads
from dreamwalker.world.env import VLNCEEnv

DEFAULT_LEVER = "runs/grounding/distance_transformer.safetensors"


def _planning():
    """``bench_planning`` beside this file (its episodes and its timed loop)."""
    path = Path(__file__).with_name("bench_planning.py")
    spec = importlib.util.spec_from_file_location("dreamwalker_bench_planning_grounding", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # type: ignore[union-attr]
    return module


def run(quick: bool = False) -> dict:
    lever = Path(os.environ.get("DREAMWALKER_BENCH_DISTANCE", DEFAULT_LEVER))
    if not lever.is_file():
        return {"skipped": f"no lever F_d at {lever}"}
    planning = _planning()
    count, decisions = (1, 4) if quick else (2, planning.DECISIONS)
    config = preset("cpu")
    horizon = config.agent.search.horizon
    shipped = config.agent.checkpoints
    out: dict[str, float | str] = {"search": f"50 iterations, horizon {horizon}"}
    out["decisions"] = decisions
    out["lever"] = str(lever)
    with tempfile.TemporaryDirectory() as tmp, torch_threads(1):
        episodes = planning._episodes(Path(tmp), count)
        env = VLNCEEnv(config.world, config.env)
        out["episodes"] = len(episodes)
        before, after = [], []
        search = {"horizon": horizon}
        for _ in range(2):
            seconds, _ = planning._plan(env, episodes, search, True, decisions)
            before.append(seconds)
            fields = {"checkpoints": replace(shipped, distance=str(lever))}
            seconds, _ = planning._plan(env, episodes, search, True, decisions, agent_fields=fields)
            after.append(seconds)
    out["shipped_s_per_step"] = round(float(np.mean(before)), 4)
    out["lever_s_per_step"] = round(float(np.mean(after)), 4)
    out["ratio"] = round(float(np.mean(after) / np.mean(before)), 3)
    return out


if __name__ == "__main__":
    print(json.dumps(run("--quick" in sys.argv), indent=2))
