"""Houses are big enough for R2R-like paths: walks between random rooms are typically 5-20 m."""

from __future__ import annotations

import numpy as np

from dreamwalker.world.scene import WorldConfig, house_scene_id, load_scene


def test_walks_between_random_rooms_are_typically_5_to_20_m():
    rng = np.random.default_rng(0)
    distances = []
    for seed in range(1, 9):
        scene = load_scene(house_scene_id(seed), WorldConfig())
        navigator = scene.navigator
        centres = [
            navigator.snap_to_navigable(np.array([r.center_xz[0], 0.0, r.center_xz[1]]))
            for r in scene.layout.rooms
        ]
        for _ in range(6):
            a, b = rng.choice(len(centres), size=2, replace=False)
            distances.append(navigator.geodesic_distance(centres[a], centres[b]))
    distances = np.asarray(distances)
    assert np.isfinite(distances).all(), "every room is reachable from every other"
    assert 5.0 <= np.median(distances) <= 20.0
    assert np.mean((distances >= 3.0) & (distances <= 20.0)) >= 0.75
