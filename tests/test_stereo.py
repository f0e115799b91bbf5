"""Stereo triangulation on pairs rendered by plain MuJoCo, checked against rendered depth."""

from __future__ import annotations

from dataclasses import dataclass, replace

import grasp_sim  # noqa: F401  (sets MUJOCO_GL before mujoco is imported)

# isort: split
import mujoco
import numpy as np
import pytest

from grasp_sim.exceptions import ImageError
from grasp_sim.perception import block_matching, rectification, stereo
from grasp_sim.world import cameras, layout
from grasp_sim.world.cameras import StereoRig

WIDTH, HEIGHT = 640, 480  # [px] the episode's size: stereo must work at it
BASELINE_M = 0.12  # [m] Bumblebee 2 baseline (Point Grey datasheet)
N_PIXELS = 80  # object pixels triangulated per pair
MEDIAN_ERR_M = 0.005  # [m] stereo's accuracy target at the table distance
GROSS_ERR_M = 0.02  # [m] an error beyond this is a mismatch
MAX_GROSS_FRACTION = 0.08  # silhouette and shadowed-face pixels may mismatch
MIN_VALID_FRACTION = 0.85  # object pixels that must get a disparity
TOP_FACE_Z_TOL_M = 0.004  # [m] triangulated top face against its true height
DISPARITY_TOL_PX = 0.5  # [px] median disparity error on the table
SNAP_PX = 5  # [px] snapping radius, beyond the 3 px gap to the silhouette
SNAP_DEPTH_TOL_M = 0.01  # [m] the snapped depth is the box's, not the table's (>5 cm apart)

BOX_HALF = np.array([0.06, 0.04, 0.05])  # [m] textured box on the table


def _make_rig(verge_deg: float) -> StereoRig:
    """The head of layout.py; each eye toed in by verge_deg (0: the world's parallel pair)."""
    parallel = cameras.make_rig(WIDTH, HEIGHT)
    eyes = []
    for sign, T in ((-1.0, parallel.T_world_left), (1.0, parallel.T_world_right)):
        a = -sign * np.deg2rad(verge_deg)  # rotation about the eye's y axis, inwards
        c, s = np.cos(a), np.sin(a)
        T = T.copy()
        T[:3, :3] = T[:3, :3] @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
        eyes.append(T)
    return replace(parallel, T_world_left=eyes[0], T_world_right=eyes[1])


def _camera_xml(name: str, T: np.ndarray, rig: StereoRig) -> str:
    attrs = cameras.mujoco_camera_attrs(T)
    pos, xyaxes = (" ".join(f"{a:.9f}" for a in attrs[k]) for k in ("pos", "xyaxes"))
    return f'<camera name="{name}" pos="{pos}" xyaxes="{xyaxes}" fovy="{rig.fovy_deg:.9f}"/>'


def _scene_xml(rig: StereoRig) -> str:
    z, c, h = layout.TABLE_TOP_Z, layout.WORKSPACE_CENTER, BOX_HALF
    return f"""<mujoco>
  <visual><global offwidth="{WIDTH}" offheight="{HEIGHT}"/><map znear="0.05" zfar="10"/></visual>
  <asset>
    <texture name="checker" type="2d" builtin="checker" rgb1=".8 .6 .3" rgb2=".2 .3 .6"
             width="512" height="512" mark="random" random="0.4" markrgb="1 1 1"/>
    <material name="box" texture="checker" texrepeat="8 8"/>
    <texture name="noise" type="2d" builtin="flat" rgb1=".5 .5 .5" width="256" height="256"
             mark="random" random="0.5" markrgb="0 0 0"/>
    <material name="table" texture="noise" texrepeat="4 4"/>
  </asset>
  <worldbody>
    <light pos="0.5 0 3" dir="0 0 -1" diffuse=".8 .8 .8"/>
    <geom name="box" type="box" pos="{c[0]} {c[1]} {z + h[2]}" size="{h[0]} {h[1]} {h[2]}"
          euler="0 0 0.4" material="box"/>
    <geom name="table" type="box" pos="0.6 0 {z - 0.02}" size="0.4 0.6 0.02" material="table"/>
    {_camera_xml("left", rig.T_world_left, rig)}
    {_camera_xml("right", rig.T_world_right, rig)}
  </worldbody>
</mujoco>"""


@dataclass(frozen=True)
class Pair:
    rig: StereoRig
    left: np.ndarray
    right: np.ndarray
    depth: np.ndarray  # (H, W) [m] along the left optical axis
    box: np.ndarray  # (H, W) bool, left pixels on the box


