"""Memory of one evaluation worker: does it stay flat over many episodes?

A small benchmark is generated in a temporary folder (full-size ``cpu`` houses, the ``test``
preset's counts with 4 val_unseen houses) and one process runs the greedy agent with the
shipped ``cpu`` checkpoints over its val_unseen episodes again and again, as an evaluation
worker does (one environment, one agent, scenes loaded as episodes need them), for
``EPISODES`` episodes. The resident set size (``VmRSS`` of ``/proc/self/status``) is read after
every ``EVERY`` episodes.

- ``greedy_rss_first_mb``: after the first ``EVERY`` episodes (every house loaded by then);
- ``greedy_rss_last_mb``: after the last episode; ``greedy_peak_rss_mb``: the process's peak
  (``VmHWM``);
- ``greedy_growth_mb_per_1000``: the least-squares slope of RSS over the second half of the
  run, in MB per 1,000 episodes (flat: about 0);
- ``dreamwalker_peak_rss_mb``: the peak after Dreamwalker (50 iterations, horizon 4) runs
  ``DREAMWALKER_EPISODES`` episodes in the same process.

Linux only (it reads ``/proc``). Run as ``python benchmarks/bench_memory.py [--quick]``
(``--quick``: 60 greedy episodes, 1 Dreamwalker episode).
"""

from __future__ import annotations

import json
import sys
import tempfile
from dataclasses import replace
from itertools import cycle, islice
from pathlib import Path

import numpy as np

from dreamwalker.agent_config import AgentConfig
from dreamwalker.config import preset
from dreamwalker.data.generate import write_benchmark
from dreamwalker.data.io import read_episodes
from dreamwalker.evaluation.agents import build_agent
from dreamwalker.evaluation.episode_run import run_episode
from dreamwalker.parallel import torch_threads
from dreamwalker.world.env import VLNCEEnv

EPISODES = 1000
EVERY = 100
DREAMWALKER_EPISODES = 6


def _status_mb(field: str) -> float:
    """A ``/proc/self/status`` field (kB) in MB."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(f"{field}:"):
            return int(line.split()[1]) / 1024.0
    raise KeyError(field)


def _episodes(folder: Path):
    config = preset("cpu")
    benchmark = replace(preset("test").benchmark, val_unseen_houses=4)
    write_benchmark(folder, benchmark, config.world, workers=1)
    return list(read_episodes(folder / "val_unseen" / "val_unseen.json.gz").episodes)


def run(quick: bool = False) -> dict:
    count, every, dw_count = (60, 20, 1) if quick else (EPISODES, EVERY, DREAMWALKER_EPISODES)
    out: dict[str, float | str] = {"greedy_episodes": count}
    with tempfile.TemporaryDirectory() as tmp, torch_threads(1):
        episodes = _episodes(Path(tmp))
        config = preset("cpu")
        env = VLNCEEnv(config.world, config.env)
        settings = AgentConfig(semantics="ground-truth")
        agent = build_agent("greedy", env, settings, preset="cpu")
        readings = []
        for i, episode in enumerate(islice(cycle(episodes), count), start=1):
            run_episode(env, agent, episode, None)
            if i % every == 0:
                readings.append((i, _status_mb("VmRSS")))
        steps, rss = np.array(readings, dtype=np.float64).T
        half = len(steps) // 2
        slope = np.polyfit(steps[half:], rss[half:], 1)[0] if len(steps) - half >= 2 else 0.0
        out["distinct_episodes"] = len(episodes)
        out["greedy_rss_first_mb"] = round(float(rss[0]), 1)
        out["greedy_rss_last_mb"] = round(float(rss[-1]), 1)
        out["greedy_peak_rss_mb"] = round(_status_mb("VmHWM"), 1)
        out["greedy_growth_mb_per_1000"] = round(float(slope) * 1000.0, 1)
        dreamwalker = build_agent("dreamwalker", env, settings, preset="cpu")
        for episode in episodes[:dw_count]:
            run_episode(env, dreamwalker, episode, None)
        out["dreamwalker_episodes"] = dw_count
        out["dreamwalker_rss_mb"] = round(_status_mb("VmRSS"), 1)
        out["dreamwalker_peak_rss_mb"] = round(_status_mb("VmHWM"), 1)
    return out


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
