"""Speed of waypoint prediction: one panorama -> heatmap -> at most 5 candidates.

Uses the shipped cpu checkpoint when present (else an untrained predictor of the cpu preset's
size: the same cost) on real 64-pixel panoramas of a procedural house. Reports milliseconds per
panorama at batch 1 and 16 (encoder + transformer + NMS + free-space check), the encoder alone,
NMS alone, and the predictor's parameter count. Run as ``python benchmarks/bench_waypoints.py
[--quick]``.
"""

from __future__ import annotations

import json
import sys

import numpy as np
import torch

from dreamwalker.benchmarking import median_ms
from dreamwalker.checkpoint_kinds import load
from dreamwalker.config import preset
from dreamwalker.errors import CheckpointError
from dreamwalker.perception.nms import non_max_suppression
from dreamwalker.perception.waypoints import WaypointPredictor, predict_waypoints
from dreamwalker.world.scene import house_scene_id, load_scene


def run(quick: bool = False) -> dict:
    repeats = 5 if quick else 20
    config = preset("cpu")
    try:
        model = load("waypoints", None, "cpu")
        source = "shipped checkpoint"
    except CheckpointError:
        model = WaypointPredictor(config.waypoints.model).eval()
        source = "untrained (no shipped checkpoint)"
    scene = load_scene(house_scene_id(1), config.world)
    graph = scene.viewpoint_graph
    observations = []
    for i in range(16):
        panorama = scene.renderer.render(graph.positions[i % graph.num_nodes], 0.4 * i)
        observations.append({"rgb": panorama.rgb, "depth": panorama.depth})
    predict_waypoints(model, observations[:2])  # warm up
    one = median_ms(lambda: predict_waypoints(model, observations[0]), repeats)
    sixteen = median_ms(lambda: predict_waypoints(model, observations), max(3, repeats // 4))
    rgb = torch.from_numpy(observations[0]["rgb"])[None]
    depth = torch.from_numpy(observations[0]["depth"])[None]
    with torch.no_grad():
        encoder = median_ms(lambda: model.encoder(rgb, depth), repeats)
    (prediction,) = predict_waypoints(model, observations[0])
    nms = median_ms(lambda: non_max_suppression(prediction.heatmap, model.config.nms), repeats * 5)
    return {
        "model": source,
        "parameters": int(sum(p.numel() for p in model.parameters())),
        "view_size_px": config.world.render.view_size_px,
        "torch_threads": torch.get_num_threads(),
        "predict_batch1_ms_per_panorama": one,
        "predict_batch16_ms_per_panorama": sixteen / 16,
        "encoder_batch1_ms": encoder,
        "nms_ms": nms,
        "candidates_per_panorama": float(
            np.mean([len(p.candidates) for p in predict_waypoints(model, observations)])
        ),
    }


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(run("--quick" in sys.argv), indent=2))