def _render_pair(verge_deg: float) -> Pair:
    rig = _make_rig(verge_deg)
    model = mujoco.MjModel.from_xml_string(_scene_xml(rig))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    with mujoco.Renderer(model, HEIGHT, WIDTH) as renderer:
        images = []
        for cam in ("left", "right"):
            renderer.update_scene(data, cam)
            images.append(renderer.render().copy())
        renderer.enable_depth_rendering()
        renderer.update_scene(data, "left")
        depth = renderer.render().copy()
        renderer.disable_depth_rendering()
        renderer.enable_segmentation_rendering()
        renderer.update_scene(data, "left")
        seg = renderer.render()[:, :, 0].copy()
    box = seg == mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "box")
    return Pair(rig, images[0], images[1], depth, box)


@pytest.fixture(scope="module", params=[0.0, 2.0], ids=["parallel", "verged2deg"])
def pair(request) -> Pair:
    return _render_pair(request.param)


def _true_world_point(p: Pair, u: int, v: int) -> np.ndarray:
    ray = np.linalg.solve(p.rig.K, [u, v, 1.0])
    return p.rig.T_world_left[:3, :3] @ (p.depth[v, u] * ray) + p.rig.T_world_left[:3, 3]


def _box_pixels(p: Pair, mask: np.ndarray, n: int) -> list[tuple[int, int]]:
    vs, us = np.nonzero(mask)
    idx = np.random.default_rng(0).choice(len(vs), size=min(n, len(vs)), replace=False)
    return [(int(us[i]), int(vs[i])) for i in idx]


def test_triangulates_object_pixels_within_tolerance(pair: Pair) -> None:
    """Box pixels triangulate to their rendered-depth points: median error <= 5 mm."""
    errors, missing = [], 0
    for u, v in _box_pixels(pair, pair.box, N_PIXELS):
        point = stereo.triangulate_pixel(pair.left, pair.right, pair.rig, (u, v))
        if point is None:
            missing += 1
            continue
        errors.append(np.linalg.norm(point - _true_world_point(pair, u, v)))
    errors = np.asarray(errors)
    assert len(errors) >= MIN_VALID_FRACTION * N_PIXELS, f"{missing} pixels had no disparity"
    assert np.median(errors) <= MEDIAN_ERR_M, f"median error {np.median(errors) * 1000:.2f} mm"
    assert np.mean(errors > GROSS_ERR_M) <= MAX_GROSS_FRACTION


def test_top_face_lies_at_its_true_height(pair: Pair) -> None:
    """Pixels of the box's top face triangulate to the face's known height."""
    top_z = layout.TABLE_TOP_Z + 2 * BOX_HALF[2]
    world_z = _world_z_of_depth(pair)
    top = pair.box & (np.abs(world_z - top_z) < 1e-3)
    zs = [
        point[2]
        for u, v in _box_pixels(pair, top, 30)
        if (point := stereo.triangulate_pixel(pair.left, pair.right, pair.rig, (u, v))) is not None
    ]
    assert len(zs) >= 0.8 * 30
    assert abs(np.median(zs) - top_z) <= TOP_FACE_Z_TOL_M


def _world_z_of_depth(p: Pair) -> np.ndarray:
    vs, us = np.mgrid[0 : p.rig.height, 0 : p.rig.width]
    rays = np.linalg.solve(p.rig.K, np.stack([us, vs, np.ones_like(us)]).reshape(3, -1))
    pts = p.rig.T_world_left[:3, :3] @ (rays * p.depth.reshape(1, -1))
    return (pts[2] + p.rig.T_world_left[2, 3]).reshape(p.depth.shape)


def test_disparity_of_parallel_pair_is_fB_over_Z() -> None:
    """On a parallel pair the full disparity map equals f*B/Z on the table."""
    p = _render_pair(0.0)
    disparity = block_matching.compute_disparity(p.left, p.right, p.rig)
    assert disparity.shape == (HEIGHT, WIDTH) and disparity.dtype == np.float32
    f = rectification.rectify(p.rig).P1[0, 0]
    table = ~p.box & (p.depth < 2.0) & np.isfinite(disparity)
    assert table.mean() > 0.5
    err = np.abs(disparity[table] - f * BASELINE_M / p.depth[table])
    assert np.median(err) <= DISPARITY_TOL_PX


