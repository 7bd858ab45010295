"""Panorama geometry for the scene synthesizer: views <-> equirectangular lookups, directions,
unprojection and z-buffered reprojection (with splatting), and turning a panorama."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch

from dreamwalker.config import preset
from dreamwalker.geometry import NUM_VIEWS, heading_to_forward
from dreamwalker.world.raycast import RayCaster
from dreamwalker.world.render import PanoramaRenderer, panorama_rays
from dreamwalker.world.scene import house_scene_id, load_scene
from dreamwalker.world_model.projection import (
    ViewEquirectMap,
    equirect_angles,
    equirect_width,
    eye_positions,
    local_directions,
    reproject,
    turn_equirect,
    unproject,
    world_directions,
)

VIEW_PX = 32  # real renders: 12 views of 32 x 32 px
EQ_H = 48  # their equirectangular panorama: 48 x 96 px


# ----------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def scene():
    return load_scene(house_scene_id(0), preset("test").world)


@pytest.fixture(scope="module")
def renderer(scene):
    render = replace(scene.config.render, view_size_px=VIEW_PX, threads=2)
    r = PanoramaRenderer(scene.mesh, render)
    yield r
    r.close()


@pytest.fixture(scope="module")
def caster(scene):
    return RayCaster(scene.mesh, threads=2)


@pytest.fixture(scope="module")
def pano_map():
    return ViewEquirectMap.build(VIEW_PX, EQ_H)


def equirect_render(renderer, pano_map, position, heading):
    """A real panorama at a pose as equirectangular (rgb, range, semantic) numpy arrays."""
    pano = renderer.render(position, heading)
    return pano, pano_map.views_to_equirect(pano.rgb, pano.depth, pano.semantic)


def synthetic_panorama(rng, b, h, c):
    """Random ranges in [0.5, 9] m with ~15 % zeros, and random attributes ``[B, H, W, C]``."""
    w = equirect_width(h)
    rng_m = rng.uniform(0.5, 9.0, size=(b, h, w)).astype(np.float32)
    rng_m[rng.random((b, h, w)) < 0.15] = 0.0
    values = rng.random((b, h, w, c)).astype(np.float32)
    return torch.from_numpy(rng_m), torch.from_numpy(values)


def cloud(range_m, values, eye, heading):
    """Unprojected panoramas as ``reproject`` inputs: points, valid, values."""
    b, h, w = range_m.shape
    points = unproject(range_m, eye, heading).reshape(b, h * w, 3)
    return points, (range_m > 0).reshape(b, h * w), values.reshape(b, h * w, -1)


def torch_pose(position, heading, camera_height_m):
    eye = eye_positions(
        torch.tensor(np.asarray(position)[None], dtype=torch.float32), camera_height_m
    )
    return eye, torch.tensor([heading], dtype=torch.float32)


# ----------------------------------------------------------------------------- layout


def test_equirect_angles_layout():
    lon, lat = equirect_angles(4)
    assert equirect_width(4) == 8 and lon.shape == (8,) and lat.shape == (4,)
    np.testing.assert_allclose(np.degrees(lon), 22.5 + 45.0 * np.arange(8))
    np.testing.assert_allclose(np.degrees(lat), [67.5, 22.5, -22.5, -67.5])


def test_directions_follow_the_heading_convention():
    h = 8
    d = local_directions(h)
    assert d.shape == (h, 2 * h, 3) and d.dtype == torch.float32
    torch.testing.assert_close(torch.linalg.vector_norm(d, dim=-1), torch.ones(h, 2 * h))
    # Column 0 and column W-1 straddle the heading: their mean at the equator is straight ahead.
    for heading in (0.0, 0.7, -2.4):
        wd = world_directions(h, torch.tensor([heading]))[0]
        ahead = (wd[h // 2, 0] + wd[h // 2, -1]).numpy()
        ahead[1] = 0.0
        np.testing.assert_allclose(
            ahead / np.linalg.norm(ahead), heading_to_forward(heading), atol=1e-5
        )
    # At heading 0 the columns at 90 deg (W/4) look right (+x), at 270 deg left (-x).
    w = 2 * h
    # (The four pixels round each point: rows H/2 - 1 and H/2 straddle the horizon.)
    right = d[h // 2 - 1 : h // 2 + 1, w // 4 - 1 : w // 4 + 1].sum(dim=(0, 1)).numpy()
    left = d[h // 2 - 1 : h // 2 + 1, 3 * w // 4 - 1 : 3 * w // 4 + 1].sum(dim=(0, 1)).numpy()
    np.testing.assert_allclose(right / np.linalg.norm(right), [1.0, 0.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(left / np.linalg.norm(left), [-1.0, 0.0, 0.0], atol=1e-6)
    assert (d[0, :, 1] > 0.9).all() and (d[-1, :, 1] < -0.9).all()  # row 0 at the zenith


def test_world_point_lands_in_the_expected_pixel():
    h = 16
    w = equirect_width(h)
    px = 2 * math.pi / w
    eye = torch.tensor([[1.0, 1.25, -2.0]])
    # Half a pixel clockwise past the agent's right (+x at heading 0), half a pixel above the
    # horizon: column W/4, row H/2 - 1, nowhere near a pixel edge.
    lon, lat = math.pi / 2 + px / 2, math.pi / (2 * h)
    direction = torch.tensor(
        [math.sin(lon) * math.cos(lat), math.sin(lat), -math.cos(lon) * math.cos(lat)]
    )
    points = torch.stack([eye[0] + 3.0 * direction, eye[0] + torch.tensor([0.0, 2.0, 0.0])])[None]
    valid = torch.ones(1, 2, dtype=torch.bool)
    values = torch.tensor([[[1.0], [2.0]]])
    for k in (0, 1, 5, -3, 17):
        heading = torch.tensor([k * px])
        out = reproject(points, valid, values, eye, heading, h)
        col = (w // 4 + k) % w
        assert out.mask[0, h // 2 - 1, col] and out.values[0, h // 2 - 1, col, 0] == 1.0
        assert out.range_m[0, h // 2 - 1, col] == pytest.approx(3.0, abs=1e-5)
        # Straight above the eye: row 0 (whatever the column).
        assert out.mask[0, 0].sum() == 1 and out.values[0, 0].max() == 2.0
        assert int(out.mask.sum()) == 2
    # Straight ahead of an agent at heading h is at the heading's seam (column 0 or W-1).
    heading = torch.tensor([0.9])
    ahead = eye[0] + 2.0 * torch.tensor(heading_to_forward(0.9), dtype=torch.float32)
    ahead[1] += 0.1
    out = reproject(ahead[None, None], valid[:, :1], values[:, :1], eye, heading, h)
    cols = torch.nonzero(out.mask[0])[:, 1]
    assert len(cols) == 1 and int(cols[0]) in (0, w - 1)


# ----------------------------------------------------------------------------- the view map


def test_map_coverage_is_a_symmetric_middle_band():
    for s, h in ((16, 16), (32, 32), (64, 32), (16, 9)):
        m = ViewEquirectMap.build(s, h)
        assert m.covered.shape == (h, 2 * h) and m.view_pixel.shape == (h, 2 * h)
        assert m.equirect_pixel.shape == (NUM_VIEWS * s * s,)
        assert 0.4 <= m.covered.mean() <= 0.56  # lat <= ~45 deg: half the rows
        rows = np.flatnonzero(m.covered.any(axis=1))
        assert np.array_equal(rows, np.arange(rows[0], rows[-1] + 1))  # contiguous
        assert rows[0] == h - 1 - rows[-1]  # symmetric about the equator
        np.testing.assert_array_equal(m.covered, m.covered[::-1])
        lat_deg = np.degrees(equirect_angles(h)[1])
        assert np.abs(lat_deg[rows]).max() <= 45.0
        assert m.covered[h // 2].all() and m.covered[(h - 1) // 2].all()
        assert (m.view_pixel[~m.covered] == 0).all()
        assert (m.equirect_cos[~m.covered] == 1.0).all()
    m = ViewEquirectMap.build(16, 16)
    assert m.covered.mean() == 0.5 and m.width_px == 32


@pytest.mark.parametrize("s, h", [(0, 16), (16, 1), (-3, 8)])
def test_map_rejects_bad_sizes(s, h):
    with pytest.raises(ValueError):
        ViewEquirectMap.build(s, h)


def test_map_lookups_agree_with_the_renderer_rays():
    s, h = 16, 16
    m = ViewEquirectMap.build(s, h)
    rays = panorama_rays(s, 0.0)  # [12 S S, 3] at heading 0
    eq_dirs = local_directions(h).numpy().reshape(-1, 3)
    cov = m.covered.reshape(-1)
    # Each covered equirect pixel reads the view pixel its direction falls in: its ray is within
    # half a view pixel's diagonal (at the view centre, the widest) of the direction.
    cos = np.sum(rays[m.view_pixel.reshape(-1)[cov]] * eq_dirs[cov], axis=1)
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() <= math.degrees(
        math.atan(math.sqrt(2) / s)
    )
    # Each view pixel's ray falls in the equirect pixel it writes: within half its diagonal.
    cos = np.sum(eq_dirs[m.equirect_pixel] * rays, axis=1)
    bound = math.degrees(math.hypot(math.pi / (2 * h), math.pi / (2 * h)))
    assert np.degrees(np.arccos(np.clip(cos, -1, 1))).max() <= bound
    # View k is centred k * 30 deg clockwise: its centre pixels sit at longitude k * 30 deg.
    lon = np.degrees(equirect_angles(h)[0])
    for k in range(NUM_VIEWS):
        col = m.equirect_pixel[k * s * s + (s // 2) * s + s // 2] % (2 * h)
        assert abs((lon[col] - k * 30.0 + 180.0) % 360.0 - 180.0) <= 360.0 / (2 * h)
    # No view ray rises above 45 deg (the top-edge middle; the corners are at 35.3 deg), so the
    # uncovered rows beyond 45 deg are truly unobserved.
    elevation = np.degrees(np.arcsin(rays[:, 1]))
    assert elevation.max() < 45.0 and elevation.min() > -45.0
    # The cosines turn range into z-depth.
    cos_axis = -rays[: s * s, 2]  # view 0 looks along -z
    np.testing.assert_allclose(m.view_cos, cos_axis, atol=1e-6)


@pytest.mark.parametrize("s, h", [(16, 8), (16, 16), (32, 32), (64, 32), (24, 32)])
def test_equirect_to_views_and_back_is_exact_on_covered_pixels(s, h):
    """Documented: a panorama taken to views and back is unchanged on the covered pixels. This
    holds while the equirect is at most ~1.5x finer than the views (H <= 1.5 S); at H >= 2 S
    several equirect pixels share one view pixel and it does not (e.g. S=16, H=32)."""
    m = ViewEquirectMap.build(s, h)
    rng = np.random.default_rng(s * 100 + h)
    w = equirect_width(h)
    rgb = rng.integers(0, 256, size=(2, h, w, 3), dtype=np.uint8)
    depth = rng.uniform(0.5, 9.0, size=(2, h, w)).astype(np.float32)
    depth[0, :, :3] = 0.0
    sem = rng.integers(1, 30000, size=(2, h, w)).astype(np.int16)  # unique-ish ids per pixel
    views = m.equirect_to_views(rgb, depth, sem)
    assert views[0].shape == (2, NUM_VIEWS, s, s, 3) and views[1].shape == (2, NUM_VIEWS, s, s)
    assert views[0].dtype == np.uint8 and views[1].dtype == np.float32
    assert views[2].dtype == np.int16
    back_rgb, back_depth, back_sem = m.views_to_equirect(*views)
    cov = np.broadcast_to(m.covered, sem.shape)
    np.testing.assert_array_equal(back_sem[cov], sem[cov])
    np.testing.assert_array_equal(back_rgb[cov], rgb[cov])
    np.testing.assert_allclose(back_depth[cov], depth[cov], rtol=1e-5)
    assert (back_sem[~cov] == 0).all() and (back_depth[~cov] == 0).all()
    assert (back_rgb[~cov] == 0).all()


def test_views_to_equirect_and_back_on_a_real_render(scene, renderer, pano_map):
    node = 3
    pano, (rgb, rng_m, sem) = equirect_render(
        renderer, pano_map, scene.viewpoint_graph.positions[node], 0.6
    )
    assert rgb.shape == (EQ_H, 2 * EQ_H, 3) and rng_m.dtype == np.float32 and sem.dtype == np.int16
    assert (rng_m[~pano_map.covered] == 0).all() and (rng_m[pano_map.covered] > 0).mean() > 0.9
    v_rgb, v_depth, v_sem = pano_map.equirect_to_views(rgb, rng_m, sem)
    # Every view pixel reads a covered equirect pixel.
    assert pano_map.covered.reshape(-1)[pano_map.equirect_pixel].all()
    agree = (v_sem == pano.semantic).mean()
    assert agree >= 0.9, agree
    both = (v_depth > 0) & (pano.depth > 0)
    assert both.mean() > 0.85
    err = np.abs(v_depth[both] - pano.depth[both])
    assert np.median(err) < 0.03, np.median(err)
    assert (np.abs(v_rgb.astype(int) - pano.rgb.astype(int)).max(-1) <= 20).mean() > 0.8


# ----------------------------------------------------------------------------- against the mesh


def test_equirect_range_matches_casting_its_directions(scene, renderer, caster, pano_map):
    graph = scene.viewpoint_graph
    cam = renderer.config.camera_height_m
    for node, heading in ((0, 0.0), (5, -1.3), (11, 2.2)):
        position = graph.positions[node]
        _, (_, rng_m, sem) = equirect_render(renderer, pano_map, position, heading)
        eye, head = torch_pose(position, heading, cam)
        dirs = world_directions(EQ_H, head)[0].numpy().reshape(-1, 3)
        hits = caster.cast(eye[0].numpy(), dirs)
        true = hits.distance_m.reshape(EQ_H, -1)
        true_sem = np.where(hits.face >= 0, scene.mesh.face_semantic[np.maximum(hits.face, 0)], 0)
        cov = pano_map.covered
        both = cov & (rng_m > 0) & np.isfinite(true)
        err = np.abs(rng_m[both] - true[both])
        assert np.median(err) < 0.03, (node, np.median(err))
        assert (err < 0.3).mean() > 0.9
        assert (true_sem.reshape(EQ_H, -1)[cov] == sem[cov]).mean() > 0.9
        # The world point of each pixel lies on the mesh: casting from the eye toward it hits it.
        points = unproject(torch.from_numpy(rng_m)[None], eye, head)[0].numpy()
        to_point = points[both] - eye[0].numpy()
        dist = np.linalg.norm(to_point, axis=1)
        np.testing.assert_allclose(dist, rng_m[both], rtol=1e-5)
        back = caster.cast(eye[0].numpy(), (to_point / dist[:, None]).astype(np.float32))
        assert np.median(np.abs(back.distance_m - dist)) < 0.03


# ----------------------------------------------------------------------------- reprojection


def test_reprojection_at_the_same_pose_is_exact_batched():
    rng = np.random.default_rng(0)
    h = 16
    range_m, values = synthetic_panorama(rng, 2, h, 4)
    eye = torch.tensor([[2.5, 1.25, -3.0], [-4.0, 0.75, 6.0]])
    heading = torch.tensor([1.1, -2.7])
    points, valid, flat_values = cloud(range_m, values, eye, heading)
    out = reproject(points, valid, flat_values, eye, heading, h)
    known = range_m > 0
    assert out.range_m.shape == (2, h, 2 * h) and out.values.shape == (2, h, 2 * h, 4)
    torch.testing.assert_close(out.mask, known)
    torch.testing.assert_close(out.range_m, range_m, atol=1e-4, rtol=0)
    assert torch.equal(out.values[known], values[known])
    assert (out.values[~known] == 0).all() and (out.range_m[~known] == 0).all()
    # Batch elements are independent: each alone gives the same.
    for i in range(2):
        alone = reproject(points[i : i + 1], valid[i : i + 1], flat_values[i : i + 1],
                          eye[i : i + 1], heading[i : i + 1], h)  # fmt: skip
        assert torch.equal(alone.range_m[0], out.range_m[i])
        assert torch.equal(alone.values[0], out.values[i])
    # Swapping the poses of the two clouds breaks the identity (the pose matters).
    swapped = reproject(points, valid, flat_values, eye.flip(0), heading.flip(0), h)
    assert (swapped.range_m - range_m).abs().max() > 1.0
    # Integer attributes keep their dtype and are copied exactly.
    ids = torch.from_numpy(rng.integers(1, 40, size=(2, h * 2 * h, 1))).to(torch.int16)
    out_ids = reproject(points, valid, ids, eye, heading, h)
    assert out_ids.values.dtype == torch.int16
    assert torch.equal(out_ids.values[known], ids.reshape(2, h, 2 * h, 1)[known])


def test_reprojection_at_the_same_pose_is_exact_on_a_real_render(scene, renderer, pano_map):
    position, heading = scene.viewpoint_graph.positions[7], -0.8
    _, (rgb, rng_m, sem) = equirect_render(renderer, pano_map, position, heading)
    eye, head = torch_pose(position, heading, renderer.config.camera_height_m)
    range_t = torch.from_numpy(rng_m)[None]
    values = torch.cat(
        [torch.from_numpy(rgb).float(), torch.from_numpy(sem).float()[..., None]], -1
    )
    points, valid, flat = cloud(range_t, values[None], eye, head)
    out = reproject(points, valid, flat, eye, head, EQ_H)
    known = range_t > 0
    assert known.float().mean() > 0.4
    torch.testing.assert_close(out.mask, known)
    torch.testing.assert_close(out.range_m, range_t, atol=1e-4, rtol=0)
    assert torch.equal(out.values[known], values[None][known])


def test_min_range_and_invalid_points_are_dropped():
    eye = torch.zeros(1, 3)
    points = torch.tensor([[[0.0, 0.0, -0.01], [0.0, 0.0, -2.0], [1.0, 0.0, 0.0]]])
    valid = torch.tensor([[True, False, True]])
    values = torch.tensor([[[1.0], [2.0], [3.0]]])
    out = reproject(points, valid, values, eye, torch.zeros(1), 8)
    assert int(out.mask.sum()) == 1 and out.values.sum() == 3.0
    empty = reproject(points, torch.zeros_like(valid), values, eye, torch.zeros(1), 8)
    assert not empty.mask.any() and (empty.range_m == 0).all()


def test_zbuffer_keeps_the_nearest_and_ties_go_to_the_lower_index():
    eye = torch.tensor([[0.5, 1.0, 0.5]])
    direction = torch.tensor([0.3, 0.1, -0.9])
    direction = direction / direction.norm()
    p_far, p_near = eye[0] + 4.0 * direction, eye[0] + 2.0 * direction
    values = torch.tensor([[[10.0], [20.0], [30.0], [40.0]]])
    valid = torch.ones(1, 4, dtype=torch.bool)
    heading = torch.tensor([0.2])
    # Far first, then near: the near one wins whatever its index.
    points = torch.stack([p_far, p_near, p_far, p_near])[None]
    out = reproject(points, valid, values, eye, heading, 16)
    assert int(out.mask.sum()) == 1
    assert out.values[out.mask].item() == 20.0  # the lower index of the two nearest
    assert out.range_m[out.mask].item() == pytest.approx(2.0, abs=1e-5)
    # Identical points: the lower index wins, also with splatting.
    same = torch.stack([p_near] * 4)[None]
    for splat in (0, 1, 2):
        out = reproject(same, valid, values, eye, heading, 16, splat_px=splat)
        assert (out.values[out.mask] == 10.0).all()
        assert int(out.mask.sum()) == (2 * splat + 1) ** 2
    # An invalid lower index does not count.
    out = reproject(same, torch.tensor([[False, True, True, True]]), values, eye, heading, 16)
    assert out.values[out.mask].item() == 20.0


def test_reprojection_is_deterministic():
    rng = np.random.default_rng(3)
    range_m, values = synthetic_panorama(rng, 2, 8, 3)
    eye = torch.tensor([[0.0, 1.25, 0.0], [1.0, 1.25, 1.0]])
    heading = torch.tensor([0.3, 0.3])
    points, valid, flat = cloud(range_m, values, eye, heading)
    # Many points per target pixel (a coarser, shifted target), with duplicates.
    points = torch.cat([points, points], dim=1)
    valid = torch.cat([valid, valid], dim=1)
    flat = torch.cat([flat, flat + 1.0], dim=1)
    target = eye + torch.tensor([0.7, 0.0, -0.4])
    for splat in (0, 1):
        a = reproject(points, valid, flat, target, heading + 0.5, 6, splat_px=splat)
        b = reproject(points, valid, flat, target, heading + 0.5, 6, splat_px=splat)
        assert torch.equal(a.range_m, b.range_m) and torch.equal(a.values, b.values)
        assert torch.equal(a.mask, b.mask)
        assert (a.values[a.mask] < 1.0).all()  # the first copy of each duplicate wins


def test_splatting_fills_neighbours_and_keeps_true_ranges():
    rng = np.random.default_rng(5)
    h = 16
    w = equirect_width(h)
    eye = torch.tensor([[1.0, 1.25, 2.0]])
    heading = torch.tensor([0.4])
    # A constant-range panorama: splatted copies never beat a point's own pixel.
    range_m = torch.full((1, h, w), 3.0)
    values = torch.from_numpy(rng.random((1, h, w, 2)).astype(np.float32))
    points, valid, flat = cloud(range_m, values, eye, heading)
    out = reproject(points, valid, flat, eye, heading, h, splat_px=1)
    assert out.mask.all()
    assert torch.equal(out.values, values)
    torch.testing.assert_close(out.range_m, range_m, atol=1e-4, rtol=0)
    # One point: a (2k+1)^2 block, columns wrapping round the seam, clipped at the pole rows.
    one = unproject(torch.full((1, h, w), 2.0), eye, heading)[:, 1, 0][:, None]
    out = reproject(
        one, torch.ones(1, 1, dtype=torch.bool), torch.ones(1, 1, 1), eye, heading, h, splat_px=1
    )
    rows, cols = torch.nonzero(out.mask[0], as_tuple=True)
    assert set(rows.tolist()) == {0, 1, 2} and set(cols.tolist()) == {w - 1, 0, 1}
    torch.testing.assert_close(out.range_m[out.mask], torch.full((9,), 2.0), atol=1e-5, rtol=0)
    # A nearer point's splat beats a farther point's own pixel (a foreground dilates).
    near_far = torch.cat([unproject(torch.full((1, h, w), 5.0), eye, heading)[:, 8, 10],
                          unproject(torch.full((1, h, w), 2.0), eye, heading)[:, 8, 11]])[None]  # fmt: skip
    out = reproject(near_far, torch.ones(1, 2, dtype=torch.bool), torch.tensor([[[1.0], [2.0]]]),
                    eye, heading, h, splat_px=1)  # fmt: skip
    assert out.values[0, 8, 10, 0] == 2.0 and out.range_m[0, 8, 10] == pytest.approx(2.0, abs=1e-5)


def pixel_of(points, eye, heading, h):
    """Independent float64 pixel coordinates (fractional row, column) of world points seen from
    ``eye [3]`` at ``heading``: longitude clockwise of the heading, row 0 at the zenith."""
    d = np.asarray(points, dtype=np.float64) - np.asarray(eye, dtype=np.float64)
    rng_m = np.linalg.norm(d, axis=-1)
    forward = heading_to_forward(heading)
    right = np.array([-forward[2], 0.0, forward[0]])
    lon = np.arctan2(d @ right, d @ forward) % (2 * math.pi)
    lat = np.arcsin(np.clip(d[..., 1] / rng_m, -1, 1))
    return (math.pi / 2 - lat) / math.pi * h, lon / (2 * math.pi) * (2 * h), rng_m


def test_reprojection_to_a_neighbouring_viewpoint(scene, renderer, pano_map):
    graph = scene.viewpoint_graph
    cam = renderer.config.camera_height_m
    rng = np.random.default_rng(11)
    w = equirect_width(EQ_H)
    edges = graph.edges[:: max(1, graph.num_edges // 6)][:6]
    errors, agree, report = [], [], []
    for i, j in edges:
        h_i, h_j = (float(v) for v in rng.uniform(-math.pi, math.pi, size=2))
        _, (_, rng_i, sem_i) = equirect_render(renderer, pano_map, graph.positions[i], h_i)
        _, (_, rng_j, sem_j) = equirect_render(renderer, pano_map, graph.positions[j], h_j)
        eye_i, head_i = torch_pose(graph.positions[i], h_i, cam)
        eye_j, head_j = torch_pose(graph.positions[j], h_j, cam)
        # Attributes: the semantic id and the point's own index.
        index = torch.arange(EQ_H * w).reshape(1, EQ_H, w, 1)
        values = torch.cat([torch.from_numpy(sem_i).long()[None, ..., None], index], dim=-1)
        points, valid, flat = cloud(torch.from_numpy(rng_i)[None], values, eye_i, head_i)
        out = reproject(points, valid, flat, eye_j, head_j, EQ_H)
        out1 = reproject(points, valid, flat, eye_j, head_j, EQ_H, splat_px=1)
        # Exact: each guidance pixel holds a real point, at its true range from the target eye,
        # whose direction lies in that pixel (or, splatted, within one pixel of it).
        pts = points[0].numpy()
        for res, reach in ((out, 0.5), (out1, 1.5)):
            rows, cols = np.nonzero(res.mask[0].numpy())
            chosen = res.values[0, rows, cols, 1].numpy()
            assert valid[0, chosen].all()
            fr, fc, true_range = pixel_of(pts[chosen], eye_j[0].numpy(), h_j, EQ_H)
            np.testing.assert_allclose(res.range_m[0, rows, cols].numpy(), true_range, atol=1e-4)
            assert np.abs(fr - (rows + 0.5)).max() <= reach + 1e-3
            dc = (fc - (cols + 0.5) + w / 2) % w - w / 2
            assert np.abs(dc).max() <= reach + 1e-3
        # Z-buffer: no valid point that falls well inside a pixel is nearer than the one kept.
        fr, fc, all_range = pixel_of(pts, eye_j[0].numpy(), h_j, EQ_H)
        inside = valid[0].numpy() & (all_range > 0.05)
        inside &= (np.abs(fr - np.floor(fr) - 0.5) < 0.499) & (
            np.abs(fc - np.floor(fc) - 0.5) < 0.499
        )
        pix = np.clip(np.floor(fr), 0, EQ_H - 1).astype(int) * w + np.floor(fc).astype(int) % w
        nearest = np.full(EQ_H * w, np.inf)
        np.minimum.at(nearest, pix[inside], all_range[inside])
        has = np.isfinite(nearest)
        kept = out.range_m[0].numpy().reshape(-1)
        assert out.mask[0].numpy().reshape(-1)[has].all()
        assert (kept[has] <= nearest[has] + 1e-4).all()
        # Against the true render at the target: right where guidance exists and it has depth.
        guided = out.mask[0].numpy() & (rng_j > 0)
        assert guided.mean() > 0.05
        errors.append(np.abs(out.range_m[0].numpy()[guided] - rng_j[guided]))
        agree.append(out.values[0, ..., 0].numpy()[guided] == sem_j[guided])
        report.append((int(i), int(j), float(np.median(errors[-1])), float(agree[-1].mean())))
        # Splatting leaves fewer holes.
        assert out1.mask.sum() > out.mask.sum()
    errors, agree = np.concatenate(errors), np.concatenate(agree)
    assert np.median(errors) < 0.2, report
    assert agree.mean() > 0.6, report
    assert min(r[3] for r in report) > 0.45, report


# ----------------------------------------------------------------------------- turning


def test_turn_equirect_equals_reprojecting_at_the_turned_heading():
    rng = np.random.default_rng(7)
    h = 16
    w = equirect_width(h)
    range_m, values = synthetic_panorama(rng, 2, h, 3)
    eye = torch.tensor([[1.0, 1.25, -1.0], [-2.0, 1.25, 3.0]])
    heading = torch.tensor([0.5, -1.9])
    points, valid, flat = cloud(range_m, values, eye, heading)
    base = reproject(points, valid, flat, eye, heading, h)
    image = torch.cat([base.values, base.range_m[..., None]], dim=-1)
    for k in ((1, -3), (5, 0), (-7, 32), (16, 9)):
        delta = torch.tensor(k, dtype=torch.float32) * (2 * math.pi / w)
        turned = turn_equirect(image, delta)
        direct = reproject(points, valid, flat, eye, heading + delta, h)
        assert torch.equal(turned[..., :3], direct.values), k
        torch.testing.assert_close(turned[..., 3], direct.range_m, atol=1e-4, rtol=0)
    # Left (counter-clockwise) by one column: what was at column c is now at column c + 1.
    turned = turn_equirect(image, torch.tensor([2 * math.pi / w, 0.0]))
    assert torch.equal(turned[0, :, 1:], image[0, :, :-1]) and torch.equal(turned[1], image[1])
    # A full turn, and a turn and back, are the identity; a nearest-column turn rounds.
    assert torch.equal(turn_equirect(image, torch.tensor([2 * math.pi, -2 * math.pi])), image)
    delta = torch.tensor([0.9, -2.2])
    assert torch.equal(turn_equirect(turn_equirect(image, delta), -delta), image)
    nearly = torch.tensor([3.2, -0.4]) * (2 * math.pi / w)
    assert torch.equal(
        turn_equirect(image, nearly),
        turn_equirect(image, torch.tensor([3.0, 0.0]) * (2 * math.pi / w)),
    )
    masks = turn_equirect(base.mask, torch.tensor([0.3, 0.3]))
    assert masks.dtype == torch.bool and masks.sum() == base.mask.sum()


def test_the_zbuffer_matches_a_brute_force_one_with_ties_and_splats():
    # The scatter-minimum z-buffer against the definition, element by element: per pixel the
    # least key (range, 2 % more per pixel of splat offset), ties to the earlier element
    # (own pixel before splatted copies, then the lower point index).
    gen = torch.Generator().manual_seed(4)
    h, w = 8, equirect_width(8)
    eye = torch.tensor([[0.3, 1.0, -0.2]])
    points = eye[:, None, :] + torch.round((torch.rand(1, 60, 3, generator=gen) - 0.5) * 8) / 2
    points = torch.cat([points, points[:, :10]], dim=1)  # exact duplicates
    valid = torch.rand(1, 70, generator=gen) > 0.1
    values = torch.arange(70, dtype=torch.float32).reshape(1, 70, 1)
    heading = torch.tensor([0.7])
    for splat in (0, 1):
        out = reproject(points, valid, values, eye, heading, h, splat_px=splat)
        # Pixels and ranges as reproject computes them (float32); the choice is brute force.
        d = points[0] - eye[0]
        rng = torch.linalg.vector_norm(d, dim=-1)
        lat = torch.asin((d[:, 1] / rng.clamp_min(1e-9)).clamp(-1.0, 1.0))
        lon = torch.remainder(heading[0] - torch.atan2(-d[:, 0], -d[:, 2]), 2.0 * math.pi)
        cols = torch.floor(lon / (2.0 * math.pi) * w).long().clamp(0, w - 1)
        rows = torch.floor((math.pi / 2.0 - lat) / math.pi * h).long().clamp(0, h - 1)
        offsets = sorted(
            ((dr, dc) for dr in range(-splat, splat + 1) for dc in range(-splat, splat + 1)),
            key=lambda o: max(abs(o[0]), abs(o[1])),
        )
        best: dict[tuple[int, int], tuple[float, int, int]] = {}
        for order, (dr, dc) in enumerate(offsets):
            spread = torch.tensor(float(max(abs(dr), abs(dc))))
            for i in range(70):
                if not valid[0, i] or rng[i] <= 0.05:
                    continue
                row, col = int(rows[i]) + dr, (int(cols[i]) + dc) % w
                if not 0 <= row < h:
                    continue
                key = float(rng[i] * (1.0 + 0.02 * spread))
                if (row, col) not in best or (key, order, i) < best[(row, col)]:
                    best[(row, col)] = (key, order, i)
        assert int(out.mask.sum()) == len(best)
        for (row, col), (_, _, i) in best.items():
            assert out.values[0, row, col, 0].item() == float(i)
