"""The navigation grid does not depend on the last bits of Embree's hit distances.

Embree picks SSE, AVX2 or AVX-512 kernels by CPU, and their float32 hit distances may differ in
the last bits. Walls of the procedural houses lie exactly on cell boundaries, so a grid built
from those bits would differ between CPUs. Here every hit distance is nudged by up to 4e-6 m
(several float32 ulps at the house's scale) the way another CPU might round it: the grid must
not change.
"""

from __future__ import annotations

import numpy as np
import pytest

from dreamwalker.config import preset
from dreamwalker.world.house import build_house
from dreamwalker.world.house_mesh import house_to_mesh
from dreamwalker.world.navgrid_build import build_nav_grid
from dreamwalker.world.navigation import NavigationConfig
from dreamwalker.world.raycast import RayCaster, RayHits


class NudgedCaster:
    """A ``RayCaster`` whose hit distances are moved by ``sign * nudge_m`` (sign drawn per ray)."""

    def __init__(self, caster: RayCaster, nudge_m: float, seed: int):
        self.caster = caster
        self.nudge_m = nudge_m
        self.rng = np.random.default_rng(seed)

    def cast(self, origins, directions) -> RayHits:
        hits = self.caster.cast(origins, directions)
        sign = self.rng.choice([-1.0, 1.0], size=hits.distance_m.shape)
        moved = hits.distance_m + np.float32(self.nudge_m) * sign.astype(np.float32)
        return RayHits(np.where(hits.hit, moved, hits.distance_m).astype(np.float32), hits.face)


@pytest.mark.parametrize("house_seed", [1, 3001])
def test_the_grid_is_the_same_under_another_cpus_rounding(house_seed):
    config = NavigationConfig(ray_threads=1)
    mesh = house_to_mesh(build_house(house_seed, preset("cpu").world.house))
    caster = RayCaster(mesh, threads=1)
    reference = build_nav_grid(mesh, config, caster)
    for seed in range(2):
        nudged = build_nav_grid(mesh, config, NudgedCaster(caster, 4e-6, seed))
        assert nudged.floor_y == reference.floor_y
        np.testing.assert_array_equal(nudged.navigable, reference.navigable)