def test_no_disparity_returns_none(pair: Pair) -> None:
    """A pixel with nothing to match (empty sky, a blank pair, off the image) gives None."""
    sky = (WIDTH // 2, 3)  # above the table's far edge: the black background
    assert pair.depth[sky[1], sky[0]] > 2.0
    assert stereo.triangulate_pixel(pair.left, pair.right, pair.rig, sky) is None
    blank = np.full_like(pair.left, 128)
    assert stereo.triangulate_pixel(blank, blank, pair.rig, (320, 240)) is None
    assert stereo.triangulate_pixel(pair.left, pair.right, pair.rig, (-50, 240)) is None


def test_wrong_image_shape_is_an_image_error(pair: Pair) -> None:
    """A pair at the wrong size is refused with an ImageError."""
    with pytest.raises(ImageError):
        stereo.triangulate_pixel(pair.left[:100], pair.right[:100], pair.rig, (10, 10))


@pytest.mark.parametrize("name", ["mug", "box"])
def test_triangulates_world_scene_silhouettes(name: str) -> None:
    """On a world scene (plain colours: only edges match) edge pixels triangulate <= 5 mm."""
    import cv2

    from grasp_sim.world.objects import get_object
    from grasp_sim.world.scene import build_scene
    from grasp_sim.world.scene_settings import SceneSettings

    scene = build_scene(get_object(name), np.random.default_rng(0), SceneSettings())
    try:
        left, right = scene.render_stereo()
        depth = scene.render_depth("left")
        obj = scene.render_object_mask("left")
    finally:
        scene.close()
    inner = cv2.erode(obj.astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
    vs, us = np.nonzero(obj & ~inner)
    idx = np.random.default_rng(0).choice(len(vs), size=40, replace=False)
    errors = []
    for u, v in zip(us[idx], vs[idx], strict=True):
        point = stereo.triangulate_pixel(left, right, scene.rig, (int(u), int(v)))
        if point is not None:
            truth = scene.rig.backproject(np.array([[u, v]]), np.array([depth[v, u]]))[0]
            errors.append(np.linalg.norm(point - truth))
    assert len(errors) >= MIN_VALID_FRACTION * 40
    assert np.median(errors) <= MEDIAN_ERR_M


def test_snap_takes_the_nearer_surface_beside_a_silhouette(pair: Pair) -> None:
    """A pixel on the table just right of the box gets the box's depth with snapping on."""
    rows = np.flatnonzero(pair.box.any(axis=1))
    v = int(rows[len(rows) // 2])
    u = int(np.flatnonzero(pair.box[v]).max()) + 3  # 3 px right of the silhouette
    assert not pair.box[v, u]
    plain = stereo.triangulate(pair.left, pair.right, pair.rig, (u, v))
    snap = replace(block_matching.DEFAULT_SETTINGS, snap_to_near_px=SNAP_PX)
    snapped = stereo.triangulate(pair.left, pair.right, pair.rig, (u, v), snap)
    box_depth = pair.depth[v, u - 3]
    assert abs(plain.point_camera[2] - pair.depth[v, u]) <= SNAP_DEPTH_TOL_M  # the table
    assert abs(snapped.point_camera[2] - box_depth) <= SNAP_DEPTH_TOL_M  # the box


def test_dense_points_lie_on_the_rendered_surface(pair: Pair) -> None:
    """``triangulate_image``: one dense matching gives every box pixel its rendered-depth
    point (median within 5 mm, most pixels matched), and a box pixel's dense point agrees
    with ``triangulate_pixel``'s pooled one."""
    points = stereo.triangulate_image(pair.left, pair.right, pair.rig)
    assert points.shape == (HEIGHT, WIDTH, 3)
    vs, us = np.nonzero(pair.box)
    found = np.isfinite(points[vs, us, 2])
    assert found.mean() >= MIN_VALID_FRACTION
    seen = zip(us[found], vs[found], strict=True)
    truth = np.array([_true_world_point(pair, u, v) for u, v in seen])
    errors = np.linalg.norm(points[vs[found], us[found]] - truth, axis=1)
    assert np.median(errors) <= MEDIAN_ERR_M and np.mean(errors > GROSS_ERR_M) <= 0.1
    u, v = _box_pixels(pair, pair.box, 1)[0]
    pooled = stereo.triangulate_pixel(pair.left, pair.right, pair.rig, (u, v))
    assert np.linalg.norm(points[v, u] - pooled) < 0.01


def test_rectified_grid_is_the_exact_map_within_a_twentieth_pixel() -> None:
    """The interpolated pixel map equals ``rectified_pixels`` solved exactly (every 7th
    pixel of a distorted, verged calibrated rig, off the 8-px grid), within 0.05 px."""
    from grasp_sim.perception.camera_chain import pipeline_rig
    from grasp_sim.world.camera_head import lens_rig
    from grasp_sim.world.camera_model import get_camera_model

    model = get_camera_model("bumblebee2")
    rig = pipeline_rig(model, lens_rig(model, cameras.make_rig(WIDTH, HEIGHT)), seed=0)
    grid = stereo.rectified_grid(rig, WIDTH, HEIGHT)
    v, u = np.mgrid[0:HEIGHT:7, 0:WIDTH:7]
    exact = rectification.rectified_pixels(rig, np.column_stack([u.ravel(), v.ravel()]))
    assert np.abs(grid[v.ravel(), u.ravel()] - exact).max() < 0.05
