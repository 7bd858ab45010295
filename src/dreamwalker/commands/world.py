"""``dreamwalker world``: a house or mesh scene as pictures."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from rich.console import Console

from ..config import preset as get_preset
from ..paths import ensure_output_dir
from ..visualization.panorama import save_panorama_png
from ..world.gltf_export import export_glb
from ..world.scene import house_scene_id, load_scene
from ..world.topdown import save_png, topdown_map


def run_world(
    *, seed: int, glb: Path | None, up_axis: str, out: Path, export: bool, preset: str
) -> dict:
    """Write ``topdown.png`` and ``panorama.png`` (and ``scene.glb``) into ``out``."""
    console = Console()
    config = get_preset(preset)
    world = replace(config.world, up_axis=up_axis)
    folder = ensure_output_dir(out)
    scene_id = str(glb.resolve()) if glb is not None else house_scene_id(seed)
    scene = load_scene(scene_id, world)
    graph = scene.viewpoint_graph
    room_centres = [i for i, kind in enumerate(graph.kinds) if kind == "room"]
    camera = graph.positions[room_centres[0] if room_centres else 0]
    panorama = scene.renderer.render(camera, 0.0)
    save_panorama_png(panorama, folder / "panorama.png")
    image = topdown_map(
        scene.layout,
        scene.navigator.grid,
        scene.mesh,
        points={"camera": (float(camera[0]), float(camera[2]))},
    )
    save_png(image, folder / "topdown.png")
    if export:
        export_glb(scene.mesh, folder / "scene.glb")
    grid = scene.navigator.grid
    facts = {
        "scene": scene_id,
        "faces": scene.mesh.num_faces,
        "rooms": 0 if scene.layout is None else len(scene.layout.rooms),
        "navigable_m2": round(float(grid.navigable.sum()) * grid.cell_m**2, 1),
        "viewpoints": len(graph.positions),
    }
    console.print(facts)
    console.print(f"wrote {folder / 'topdown.png'} and {folder / 'panorama.png'}")
    return facts
