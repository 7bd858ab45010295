"""Mental planning: seconds per Dreamwalker decision, against a straightforward version, and
how it grows with search iterations and horizon.

A small benchmark is generated in a temporary folder (full-size ``cpu`` houses, the ``test``
preset's counts, one val_unseen house) and Dreamwalker runs its first val_unseen episodes with
the shipped ``cpu`` checkpoints (waypoint predictor, ``F_d``, scene synthesizer; learned
imagination) and one torch thread, for at most ``DECISIONS`` decisions per episode (the agent
stops after them). Timed is the search of each decision (``DreamwalkerAgent.decision_seconds``:
``mcts.search`` with every imagination, waypoint prediction on imagined views and ``F_d`` call
in it; not the real observation or the walk), with the count of panoramas freshly imagined
(``decision_imagined``).

- ``fast_s_per_step`` (50 iterations, horizon 4, the cpu preset's search): the default search,
  with fast rollouts, the world model's caches and batches (``DreamWorld(reuse=True)``) and the
  default engine (``auto``: ONNX Runtime for the synthesizer's U-Nets, the waypoint CNNs and
  ``F_d``);
- ``fast_torch_s_per_step``: the same with eager torch (``engine="torch"``);
  ``engine_speedup`` is the ratio;
- ``straightforward_s_per_step``: the same search without caches, batches or engine
  (``reuse=False``: every transition imagined anew, ``F_d`` one graph per call; eager torch),
  same run and same decisions; ``speedup`` is the ratio to ``fast``;
- ``fast_2threads_s_per_step`` and ``straightforward_2threads_s_per_step``: the same two with
  two threads (torch's and the engine's), one agent on both cores; ``speedup_2threads``;
- ``imagined_rollouts_*``: rollouts that imagine each step (``SearchConfig(rollout=
  "imagined")``), with and without the caches (the slowest is what a direct transcription of
  the paper's algorithm costs);
- ``iterations_{N}_s_per_step`` for 10/30/50/70 iterations at horizon 4 and
  ``horizon_{K}_s_per_step`` for horizons 0/2/4/6 at 50 iterations (the default search);
- ``*_imagined_per_step``: fresh imaginations per decision.

Numbers are means over all decisions of the episodes. Run as
``python benchmarks/bench_planning.py [--quick] [--synthesizer PATH]`` (``--quick``: one
episode, 4 decisions; ``--synthesizer``: another scene synthesizer checkpoint, e.g. a
half-width variant, in every row; ``dreamwalker bench`` uses the shipped one).
``bench_planning_levers.py`` times the ``cpu`` agent with and without the planner's levers.
"""

from __future__ import annotations

import json
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

from dreamwalker.config import preset
from dreamwalker.data.generate import write_benchmark
from dreamwalker.data.io import read_episodes
from dreamwalker.evaluation.agents import build_agent
from dreamwalker.evaluation.episode_run import run_episode
from dreamwalker.parallel import torch_threads
from dreamwalker.world.env import VLNCEEnv

DECISIONS = 8
PAPER_SEARCH = {"iterations": 50, "horizon": 4}


def _episodes(folder: Path, count: int):
    config = preset("cpu")
    benchmark = replace(preset("test").benchmark, val_unseen_houses=1)
    write_benchmark(folder, benchmark, config.world, workers=1)
    episodes = read_episodes(folder / "val_unseen" / "val_unseen.json.gz").episodes
    return list(episodes)[:count]


def _plan(
    env,
    episodes,
    search: dict,
    reuse: bool,
    decisions: int,
    engine: str = "auto",
    synthesizer: str | None = None,
    agent_fields: dict | None = None,
) -> tuple[float, float]:
    """Mean search seconds and fresh imaginations per decision over ``episodes``
    (``synthesizer``: a checkpoint path, None for the shipped one; ``agent_fields``: other
    ``AgentConfig`` fields, e.g. the planner's levers)."""
    cpu = replace(preset("cpu").agent, **(agent_fields or {}))  # the cpu preset's agent
    settings = replace(
        cpu,
        search=replace(cpu.search, **search),
        semantics="ground-truth",
        engine=engine,
        checkpoints=replace(cpu.checkpoints, synthesizer=synthesizer),
    )
    agent = build_agent("dreamwalker", env, settings, preset="cpu")
    agent.reuse = reuse
    agent.config = replace(agent.config, max_decisions=decisions)
    seconds, imagined = [], []
    for episode in episodes:
        run_episode(env, agent, episode, None)
        seconds += agent.decision_seconds
        imagined += agent.decision_imagined
    return float(np.mean(seconds)), float(np.mean(imagined))


def run(quick: bool = False, synthesizer: str | None = None) -> dict:
    count, decisions = (1, 4) if quick else (2, DECISIONS)
    out: dict[str, float | str] = {"search": "50 iterations, horizon 4", "decisions": decisions}
    if synthesizer:
        out["synthesizer"] = synthesizer
    with tempfile.TemporaryDirectory() as tmp, torch_threads(1):
        episodes = _episodes(Path(tmp), count)
        config = preset("cpu")
        env = VLNCEEnv(config.world, config.env)
        out["episodes"] = len(episodes)

        def record(
            name: str, search: dict, reuse: bool = True, engine: str = "auto", threads: int = 1
        ) -> float:
            with torch_threads(threads):  # the engine's sessions take torch's thread count
                seconds, imagined = _plan(
                    env, episodes, search, reuse, decisions, engine, synthesizer
                )
            out[f"{name}_s_per_step"] = round(seconds, 4)
            out[f"{name}_imagined_per_step"] = round(imagined, 2)
            return seconds

        fast = record("fast", PAPER_SEARCH)
        eager = record("fast_torch", PAPER_SEARCH, engine="torch")
        out["engine_speedup"] = round(eager / fast, 2)
        slow = record("straightforward", PAPER_SEARCH, reuse=False, engine="torch")
        out["speedup"] = round(slow / fast, 2)
        # One agent on both cores (the demo, a report); evaluation workers take one each.
        fast_2 = record("fast_2threads", PAPER_SEARCH, threads=2)
        slow_2 = record(
            "straightforward_2threads", PAPER_SEARCH, reuse=False, engine="torch", threads=2
        )
        out["speedup_2threads"] = round(slow_2 / fast_2, 2)
        imagined = {**PAPER_SEARCH, "rollout": "imagined"}
        record("imagined_rollouts_cached", imagined)
        naive = record("imagined_rollouts_straightforward", imagined, reuse=False, engine="torch")
        out["speedup_over_imagined_straightforward"] = round(naive / fast, 2)
        for iterations in (10, 30, 70):
            record(f"iterations_{iterations}", {**PAPER_SEARCH, "iterations": iterations})
        out["iterations_50_s_per_step"] = out["fast_s_per_step"]
        for horizon in (0, 2, 6):
            record(f"horizon_{horizon}", {**PAPER_SEARCH, "horizon": horizon})
        out["horizon_4_s_per_step"] = out["fast_s_per_step"]
    return out


def _option(name: str) -> str | None:
    return sys.argv[sys.argv.index(name) + 1] if name in sys.argv else None


if __name__ == "__main__":
    print(json.dumps(run("--quick" in sys.argv, _option("--synthesizer")), indent=2))
