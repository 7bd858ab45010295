"""The agent's body size and the navigable grid's resolution (``NavigationConfig``).

Its own module so that the grid builder (``navgrid_build``) and the navigator (``navigation``),
which both read it, need not import each other.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class NavigationConfig:
    """How the agent's body and the navigable grid are sized."""

    agent_radius_m: float = 0.10
    """Radius of the agent's cylinder; obstacles are dilated by it."""
    agent_height_m: float = 1.5
    """Height of the agent's cylinder; anything lower than this above the floor blocks."""
    cell_m: float = 0.05
    """Side of a grid cell in metres."""
    max_step_height_m: float = 0.05
    """Things lower than this above the floor (rugs, thresholds) are walked over."""
    floor_y: float | None = None
    """Floor height in metres; ``None`` detects it from the mesh."""
    samples_per_cell: int = 2
    """Obstacle rays per cell side (2 -> a 2.5 cm sampling lattice at 5 cm cells)."""
    keep_largest_component: bool = True
    """Keep only the largest 4-connected navigable region (drops islands and the outside)."""
    snap_radius_m: float = 0.5
    """How far off the navigable area a point may be for ``snap=True`` queries to accept it."""
    field_cache_size: int = 64
    """Geodesic fields kept per navigator (one per goal cell, ``[Nz, Nx]`` float64 each)."""
    ray_threads: int | None = None
    """Ray casting threads (``None``: one per core)."""
