"""The simulator against its own geometry: projection, depth, ground-truth boxes, omni ring, thermal, determinism,
collisions, scripted actors, odometry and marker fixes, self-occlusion.

Scenarios are built in code with :func:`scenario_from_dict`; every test is a few ticks of a small room.
"""

from __future__ import annotations

import copy
import math
from typing import Any

import cv2
import numpy as np
import pytest

from perception.cameras import OmniCamera, body_to_world, project_world, world_to_optical
from perception.frames import BoxTruth, depth_from_mm_u16, depth_to_mm_u16
from sim_fixtures.render import CEILING, FLOOR, WALL0, Buffers
from sim_fixtures.scenario import Scenario, scenario_from_dict
from sim_fixtures.sensors import SimCamera
from sim_fixtures.simulator import Simulator, run_stream

QUIET_NOISE = {"wheel_slip": 0.0, "gyro_noise_rps": 0.0, "gyro_bias_rps": 0.0, "accel_noise_mps2": 0.0,
               "accel_bias_mps2": 0.0, "marker_xy_std_m": 0.0, "marker_theta_std_rad": 0.0}
X_WALL = WALL0 + 1  # the wall x = sx


def scenario(*, size=(8.0, 8.0), target: dict[str, Any] | None = None, robots: list[dict[str, Any]] | None = None,
             obstacles: list[dict[str, Any]] | None = None, bystanders: list[dict[str, Any]] | None = None,
             seed: int = 5, dt: float = 0.1, duration: float = 20.0, **world: Any) -> Scenario:
    raw: dict[str, Any] = {
        "name": "test", "seed": seed, "duration_s": duration, "dt_s": dt,
        "world": {"size_m": list(size), "wall_height_m": 2.6, "lighting": {"variation": 0.0}, **world},
        "target": target or {"kind": "human", "waypoints_m": [[size[0] - 0.5, size[1] - 0.5]]},
        "robots": robots or [{"name": "r", "start_pose": [1.0, size[1] / 2, 0.0]}],
    }
    if obstacles:
        raw["world"]["obstacles"] = obstacles
    if bystanders:
        raw["bystanders"] = bystanders
    return scenario_from_dict(copy.deepcopy(raw))


def camera(sim: Simulator, robot: str, name: str) -> SimCamera:
    return next(c for c in sim.robots[robot].cameras if c.info.name == name)


def render_buffers(sim: Simulator, robot: str, name: str, *, include_own: bool = False,
                   only_actor: str | None = None) -> Buffers:
    """Render what camera ``name`` of ``robot`` sees now, with the camera placed from its mount (not by SimCamera)."""
    r = sim.robots[robot]
    cam = camera(sim, robot, name)
    prims = sim.scene_prims()
    if not include_own:
        own = set(range(*r.body.id_range))
        prims = [p for p in prims if p.obj not in own]
    if only_actor is not None:
        lo, hi = actor_ids(sim, only_actor)
        prims = [p for p in prims if lo <= p.obj < hi]
    pose = tuple(float(v) for v in r.drive.pose)
    rot, t = body_to_world(pose)
    cam_w = rot @ np.asarray(cam.info.mount_m) + t
    return cam.renderer.render(prims, float(cam_w[0]), float(cam_w[1]), pose[2])


def actor_ids(sim: Simulator, actor: str) -> tuple[int, int]:
    for name, _, lo, hi in sim.tables.actor_ranges:
        if name == actor:
            return lo, hi
    raise KeyError(actor)


