"""Scenes by id: a procedural house (``house/00042``) or a mesh file, with its navigator,
renderer and viewpoint graph built lazily and kept on the scene.

``load_scene`` is the one place that turns an episode's ``scene_id`` into a world. Procedural ids
rebuild the house from its seed, so nothing but the id needs storing; any other id is a .glb or
.gltf path, absolute or relative to ``scene_dir`` (as Habitat's ``scene_datasets`` folder).
"""

from __future__ import annotations

import re
from collections import OrderedDict
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

from ..errors import SceneFloorError, UnknownSceneError, WrongUpAxisError
from .gltf_import import load_scene_file, with_other_up_axis
from .house import HouseConfig, build_house
from .house_mesh import house_to_mesh
from .layout import HouseLayout
from .mesh import SceneMesh
from .navigation import NavigationConfig, Navigator
from .render import PanoramaRenderer, RenderConfig
from .viewpoints import ViewpointGraph, ViewpointGraphConfig, build_viewpoint_graph

HOUSE_ID_PATTERN = re.compile(r"^house/(\d{1,9})$")


def house_scene_id(seed: int) -> str:
    """The scene id of the procedural house with this seed, e.g. ``house/00042``."""
    return f"house/{seed:05d}"


def house_seed(scene_id: str) -> int | None:
    """The seed of a procedural scene id, or ``None`` if the id names a file."""
    match = HOUSE_ID_PATTERN.match(scene_id)
    return int(match.group(1)) if match else None


@dataclass(frozen=True)
class WorldConfig:
    """Everything that decides what a scene looks like and how the agent moves in it."""

    house: HouseConfig = field(default_factory=HouseConfig)
    """Procedural house generation."""
    render: RenderConfig = field(default_factory=RenderConfig)
    """Panorama size, camera height, shading."""
    navigation: NavigationConfig = field(default_factory=NavigationConfig)
    """Agent size, grid resolution."""
    viewpoints: ViewpointGraphConfig = field(default_factory=ViewpointGraphConfig)
    """The Matterport-like viewpoint graph episodes are drawn on."""
    up_axis: str = "y"
    """Up axis of mesh files made elsewhere ("y", or "z" as Matterport's)."""


class Scene:
    """One scene: its mesh and (for procedural houses) layout, plus lazily built parts."""

    def __init__(
        self, scene_id: str, mesh: SceneMesh, layout: HouseLayout | None, config: WorldConfig
    ):
        self.scene_id = scene_id
        self.mesh = mesh
        self.layout = layout
        self.config = config

    @cached_property
    def navigator(self) -> Navigator:
        """Raises ``SceneFloorError`` (``WrongUpAxisError`` when the file's other up axis would
        give a floor the agent can use) if the scene has no usable floor."""
        try:
            return Navigator(self.mesh, self.config.navigation)
        except SceneFloorError as error:
            raise self._up_axis_hint(error) from None

    @cached_property
    def renderer(self) -> PanoramaRenderer:
        return PanoramaRenderer(self.mesh, self.config.render)

    @cached_property
    def viewpoint_graph(self) -> ViewpointGraph:
        seed = house_seed(self.scene_id)
        return build_viewpoint_graph(
            self.navigator, self.layout, self.config.viewpoints, seed=0 if seed is None else seed
        )

    def _up_axis_hint(self, error: SceneFloorError) -> SceneFloorError:
        """``error``, or a ``WrongUpAxisError`` if this is a mesh file whose other up axis gives
        a floor the agent can use (checked by building that navigator)."""
        if house_seed(self.scene_id) is not None:
            return error
        axis = self.config.up_axis
        other = "z" if axis == "y" else "y"
        try:
            navigator = Navigator(with_other_up_axis(self.mesh, axis), self.config.navigation)
        except SceneFloorError:
            return error
        return WrongUpAxisError(
            f"{self.scene_id}: no floor the agent can use with up axis {axis!r}, but with up axis"
            f" {other!r} it has {navigator.navigable_area_m2:.1f} m² navigable, so the file may be"
            f" {other}-up: try --up-axis {other} (the world config's up_axis)"
        )


def scene_file(scene_id: str, scene_dir: str | Path | None = None) -> Path | None:
    """The mesh file a scene id names (``None`` for a procedural house).

    Raises:
        UnknownSceneError: the id is neither ``house/<seed>`` nor an existing .glb/.gltf file.
    """
    if house_seed(scene_id) is not None:
        return None
    path = Path(scene_id)
    if not path.is_absolute() and scene_dir is not None:
        path = Path(scene_dir) / path
    if path.suffix.lower() not in (".glb", ".gltf"):
        raise UnknownSceneError(
            f"unknown scene id {scene_id!r}: expected 'house/<seed>' or a .glb/.gltf file"
        )
    if not path.is_file():
        relative = not Path(scene_id).is_absolute() and scene_dir is None
        hint = " (relative scene ids need --scene-dir)" if relative else ""
        raise UnknownSceneError(f"scene {scene_id!r}: no mesh file at {path}{hint}")
    return path


def load_scene(scene_id: str, config: WorldConfig, scene_dir: str | Path | None = None) -> Scene:
    """Build the scene an id names.

    Raises:
        UnknownSceneError: the id is neither ``house/<seed>`` nor an existing mesh file.
        SceneFormatError: the mesh file is corrupt.
    """
    path = scene_file(scene_id, scene_dir)
    if path is None:
        layout = build_house(house_seed(scene_id), config.house)
        return Scene(scene_id, house_to_mesh(layout, name=scene_id), layout, config)
    mesh = load_scene_file(path, up_axis=config.up_axis, name=scene_id)
    return Scene(scene_id, mesh, None, config)


class SceneCache:
    """Keeps the most recently used scenes (each with its caches), evicting the oldest."""

    def __init__(self, config: WorldConfig, scene_dir: str | Path | None = None, size: int = 2):
        self.config = config
        self.scene_dir = scene_dir
        self.size = max(1, size)
        self._scenes: OrderedDict[str, Scene] = OrderedDict()

    def get(self, scene_id: str) -> Scene:
        if scene_id in self._scenes:
            self._scenes.move_to_end(scene_id)
            return self._scenes[scene_id]
        scene = load_scene(scene_id, self.config, self.scene_dir)
        self._scenes[scene_id] = scene
        while len(self._scenes) > self.size:
            self._scenes.popitem(last=False)
        return scene
