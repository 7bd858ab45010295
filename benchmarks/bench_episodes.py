"""Episode generation time per house (``cpu`` preset sizes, one process).

Per house: building the house and its mesh, the navigable grid, the viewpoint graph, and
drawing the train split's paths with ground truth and instructions.
Run as ``python benchmarks/bench_episodes.py [--quick]``.
"""

from __future__ import annotations

import json
import statistics
import sys
import time

from dreamwalker.config import preset
from dreamwalker.data.generate import house_paths


def run(quick: bool = False) -> dict:
    config = preset("cpu")
    counts = {"train": config.benchmark.paths_per_house["train"]}
    seeds = range(1, 3 if quick else 7)
    seconds, paths = [], 0
    for seed in seeds:
        started = time.perf_counter()
        paths += len(house_paths(seed, counts, config.benchmark, config.world))
        seconds.append(time.perf_counter() - started)
    episodes = paths * config.benchmark.instructions_per_path
    return {
        "houses": len(seconds),
        "paths_per_house": counts["train"],
        "seconds_per_house_median": statistics.median(seconds),
        "episodes_per_s": episodes / sum(seconds),
    }


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