def ids_in(obj: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """Cells whose object id lies in [lo, hi): one actor's pixels."""
    return (obj >= lo) & (obj < hi)


def obj_id(sim: Simulator, name: str) -> int:
    return sim.table.obj_names.index(name)


def bbox(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    ys, xs = np.nonzero(mask)
    if xs.size == 0:
        return None
    return float(xs.min()), float(ys.min()), float(xs.max() - xs.min() + 1), float(ys.max() - ys.min() + 1)


def box_of(boxes: list[BoxTruth], actor: str) -> BoxTruth:
    found = [b for b in boxes if b.actor == actor]
    assert len(found) == 1, f"{actor} not (once) in {boxes}"
    return found[0]


def stereo_sigma(z: float, cam: SimCamera) -> float:
    return z * z * cam.spec.disparity_noise_px / (cam.info.fx * cam.spec.baseline_m)


# -------------------------------------------------------------------------------------- projection vs render


@pytest.mark.parametrize(("pole", "heading", "yaw_deg"), [
    ((4.0, 4.3), 0.0, 0.0),  # ahead, a little to the left
    ((1.3, 6.5), 0.0, 90.0),  # a camera mounted looking left
    ((2.5, 6.0), 1.2, -30.0),  # a turned robot and a turned camera
])
def test_thin_cylinder_renders_where_its_axis_projects(pole, heading: float, yaw_deg: float) -> None:
    sim = Simulator(scenario(obstacles=[{"kind": "cylinder", "name": "pole", "center_m": list(pole),
                                         "size_m": [0.05, 1.5]}],
                             robots=[{"name": "r", "start_pose": [1.0, 4.0, heading],
                                      "stereo": {"yaw_deg": yaw_deg}}]))
    bundle = sim.reset()["r"]
    info = sim.camera_infos()["r"]["left"]
    assert info.yaw_rad == pytest.approx(math.radians(yaw_deg))
    pid = obj_id(sim, "pole")
    buf = render_buffers(sim, "r", "left")
    for h in (0.2, 0.4, 0.8, 1.2):
        uv, valid = project_world(np.array([[pole[0], pole[1], h]]), bundle.truth.robot_pose, info)
        assert valid.all()
        u, v = uv[0]
        assert 0 <= u < info.width and 0 <= v < info.height
        row = int(round(v))
        cols = np.flatnonzero(buf.OBJ[row] == pid)
        assert cols.size >= 4, f"pole not in row {row}"
        assert abs(cols.mean() - u) <= 1.0  # the axis is the centre of the pole's pixels in that row
        assert buf.OBJ[row, int(round(u))] == pid
    # the top edge: the front of the top rim projects onto the first pole row of that column
    rot, t = body_to_world(bundle.truth.robot_pose)
    cam_w = rot @ np.asarray(info.mount_m) + t
    d = np.array([pole[0] - cam_w[0], pole[1] - cam_w[1]])
    front = np.array(pole) - 0.05 * d / np.linalg.norm(d)
    uv, _ = project_world(np.array([[front[0], front[1], 1.5]]), bundle.truth.robot_pose, info)
    col = int(round(uv[0, 0]))
    top_row = int(np.flatnonzero(buf.OBJ[:, col] == pid).min())
    assert abs(top_row - uv[0, 1]) <= 1.0


def test_thin_cylinder_seen_by_right_camera_shifted_by_disparity() -> None:
    pole = (4.0, 4.3)
    sim = Simulator(scenario(obstacles=[{"kind": "cylinder", "name": "pole", "center_m": list(pole),
                                         "size_m": [0.05, 1.5]}]))
    bundle = sim.reset()["r"]
    infos = sim.camera_infos()["r"]
    pid = obj_id(sim, "pole")
    p = np.array([[pole[0], pole[1], 0.6]])
    for name in ("left", "right"):
        uv, _ = project_world(p, bundle.truth.robot_pose, infos[name])
        buf = render_buffers(sim, "r", name)
        cols = np.flatnonzero(buf.OBJ[int(round(uv[0, 1]))] == pid)
        assert abs(cols.mean() - uv[0, 0]) <= 1.0
    ul = project_world(p, bundle.truth.robot_pose, infos["left"])[0][0, 0]
    ur = project_world(p, bundle.truth.robot_pose, infos["right"])[0][0, 0]
    z = world_to_optical(p, bundle.truth.robot_pose, infos["left"])[0, 2]
    assert ul - ur == pytest.approx(infos["left"].fx * camera(sim, "r", "left").spec.baseline_m / z, rel=1e-6)


def test_rotated_box_silhouette_spans_its_projected_corners() -> None:
    cx, cy, sx, sy, yaw = 4.5, 3.6, 0.8, 0.4, 30.0
    sim = Simulator(scenario(obstacles=[{"kind": "box", "name": "crate", "center_m": [cx, cy],
                                         "size_m": [sx, sy, 0.9], "yaw_deg": yaw}]))
    bundle = sim.reset()["r"]
    info = sim.camera_infos()["r"]["left"]
    buf = render_buffers(sim, "r", "left")
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    corners = np.array([[cx + c * a - s * b, cy + s * a + c * b, 0.45]
                        for a in (-sx / 2, sx / 2) for b in (-sy / 2, sy / 2)])
    uv, valid = project_world(corners, bundle.truth.robot_pose, info)
    assert valid.all()
    row = int(round(info.cy + 20))  # below the horizon: the box is 0.9 m tall, the camera 0.4 m high
    cols = np.flatnonzero(buf.OBJ[row] == obj_id(sim, "crate"))
    assert cols.size > 0
    # a box's horizontal extent in a level camera is set by its extreme corners' azimuths
    assert abs(cols.min() - uv[:, 0].min()) <= 1.0
    assert abs(cols.max() - uv[:, 0].max()) <= 1.0


def test_human_head_renders_where_its_centre_projects() -> None:
    tx, ty, height = 4.0, 4.0315, 1.75  # straight ahead of the left camera
    sim = Simulator(scenario(target={"kind": "human", "height_m": height, "waypoints_m": [[tx, ty]]}))
    bundle = sim.reset()["r"]
    info = sim.camera_infos()["r"]["left"]
    head = obj_id(sim, "target.head")
    head_r = 0.105 * height / 1.75
    heading = sim.actors[0].state[2]
    centre = np.array([[tx + 0.01 * math.cos(heading), ty + 0.01 * math.sin(heading), height - head_r]])
    uv, valid = project_world(centre, bundle.truth.robot_pose, info)
    assert valid.all()
    buf = render_buffers(sim, "r", "left")
    u, v = uv[0]
    assert buf.OBJ[int(round(v)), int(round(u))] == head
    obj = buf.OBJ
    rows, cols = np.nonzero(obj == head)
    assert abs(np.flatnonzero(buf.OBJ[int(round(v))] == head).mean() - u) <= 1.0
    # the head's pixels are centred on the projected centre
    assert abs(cols.mean() - u) <= 1.0 and abs(rows.mean() - v) <= 1.0
    # a sphere off the optical axis (here mostly above it) projects to an ellipse stretched along the radial
    # direction: semi-axes f sin(a) / sqrt(cos^2 t - sin^2 a) across, f sin(a) cos(a) / (cos^2 t - sin^2 a) along
    c_opt = world_to_optical(centre, bundle.truth.robot_pose, info)[0]
    sin_a = head_r / np.linalg.norm(c_opt)
    cos_t = c_opt[2] / np.linalg.norm(c_opt)
    k = cos_t**2 - sin_a**2
    across, along = info.fx * sin_a / math.sqrt(k), info.fx * sin_a * math.sqrt(1 - sin_a**2) / k
    assert abs(c_opt[0]) < 0.1 * abs(c_opt[1])  # the head is almost straight above the axis: rows are radial
    assert (cols.max() - cols.min() + 1) / 2 == pytest.approx(across, abs=0.75)
    assert (rows.max() - rows.min() + 1) / 2 == pytest.approx(along, abs=0.75)


# --------------------------------------------------------------------------------------------------- depth


def wall_scenario(distance: float, **stereo: Any) -> Scenario:
    """A robot facing the wall x = sx with its left camera ``distance`` from it; camera 1.3 m up (mid-wall)."""
    sx = 6.0
    mount_x = 0.05
    robot = {"name": "r", "start_pose": [sx - distance - mount_x, 5.0, 0.0],
             "stereo": {"mount_m": [mount_x, 0.0315, 1.3], **stereo}}
    return scenario(size=(sx, 10.0), robots=[robot], target={"kind": "human", "waypoints_m": [[0.5, 9.5]]})


def test_depth_of_a_wall_is_its_distance_within_stereo_noise() -> None:
    d = 3.0
    sim = Simulator(wall_scenario(d))
    bundle = sim.reset()["r"]
    cam = camera(sim, "r", "left")
    depth = bundle.depth
    assert depth is not None and depth.shape == (480, 640) and depth.dtype == np.float32
    buf = render_buffers(sim, "r", "left")
    assert np.all(buf.OBJ[140:340] == X_WALL)
    region = depth[140:340, 280:360]
    sigma = stereo_sigma(d, cam)
    n = np.count_nonzero(~np.isnan(region))
    assert n > 0.98 * region.size  # a few dropouts only
    assert abs(float(np.nanmedian(region)) - d) < 4 * 1.26 * sigma / math.sqrt(n) + 0.0015
    assert float(np.nanstd(region)) == pytest.approx(sigma, rel=0.1)


def test_depth_noise_grows_with_the_square_of_range() -> None:
    stds = {}
    for d in (1.5, 4.0):
        sim = Simulator(wall_scenario(d))
        depth = sim.reset()["r"].depth
        stds[d] = float(np.nanstd(depth[160:320, 200:440]))
        assert stds[d] == pytest.approx(stereo_sigma(d, camera(sim, "r", "left")), rel=0.12)
    assert stds[4.0] / stds[1.5] == pytest.approx((4.0 / 1.5) ** 2, rel=0.15)


def test_depth_is_z_depth_across_the_row_not_ray_length() -> None:
    d = 2.5
    sim = Simulator(wall_scenario(d, disparity_noise_px=0.0))
    depth = sim.reset()["r"].depth
    buf = render_buffers(sim, "r", "left")
    rows = slice(200, 280)
    assert np.all(buf.OBJ[rows] == X_WALL)
    band = depth[rows]
    valid = ~np.isnan(band)
    assert valid.mean() > 0.99
    np.testing.assert_array_equal(band[valid], np.float32(d))  # every column, also at the image edge
    # with noise, column bands at the edges and the centre agree within the noise of their medians
    sim = Simulator(wall_scenario(d))
    depth = sim.reset()["r"].depth
    sigma = stereo_sigma(d, camera(sim, "r", "left"))
    for c0 in (0, 150, 305, 460, 610):
        blk = depth[rows, c0:c0 + 30]
        n = np.count_nonzero(~np.isnan(blk))
        assert abs(float(np.nanmedian(blk)) - d) < 4 * 1.26 * sigma / math.sqrt(n) + 0.0015
    ray_length_at_edge = d * math.hypot(1.0, (0 - 319.5) / 320.0)
    assert abs(float(np.nanmedian(depth[rows, 0:30])) - ray_length_at_edge) > 0.5


def test_floor_depth_is_z_depth_of_the_floor_row() -> None:
    """Noise-free depth of the floor: a camera at height hc sees it at z = hc * fy / (v - cy) in row v."""
    sim = Simulator(wall_scenario(2.5, disparity_noise_px=0.0))
    depth = sim.reset()["r"].depth
    info = sim.camera_infos()["r"]["left"]
    obj = render_buffers(sim, "r", "left").OBJ
    hc = info.mount_m[2]
    checked = 0
    for v in range(450, 480):
        floor = obj[v] == FLOOR
        assert floor.all()
        vals = depth[v][~np.isnan(depth[v])]
        assert vals.size > 0.98 * info.width
        np.testing.assert_allclose(vals, hc * info.fy / (v - info.cy), atol=0.0011)
        checked += 1
    assert checked == 30


def test_depth_nan_below_min_range() -> None:
    sim = Simulator(wall_scenario(0.4, min_range_m=0.5))
    depth = sim.reset()["r"].depth
    wall = render_buffers(sim, "r", "left").OBJ == X_WALL
    assert wall.sum() > 50000
    assert np.isnan(depth[wall]).all()


def test_depth_nan_beyond_max_range_and_quantised_to_mm() -> None:
    sim = Simulator(wall_scenario(3.0, max_range_m=2.0))
    depth = sim.reset()["r"].depth
    buf = render_buffers(sim, "r", "left")
    wall = buf.OBJ == X_WALL
    assert wall.sum() > 10000
    assert np.isnan(depth[wall]).all()
    floor = buf.OBJ == FLOOR
    z = buf.R * camera(sim, "r", "left").renderer.grid.depth_factor[None, :]
    near_floor = floor & (z < 1.8) & (z > 0.3)
    assert near_floor.sum() > 1000
    assert np.mean(~np.isnan(depth[near_floor])) > 0.95  # the near floor keeps its depth
    valid = ~np.isnan(depth)
    # the cut is made on the true range, so a measured value may exceed it by the noise only
    assert np.nanmax(depth) <= 2.0 + 5 * stereo_sigma(2.0, camera(sim, "r", "left"))
    # whole millimetres: the 16-bit millimetre encoding round-trips exactly
    np.testing.assert_array_equal(depth_from_mm_u16(depth_to_mm_u16(depth))[valid], depth[valid])
    mm = depth[valid].astype(np.float64) * 1000.0
    assert np.abs(mm - np.rint(mm)).max() < 1e-3


# --------------------------------------------------------------------------------------------- truth boxes


def occluder(height: float, half_width: float) -> dict[str, Any]:
    return {"kind": "box", "name": "screen", "center_m": [3.0, 4.0], "size_m": [0.1, 2 * half_width, height]}


TARGET = {"kind": "human", "height_m": 1.75, "waypoints_m": [[5.0, 4.1]]}


def test_boxes_match_rendered_pixels_and_projection() -> None:
    sim = Simulator(scenario(target=TARGET))
    bundle = sim.reset()["r"]
    infos = sim.camera_infos()["r"]
    lo, hi = actor_ids(sim, "target")
    for name in ("left", "right"):
        bt = box_of(bundle.truth.boxes[name], "target")
        assert bt.kind == "human"
        buf = render_buffers(sim, "r", name)
        mine = ids_in(buf.OBJ, lo, hi)
        assert bt.box == bbox(mine)
        assert bt.full_box == bt.box
        assert bt.visible_fraction == 1.0
        assert not bt.truncated
        # the box sits where the target's world position projects (a person seen from behind is symmetric)
        uv, valid = project_world(np.array([[5.0, 4.1, 0.9]]), bundle.truth.robot_pose, infos[name])
        assert valid.all()
        x, y, w, h = bt.box
        assert abs(x + (w - 1) / 2 - uv[0, 0]) <= 2.0
        assert y <= uv[0, 1] <= y + h
        # the top of the box is the head's upper tangent ray in the column of the head's centre
        head = np.array([5.0 + 0.01, 4.1, 1.75 - 0.105])
        rot, t = body_to_world(bundle.truth.robot_pose)
        cam_w = rot @ np.asarray(infos[name].mount_m) + t
        rel = head - cam_w
        dist, horiz = float(np.linalg.norm(rel)), float(np.hypot(rel[0], rel[1]))
        top_elev = math.atan2(rel[2], horiz) + math.asin(0.105 / dist)
        u_head = project_world(head[None, :], bundle.truth.robot_pose, infos[name])[0][0, 0]
        hnorm = math.hypot(1.0, (u_head - infos[name].cx) / infos[name].fx)
        assert abs(y - (infos[name].cy - infos[name].fy * hnorm * math.tan(top_elev))) <= 1.0


def test_partly_occluded_target_box_and_visible_fraction() -> None:
    sim_free = Simulator(scenario(target=TARGET))
    free = box_of(sim_free.reset()["r"].truth.boxes["left"], "target")
    sim = Simulator(scenario(target=TARGET, obstacles=[occluder(1.0, 0.6)]))
    bt = box_of(sim.reset()["r"].truth.boxes["left"], "target")
    assert 0.0 < bt.visible_fraction < 1.0
    lo, hi = actor_ids(sim, "target")
    buf = render_buffers(sim, "r", "left")
    assert bt.box == bbox(ids_in(buf.OBJ, lo, hi))
    assert bt.box[3] < free.box[3]  # legs hidden: a shorter visible box
    assert bt.box[1] == free.box[1]  # same head
    assert bt.full_box == free.box  # silhouette ignores the occluder
    alone = render_buffers(sim, "r", "left", only_actor="target").OBJ
    assert bt.full_box == bbox(ids_in(alone, lo, hi))
    vis = np.count_nonzero(ids_in(buf.OBJ, lo, hi))
    full = np.count_nonzero(ids_in(alone, lo, hi))
    assert bt.visible_fraction == pytest.approx(vis / full, abs=1e-12)


def test_fully_hidden_target_has_no_box_but_keeps_its_silhouette() -> None:
    sim_free = Simulator(scenario(target=TARGET))
    free = box_of(sim_free.reset()["r"].truth.boxes["left"], "target")
    sim = Simulator(scenario(target=TARGET, obstacles=[occluder(2.5, 0.8)]))
    bt = box_of(sim.reset()["r"].truth.boxes["left"], "target")
    assert bt.box is None
    assert bt.visible_fraction == 0.0
    assert bt.full_box == free.box


def test_target_out_of_view_has_no_box_entry() -> None:
    sim = Simulator(scenario(target={"kind": "human", "waypoints_m": [[0.5, 0.5]]},
                             robots=[{"name": "r", "start_pose": [4.0, 4.0, 0.0]}]))
    boxes = sim.reset()["r"].truth.boxes
    assert all(b.actor != "target" for b in boxes["left"])


def test_truncated_box_at_image_border() -> None:
    sim = Simulator(scenario(target={"kind": "human", "waypoints_m": [[2.5, 4.0]]},
                             robots=[{"name": "r", "start_pose": [1.0, 4.0, 0.0]}]))
    bt = box_of(sim.reset()["r"].truth.boxes["left"], "target")
    assert bt.truncated  # 1.45 m away the person is taller than the view
    assert bt.full_box[1] == 0.0


# ---------------------------------------------------------------------------------------------------- omni


@pytest.mark.parametrize(("target", "heading", "yaw_deg"), [
    ((6.0, 4.0), 0.0, 0.0),  # straight ahead
    ((4.0, 6.5), 0.0, 0.0),  # to the left
    ((2.0, 2.0), 0.5, 0.0),  # behind, right
    ((6.0, 6.0), 0.0, 30.0),  # camera turned by its mount yaw
])
def test_omni_target_appears_at_its_azimuth(target, heading: float, yaw_deg: float) -> None:
    sim = Simulator(scenario(target={"kind": "human", "waypoints_m": [list(target)]},
                             robots=[{"name": "r", "start_pose": [4.0, 4.0, heading], "sensors": ["omni_ir"],
                                      "omni_ir": {"yaw_deg": yaw_deg}}]))
    bundle = sim.reset()["r"]
    info = sim.camera_infos()["r"]["omni"]
    img = bundle.images["omni"]
    assert img.shape == (info.height, info.width) and img.dtype == np.uint8
    bt = box_of(bundle.truth.boxes["omni"], "target")
    x, y, w, h = bt.box
    got = math.atan2(y + (h - 1) / 2 - info.cy, x + (w - 1) / 2 - info.cx)
    rel = math.atan2(target[1] - 4.0, target[0] - 4.0) - heading  # body bearing, left positive
    expected = math.radians(yaw_deg) - rel  # image +x = camera yaw, image +y = robot's right
    assert abs(math.degrees(math.remainder(got - expected, 2 * math.pi))) < 2.0
    # project_world agrees: the person's torso projects into the box, onto warm pixels
    uv, valid = project_world(np.array([[target[0], target[1], 1.1]]), bundle.truth.robot_pose, info)
    assert valid.all()
    u, v = uv[0]
    assert x <= u <= x + w and y <= v <= y + h
    assert img[int(round(v)), int(round(u))] > 110  # ~31 degC on the 14..44 degC scale, the walls ~60


@pytest.mark.parametrize("bearing", [0.0, 1.0, 2.5, -2.0])
def test_omni_warm_pole_renders_where_project_world_puts_it(bearing: float) -> None:
    """The panorama the ring is remapped from agrees with the OmniCamera model: azimuth and elevation."""
    heading, yaw_deg, dist, top = 0.4, 20.0, 2.0, 1.2
    px, py = 4.0 + dist * math.cos(bearing), 4.0 + dist * math.sin(bearing)
    sim = Simulator(scenario(
        target={"kind": "human", "waypoints_m": [[0.5, 0.5]]},
        obstacles=[{"kind": "cylinder", "name": "pole", "center_m": [px, py], "size_m": [0.05, top],
                    "temperature_c": 55.0}],
        robots=[{"name": "r", "start_pose": [4.0, 4.0, heading], "sensors": ["omni_ir"],
                 "omni_ir": {"yaw_deg": yaw_deg}}]))
    bundle = sim.reset()["r"]
    info = sim.camera_infos()["r"]["omni"]
    cam = camera(sim, "r", "omni")
    grid = cam.renderer.grid
    pano = render_buffers(sim, "r", "omni").OBJ
    pid = obj_id(sim, "pole")
    img = bundle.images["omni"]

    def pano_cell(u: float, v: float) -> tuple[float, float]:
        rho, phi = math.hypot(u - info.cx, v - info.cy), math.atan2(v - info.cy, u - info.cx) % (2 * math.pi)
        return phi / (2 * math.pi) * grid.W - 0.5, (rho - cam.r_in) / (cam.r_out - cam.r_in) * grid.H - 0.5

    for h in (0.3, 0.75, 1.0):
        uv, valid = project_world(np.array([[px, py, h]]), bundle.truth.robot_pose, info)
        assert valid.all()
        col, row = pano_cell(*uv[0])
        cols = np.flatnonzero(pano[int(round(row))] == pid)
        assert cols.size > 0
        assert abs(cols.mean() - col) <= 1.0  # same azimuth
        assert img[int(round(uv[0, 1])), int(round(uv[0, 0]))] > 200  # 55 degC saturates the scale
    # elevation: the rim's front edge projects onto the pole's highest panorama row (rows rise with elevation)
    rot, t = body_to_world(bundle.truth.robot_pose)
    cam_w = rot @ np.asarray(info.mount_m) + t
    d = np.array([px - cam_w[0], py - cam_w[1]])
    front = np.array([px, py]) - 0.05 * d / np.linalg.norm(d)
    uv, _ = project_world(np.array([[front[0], front[1], top]]), bundle.truth.robot_pose, info)
    col, row = pano_cell(*uv[0])
    top_row = int(np.flatnonzero(pano[:, int(round(col))] == pid).max())
    assert abs(top_row - row) <= 1.0


def test_omni_pixels_outside_the_ring_are_black() -> None:
    sim = Simulator(scenario(robots=[{"name": "r", "start_pose": [4.0, 4.0, 0.0], "sensors": ["omni_ir"]}]))
    bundle = sim.reset()["r"]
    spec = camera(sim, "r", "omni").spec
    model = OmniCamera.ring(spec.width, spec.height, spec.xi, spec.elevation_deg)
    r_in, r_out = (float(model.radius_of_elevation(math.radians(e))) for e in spec.elevation_deg)
    img = bundle.images["omni"]
    yy, xx = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    rho = np.hypot(xx - model.cx, yy - model.cy)
    outside = (rho < r_in - 0.5) | (rho > r_out + 0.5)
    inside = (rho > r_in + 3) & (rho < r_out - 3)
    assert np.all(img[outside] == 0)
    assert np.mean(img[inside] > 20) > 0.99  # a room at 21 degC is grey, not black
    assert outside.sum() > 0.3 * img.size


# ------------------------------------------------------------------------------------------------- thermal


def test_thermal_person_brighter_than_wall_and_warm_box_brighter_than_person() -> None:
    sim = Simulator(scenario(
        target={"kind": "human", "waypoints_m": [[5.0, 4.6]]},
        robots=[{"name": "r", "start_pose": [1.0, 4.0, 0.0], "sensors": ["stereo_ir"]}],
        obstacles=[{"kind": "box", "name": "radiator", "center_m": [5.0, 3.0], "size_m": [0.1, 1.0, 0.7],
                    "temperature_c": 55.0}]))
    bundle = sim.reset()["r"]
    lo, hi = actor_ids(sim, "target")
    kernel = np.ones((7, 7), np.uint8)  # away from edges, where the thermal blur mixes neighbours

    def core(mask: np.ndarray) -> np.ndarray:
        return cv2.erode(mask.astype(np.uint8), kernel) > 0

    for name in ("ir_left", "ir_right"):
        img = bundle.images[name]
        assert img.ndim == 2 and img.dtype == np.uint8
        buf = render_buffers(sim, "r", name)
        person = core(ids_in(buf.OBJ, lo, hi))
        obj = buf.OBJ
        warm = core(obj == obj_id(sim, "radiator"))
        wall = core(buf.OBJ == X_WALL)
        assert person.sum() > 1000 and warm.sum() > 1000 and wall.sum() > 1000
        p, b, w = (float(np.median(img[m])) for m in (person, warm, wall))
        assert p > w + 40
        assert b > p + 40
    assert box_of(bundle.truth.boxes["ir_left"], "target").visible_fraction == 1.0


def test_omni_thermal_person_brighter_than_surroundings() -> None:
    sim = Simulator(scenario(target={"kind": "human", "waypoints_m": [[6.0, 4.0]]},
                             robots=[{"name": "r", "start_pose": [4.0, 4.0, 0.0], "sensors": ["omni_ir"]}]))
    bundle = sim.reset()["r"]
    img = bundle.images["omni"]
    x, y, w, h = (int(v) for v in box_of(bundle.truth.boxes["omni"], "target").box)
    inside = img[y:y + h, x:x + w]
    ring = img[img > 0]
    assert np.percentile(inside, 90) > np.median(ring) + 50


def test_render_false_gives_no_images_but_the_same_motion() -> None:
    sc = scenario()
    fast, full = Simulator(sc, render=False), Simulator(sc)
    a, b = fast.reset()["r"], full.reset()["r"]
    for _ in range(3):
        a, b = fast.step({"r": (0.2, 0.0, 0.1)})["r"], full.step({"r": (0.2, 0.0, 0.1)})["r"]
    assert a.images == {} and a.depth is None and a.truth.boxes == {}
    assert b.images and b.depth is not None
    assert a.odometry == b.odometry and a.truth.robot_pose == b.truth.robot_pose and a.imu == b.imu


def test_run_stream_feeds_the_controller_back() -> None:
    sc = scenario(duration=1.0, dt=0.1)
    seen_ticks = []

    def controller(bundles):
        seen_ticks.append(bundles["r"].tick)
        return {"r": (0.3, 0.0, 0.0)}

    stream = list(run_stream(sc, controller, max_ticks=4, render=False))
    assert [s["r"].tick for s in stream] == [0, 1, 2, 3]
    assert seen_ticks == [0, 1, 2]
    assert stream[-1]["r"].truth.robot_pose[0] > stream[0]["r"].truth.robot_pose[0]
    assert len(list(run_stream(sc, render=False))) == sc.n_ticks == 10


def test_simulator_refuses_unknown_robot_and_second_reset() -> None:
    sim = Simulator(scenario(), render=False)
    sim.reset()
    with pytest.raises(KeyError):
        sim.step({"nobody": (0.0, 0.0, 0.0)})
    with pytest.raises(RuntimeError):
        sim.reset()


# --------------------------------------------------------------------------------------------- determinism


def _run(sc: Scenario, ticks: int = 5) -> list[dict]:
    sim = Simulator(sc)
    out = [sim.reset()]
    for k in range(ticks):
        out.append(sim.step({"r": (0.2, 0.05 * k, 0.3)}))
    return out


def _same(a: list[dict], b: list[dict]) -> None:
    for ta, tb in zip(a, b, strict=True):
        assert ta.keys() == tb.keys()
        for name in ta:
            x, y = ta[name], tb[name]
            assert x.images.keys() == y.images.keys()
            for cam in x.images:
                np.testing.assert_array_equal(x.images[cam], y.images[cam])
            if x.depth is None:
                assert y.depth is None
            else:
                np.testing.assert_array_equal(x.depth, y.depth)  # NaN-aware: NaNs in the same places
            assert x.odometry == y.odometry
            assert x.imu == y.imu
            assert x.marker == y.marker
            assert x.truth == y.truth
            assert x.meta() == y.meta()


def test_same_scenario_gives_identical_streams() -> None:
    sc = scenario(target={"kind": "human", "waypoints_m": [[5.0, 4.0], [5.0, 6.0]], "speed_mps": 0.5},
                  robots=[{"name": "r", "start_pose": [1.0, 4.0, 0.0], "sensors": ["stereo", "omni_ir"]}])
    a, b = _run(sc), _run(sc)
    _same(a, b)
    assert np.isnan(a[-1]["r"].depth).any()  # the NaN-aware comparison had NaNs to compare


def test_different_seed_gives_different_images() -> None:
    a = _run(scenario(seed=1), 1)
    b = _run(scenario(seed=2), 1)
    for ta, tb in zip(a, b, strict=True):
        for cam in ta["r"].images:
            assert not np.array_equal(ta["r"].images[cam], tb["r"].images[cam])
    assert a[-1]["r"].truth.robot_pose != b[-1]["r"].truth.robot_pose  # wheel slip draws differ too


# ---------------------------------------------------------------------------------------------- collisions


def _clearance(x: float, y: float, ob: dict[str, Any]) -> float:
    cx, cy = ob["center_m"]
    if ob["kind"] == "cylinder":
        return math.hypot(x - cx, y - cy) - ob["size_m"][0]
    qx = max(abs(x - cx) - ob["size_m"][0] / 2, 0.0)
    qy = max(abs(y - cy) - ob["size_m"][1] / 2, 0.0)
    return math.hypot(qx, qy)


def test_collisions_with_wall_obstacle_target_and_robot() -> None:
    crate = {"kind": "box", "name": "crate", "center_m": [4.0, 2.0], "size_m": [0.6, 0.6, 1.0]}
    bin_ = {"kind": "cylinder", "name": "bin", "center_m": [4.0, 6.0], "size_m": [0.3, 1.0]}
    robots = [{"name": "w", "start_pose": [7.0, 7.0, 0.0]}, {"name": "o", "start_pose": [2.5, 2.0, 0.0]},
              {"name": "c", "start_pose": [2.5, 6.0, 0.0]}, {"name": "t", "start_pose": [2.5, 4.0, 0.0]},
              {"name": "p", "start_pose": [6.0, 0.8, 0.0]}, {"name": "q", "start_pose": [7.5, 0.8, math.pi]}]
    sc = scenario(target={"kind": "human", "waypoints_m": [[4.0, 4.0]]}, robots=robots, obstacles=[crate, bin_])
    sim = Simulator(sc, render=False)
    sim.reset()
    seen: dict[str, set[str]] = {r["name"]: set() for r in robots}
    rad = 0.19
    for _ in range(40):
        bundles = sim.step({r["name"]: (0.5, 0.0, 0.0) for r in robots})
        for name, b in bundles.items():
            seen[name] |= set(b.truth.collisions)
            assert b.truth.collision == bool(b.truth.collisions)
            x, y, _ = b.truth.robot_pose
            assert rad <= x <= 8.0 - rad and rad <= y <= 8.0 - rad
            assert _clearance(x, y, crate) >= rad
            assert _clearance(x, y, bin_) >= rad
            assert math.hypot(x - 4.0, y - 4.0) >= rad + 0.25
        px, py = bundles["p"].truth.robot_pose[:2]
        qx, qy = bundles["q"].truth.robot_pose[:2]
        assert math.hypot(px - qx, py - qy) >= 2 * rad
    assert seen["w"] == {"wall"}
    assert seen["o"] == {"obstacle:crate"}
    assert seen["c"] == {"obstacle:bin"}
    assert seen["t"] == {"target"}
    assert "robot:q" in seen["p"] and "robot:p" in seen["q"]
    # and each got close before it stopped
    final = sim.step({r["name"]: (0.0, 0.0, 0.0) for r in robots})
    assert final["w"].truth.robot_pose[0] > 8.0 - rad - 0.1
    assert final["o"].truth.robot_pose[0] > 3.7 - rad - 0.1
    assert final["t"].truth.robot_pose[0] > 4.0 - 0.44 - 0.1


def test_no_collision_in_open_space() -> None:
    sim = Simulator(scenario(), render=False)
    sim.reset()
    for _ in range(10):
        b = sim.step({"r": (0.3, 0.0, 0.0)})["r"]
        assert b.truth.collisions == ()
        assert not b.truth.collision


# ------------------------------------------------------------------------------------------ scripted actors


def test_target_moves_speed_times_dt_per_tick_pauses_and_loops() -> None:
    speed, dt, pause = 0.5, 0.1, 1.0
    pts = [(2.0, 2.0), (5.0, 2.0), (5.0, 6.0)]  # legs of 3, 4 and 5 m back to the start
    sim = Simulator(scenario(dt=dt, duration=60.0, target={
        "kind": "human", "speed_mps": speed, "pause_s": pause, "loop": True, "waypoints_m": [list(p) for p in pts]},
        robots=[{"name": "r", "start_pose": [7.0, 7.0, 0.0]}]), render=False)
    track = [sim.reset()["r"].truth.actors["target"]]
    leg_s = [3.0 / speed, 4.0 / speed, 5.0 / speed]
    cycle = sum(leg_s) + 3 * pause
    n = int(round((cycle + 4.0) / dt))
    for _ in range(n):
        track.append(sim.step()["r"].truth.actors["target"])
    xy = np.array([(a.x, a.y) for a in track])
    step = np.hypot(*np.diff(xy, axis=0).T)
    t = np.arange(len(track)) * dt
    assert (track[0].x, track[0].y) == pts[0]
    # first leg: speed * dt per tick, heading +x, reported speed
    k = int(leg_s[0] / dt)
    np.testing.assert_allclose(step[: k - 1], speed * dt, atol=1e-9)
    assert all(a.heading == pytest.approx(0.0) and a.speed == speed for a in track[1:k])
    # the pause at the second waypoint
    i0, i1 = int(math.ceil(leg_s[0] / dt - 1e-6)), int(math.floor((leg_s[0] + pause) / dt - 0.5))
    np.testing.assert_allclose(xy[i0:i1 + 1], np.tile(pts[1], (i1 - i0 + 1, 1)), atol=1e-9)
    assert all(a.speed == 0.0 for a in track[i0:i1 + 1])
    # second leg heads +y
    j = int(round((leg_s[0] + pause + 2.0) / dt))
    assert track[j].heading == pytest.approx(math.pi / 2)
    assert (track[j].x, track[j].y) == pytest.approx((5.0, 2.0 + speed * 2.0))
    # the closing leg heads back to the start, then the path loops
    assert track[int(round((cycle - pause - 1.0) / dt))].heading == pytest.approx(math.atan2(-4.0, -3.0))
    m = int(round((cycle + 2.0) / dt))
    assert t[m] == pytest.approx(cycle + 2.0)
    assert (track[m].x, track[m].y) == pytest.approx((2.0 + speed * 2.0, 2.0))
    assert step.max() <= speed * dt + 1e-9  # never faster than its speed


def test_target_waits_for_start_delay_and_stops_at_end_without_loop() -> None:
    sim = Simulator(scenario(dt=0.1, target={"kind": "robot", "speed_mps": 1.0, "start_delay_s": 1.0, "loop": False,
                                             "waypoints_m": [[2.0, 2.0], [4.0, 2.0]]},
                             robots=[{"name": "r", "start_pose": [7.0, 7.0, 0.0]}]), render=False)
    xs = [sim.reset()["r"].truth.actors["target"].x]
    xs += [sim.step()["r"].truth.actors["target"].x for _ in range(40)]
    assert xs[:11] == [2.0] * 11
    assert xs[15] == pytest.approx(2.5)
    assert xs[-1] == 4.0 and xs[-10] == 4.0


def test_two_waypoint_loop_goes_there_and_back() -> None:
    sim = Simulator(scenario(dt=0.1, target={"kind": "human", "speed_mps": 1.0, "loop": True,
                                             "waypoints_m": [[2.0, 2.0], [4.0, 2.0]]},
                             robots=[{"name": "r", "start_pose": [7.0, 7.0, 0.0]}]), render=False)
    track = [sim.reset()["r"].truth.actors["target"]]
    track += [sim.step()["r"].truth.actors["target"] for _ in range(50)]
    assert track[10].x == pytest.approx(3.0) and track[10].heading == pytest.approx(0.0)
    assert track[20].x == pytest.approx(4.0)
    assert track[30].x == pytest.approx(3.0) and track[30].heading == pytest.approx(math.pi)
    assert track[40].x == pytest.approx(2.0)
    assert track[45].x == pytest.approx(2.5) and track[45].heading == pytest.approx(0.0)
    assert all(a.speed == 1.0 for a in track[1:50] if abs(a.x - 3.0) < 0.9)


def test_bystander_in_truth_actors() -> None:
    sim = Simulator(scenario(target={"kind": "human", "waypoints_m": [[6.0, 4.0]]},
                             bystanders=[{"kind": "human", "name": "passer_by", "speed_mps": 0.6,
                                          "waypoints_m": [[4.0, 1.0], [4.0, 7.0]]},
                                         {"kind": "robot", "waypoints_m": [[2.0, 7.0]]}]))
    b = sim.reset()["r"]
    assert set(b.truth.actors) == {"target", "passer_by", "bystander1"}
    pb = b.truth.actors["passer_by"]
    assert (pb.kind, pb.x, pb.y) == ("human", 4.0, 1.0)
    assert b.truth.actors["bystander1"].kind == "robot"
    for _ in range(10):
        b = sim.step()["r"]
    assert b.truth.actors["passer_by"].y == pytest.approx(1.0 + 0.6 * 1.0)
    assert b.truth.actors["passer_by"].heading == pytest.approx(math.pi / 2)
    # walking across the view, it gets its own truth box
    assert box_of(b.truth.boxes["left"], "passer_by").kind == "human"


# --------------------------------------------------------------------------------------- odometry, markers


COMMANDS = [(0.3, 0.0, 0.0), (0.2, 0.1, 0.4), (0.0, -0.2, -0.6), (0.25, 0.05, 0.2), (0.1, 0.0, 2.5)]


def _drive(noise: dict[str, float], ticks: int = 75, dt: float = 0.1) -> list:
    sim = Simulator(scenario(size=(12.0, 12.0), dt=dt, duration=30.0,
                             robots=[{"name": "r", "start_pose": [6.0, 6.0, 0.3], "noise": noise}]), render=False)
    out = [sim.reset()["r"]]
    for k in range(ticks):
        out.append(sim.step({"r": COMMANDS[(k // 15) % len(COMMANDS)]})["r"])
    return out


def test_odometry_matches_truth_without_noise() -> None:
    run = _drive(QUIET_NOISE)
    assert any(b.truth.robot_pose[2] < 0 for b in run[60:])  # the final spin wraps the heading past pi
    for b in run:
        o = b.odometry
        x, y, th = b.truth.robot_pose
        assert b.truth.collisions == ()
        assert abs(o.x - x) < 1e-9 and abs(o.y - y) < 1e-9
        assert abs(math.remainder(o.theta - th, 2 * math.pi)) < 1e-9
        assert b.imu.gyro_z == pytest.approx(o.wz, abs=1e-9)
        if b.marker is not None:
            assert (b.marker.x, b.marker.y) == pytest.approx((x, y), abs=1e-12)


def test_odometry_drifts_with_wheel_slip() -> None:
    run = _drive({**QUIET_NOISE, "wheel_slip": 0.05})
    errs = [math.hypot(b.odometry.x - b.truth.robot_pose[0], b.odometry.y - b.truth.robot_pose[1]) for b in run]
    assert errs[0] == 0.0
    assert errs[-1] > 1e-3
    assert max(errs[-10:]) > max(errs[:10])  # dead reckoning error grows


@pytest.mark.parametrize("dt", [0.1, 0.05, 1.0 / 30.0, 0.0666667])
def test_marker_fixes_at_10_hz(dt: float) -> None:
    ticks = int(round(3.0 / dt))
    run = _drive(QUIET_NOISE, ticks=ticks, dt=dt)
    times = [b.t for b in run if b.marker is not None]
    assert times[0] == 0.0
    assert len(times) == pytest.approx(1 + 10 * run[-1].t, abs=1.0)
    gaps = np.diff(times)
    assert gaps.max() < 0.1 + dt - 1e-9
    assert np.mean(gaps) == pytest.approx(0.1, rel=0.05)
    periods = [math.floor(t * 10 + 1e-6) for t in times]
    assert periods == sorted(set(periods))  # one fix per 0.1 s period


# -------------------------------------------------------------------------------------------- self and others


def test_robots_do_not_see_themselves_but_see_each_other() -> None:
    # robot a's stereo head sits behind its own body, so without self-culling its body would fill the view
    sc = scenario(target={"kind": "robot", "waypoints_m": [[1.0, 1.0]]},
                  robots=[{"name": "a", "start_pose": [2.0, 4.0, 0.0], "stereo": {"mount_m": [-0.6, 0.0, 0.3]}},
                          {"name": "b", "start_pose": [5.0, 4.0, math.pi], "sensors": ["stereo", "omni_ir"]}])
    sim = Simulator(sc)
    bundles = sim.reset()
    a_lo, a_hi = actor_ids(sim, "a")
    unculled = render_buffers(sim, "a", "left", include_own=True).OBJ
    assert np.count_nonzero((unculled >= a_lo) & (unculled < a_hi)) > 1000  # the test can see a failure
    for robot, other in (("a", "b"), ("b", "a")):
        lo, hi = actor_ids(sim, robot)
        b = bundles[robot]
        assert robot not in b.truth.actors and other in b.truth.actors
        assert b.truth.actors[other].kind == "robot"
        for cam, boxes in b.truth.boxes.items():
            assert robot not in {bt.actor for bt in boxes}, cam
        for cam in b.images:
            if cam == "omni":
                continue
            obj = render_buffers(sim, robot, cam).OBJ
            assert not np.any((obj >= lo) & (obj < hi))
        seen = box_of(b.truth.boxes["left"], other)
        assert seen.kind == "robot" and seen.visible_fraction == 1.0
        olo, ohi = actor_ids(sim, other)
        assert seen.box == bbox(ids_in(render_buffers(sim, robot, "left").OBJ, olo, ohi))
    assert box_of(bundles["b"].truth.boxes["omni"], "a").kind == "robot"


def test_floor_and_ceiling_ids() -> None:
    sim = Simulator(scenario())
    sim.reset()
    obj = render_buffers(sim, "r", "left").OBJ
    assert np.all(obj[-1] == FLOOR)
    assert np.all(obj[0] == CEILING) or np.all(obj[0] >= WALL0)


def test_robot_can_back_away_from_a_person_who_walked_into_it() -> None:
    """Contacts block moves that push deeper, never moves that increase the clearance."""
    from sim_fixtures.builder import build_scenario, human, tracker

    sc = build_scenario(target=human([(3.0, 3.0), (1.2, 3.0)], speed=1.0, loop=False),
                        robots=[tracker((1.0, 3.0, 0.0), commands=[[0.0, 0.0, 0.0, 0.0], [2.2, -0.3, 0.0, 0.0]])],
                        duration_s=4.0, dt_s=0.1)
    sim = Simulator(sc, render=False)
    sim.reset()
    hit_ticks, xs = [], []
    while not sim.done:
        b = sim.step()["tracker"]
        hit_ticks.append("target" in b.truth.collisions)
        xs.append(b.truth.robot_pose[0])
    assert any(hit_ticks), "the person walks into the standing robot"
    assert xs[-1] < xs[0] - 0.2, "the robot backs away once commanded, although it starts in contact"
    assert not hit_ticks[-1]
