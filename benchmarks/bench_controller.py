"""The waypoint controller: actions per waypoint, arrival rate and the cost of a decision.

On procedural houses of the ``cpu`` preset, a ``WaypointController`` walks from viewpoints to
their neighbours within 3 m (the viewpoint graph's edges: straight walkable segments, like the
waypoints the agent picks) from a random heading, in the task environment (0.25 m steps with
sliding, 15 degree turns). Reported: arrival rate and statuses, actions per waypoint (mean,
median, p95, max), how far the walk is from the straight line, and microseconds per controller
decision (the controller alone, not the environment step). Then a ``PathController`` follows
shortest viewpoint-graph routes between random viewpoints (arrival rate, actions per metre).
Run as ``python benchmarks/bench_controller.py [--quick]``.
"""

from __future__ import annotations

import json
import math
import sys
import time

import numpy as np

from dreamwalker.config import preset
from dreamwalker.data.schema import Episode, Instruction
from dreamwalker.geometry import heading_to_quaternion
from dreamwalker.planning.controller import PathController, WaypointController
from dreamwalker.world.env import EnvConfig, VLNCEEnv
from dreamwalker.world.scene import house_scene_id, load_scene

MAX_PAIR_M = 3.0


def _episode(scene_id: str, start: np.ndarray, heading: float) -> Episode:
    """An episode without goal (the environment then computes no geodesics) at ``start [3]``."""
    return Episode(
        episode_id=0,
        trajectory_id=0,
        scene_id=scene_id,
        start_position=tuple(float(v) for v in start),
        start_rotation=tuple(heading_to_quaternion(heading)),
        instruction=Instruction("walk", (2,) + (0,) * 199),
    )


def _walk(env: VLNCEEnv, controller, timings: list[float]) -> None:
    """Step ``env`` with a started controller until it is done, timing each decision (s)."""
    while True:
        position, heading = env.position, env.heading
        started = time.perf_counter()
        action = controller.next_action(position, heading)
        timings.append(time.perf_counter() - started)
        if action is None:
            return
        env.step(action)


def _pairs(world, seeds) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """Every (scene id, viewpoint [3], neighbour [3]) with the neighbour at most 3 m away."""
    pairs = []
    for seed in seeds:
        scene = load_scene(house_scene_id(seed), world)
        graph = scene.viewpoint_graph
        for (i, j), length in zip(graph.edges, graph.edge_lengths, strict=True):
            if length <= MAX_PAIR_M:
                pairs.append((scene.scene_id, graph.positions[i], graph.positions[j]))
                pairs.append((scene.scene_id, graph.positions[j], graph.positions[i]))
    return pairs


def _routes(world, seeds, count: int, rng) -> list[tuple[str, np.ndarray]]:
    """``count`` (scene id, route points [K, 3]) along shortest graph paths of 2+ edges."""
    graphs = [
        (house_scene_id(s), load_scene(house_scene_id(s), world).viewpoint_graph) for s in seeds
    ]
    routes = []
    while len(routes) < count:
        scene_id, graph = graphs[int(rng.integers(len(graphs)))]
        i, j = (int(v) for v in rng.choice(graph.num_nodes, size=2, replace=False))
        nodes = graph.shortest_path(i, j)
        if len(nodes) >= 3:
            routes.append((scene_id, graph.positions[nodes]))
    return routes


def run(quick: bool = False) -> dict:
    """Walk the pairs and routes; returns a dict of results (keys carry their units)."""
    config = preset("cpu")
    seeds = range(1, 6) if quick else range(1, 21)
    rng = np.random.default_rng(0)
    env = VLNCEEnv(config.world, EnvConfig(max_actions=100_000), scene_cache_size=len(seeds))
    pairs = _pairs(config.world, seeds)
    if quick and len(pairs) > 150:
        pairs = [pairs[k] for k in rng.choice(len(pairs), size=150, replace=False)]
    controller = WaypointController()
    timings: list[float] = []
    actions, forwards, statuses, finals, ratios = [], [], [], [], []
    for scene_id, start, target in pairs:
        env.reset(_episode(scene_id, start, float(rng.uniform(-math.pi, math.pi))))
        controller.start(target[[0, 2]])
        _walk(env, controller, timings)
        taken = env.actions
        actions.append(len(taken))
        forwards.append(taken.count(1))
        statuses.append(controller.status)
        finals.append(controller.distance_to(env.position))
        walked = np.linalg.norm(np.diff(env.trajectory()[:, [0, 2]], axis=0), axis=1).sum()
        ratios.append(walked / max(1e-9, float(np.linalg.norm((target - start)[[0, 2]]))))
    arrived = np.array([s == "arrived" for s in statuses])
    counts = np.asarray(actions, dtype=np.float64)
    results: dict[str, object] = {
        "scenes": f"house/{seeds[0]:05d}..{seeds[-1]:05d} (cpu preset)",
        "pairs": len(pairs),
        "arrival_rate": float(arrived.mean()),
        "blocked_rate": float(np.mean([s == "blocked" for s in statuses])),
        "out_of_actions_rate": float(np.mean([s == "out_of_actions" for s in statuses])),
        "actions_per_waypoint_mean": float(counts.mean()),
        "actions_per_waypoint_median": float(np.median(counts)),
        "actions_per_waypoint_p95": float(np.percentile(counts, 95)),
        "actions_per_waypoint_max": float(counts.max()),
        "forward_steps_per_waypoint_mean": float(np.mean(forwards)),
        "turns_per_waypoint_mean": float(np.mean(counts - np.asarray(forwards))),
        "final_distance_m_mean_arrived": float(np.mean(np.asarray(finals)[arrived])),
        "walked_over_straight_mean": float(np.mean(ratios)),
        "decision_us_mean": 1e6 * float(np.mean(timings)),
        "decision_us_p95": 1e6 * float(np.percentile(timings, 95)),
    }
    routes = _routes(config.world, seeds, 20 if quick else 100, rng)
    path = PathController()
    route_arrived, route_actions, route_length = 0, 0, 0.0
    for scene_id, points in routes:
        env.reset(_episode(scene_id, points[0], float(rng.uniform(-math.pi, math.pi))))
        path.start(points[1:, [0, 2]])
        _walk(env, path, timings)
        route_arrived += path.status == "arrived"
        route_actions += len(env.actions)
        route_length += float(np.linalg.norm(np.diff(points[:, [0, 2]], axis=0), axis=1).sum())
    results["routes"] = len(routes)
    results["route_arrival_rate"] = route_arrived / len(routes)
    results["route_actions_per_m"] = route_actions / route_length
    return results


if __name__ == "__main__":
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
