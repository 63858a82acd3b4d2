"""Free space from real simulator depth: walls, boxes, cylinders, floor, overhead, the excluded target, gaps,
dropouts. Each scenario is rendered once (module fixtures) and read by several tests.

The robot stands at (1, y0, 0) looking along +x, so body x is world x - 1 and body y is world y - y0.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from perception.frames import CameraInfo, FrameBundle
from perception.obstacles import FreeSpace, ObstacleConfig, free_space_from_depth
from sim_fixtures.builder import box, build_scenario, cylinder, human, tracker
from sim_fixtures.simulator import Simulator

CFG = ObstacleConfig()
QUIET = {"lighting": {"variation": 0.0}}


def render(obstacles=(), size=(8.0, 6.0), target_xy=(0.4, 0.4), pose=(1.0, 3.0, 0.0), **world
           ) -> tuple[FrameBundle, CameraInfo]:
    sc = build_scenario(target=human([target_xy]), robots=[tracker(pose)], obstacles=list(obstacles), size_m=size,
                        world={**QUIET, **world})
    sim = Simulator(sc)
    return sim.reset()["tracker"], sim.camera_infos()["tracker"]["left"]


def deg(fs: FreeSpace) -> np.ndarray:
    return np.degrees(fs.bearings_rad)


def ray_to_room(bearings: np.ndarray, origin: tuple[float, float], size: tuple[float, float]) -> np.ndarray:
    """Distance from ``origin`` along each world bearing to the walls of [0, sx] x [0, sy]."""
    c, s = np.cos(bearings), np.sin(bearings)
    with np.errstate(divide="ignore"):
        tx = np.where(c > 0, (size[0] - origin[0]) / c, np.where(c < 0, -origin[0] / c, np.inf))
        ty = np.where(s > 0, (size[1] - origin[1]) / s, np.where(s < 0, -origin[1] / s, np.inf))
    return np.minimum(tx, ty)


# ------------------------------------------------------------------------------------------------ empty room
ROOM = (4.5, 4.0)


@pytest.fixture(scope="module")
def room():
    return render(size=ROOM, pose=(1.0, 2.0, 0.0), target_xy=(0.4, 3.6))  # target behind, out of view


def test_empty_room_sees_only_the_walls(room):
    bundle, info = room
    fs = free_space_from_depth(bundle.depth, info, CFG)
    assert fs.ranges_m.shape == fs.bearings_rad.shape == fs.unknown.shape == (CFG.sectors,)
    assert np.all(np.diff(fs.bearings_rad) > 0) and fs.fov_rad == pytest.approx((-math.pi / 4, math.pi / 4))
    assert not fs.unknown.any()
    # the nearest wall point of each sector, from the robot centre: floor and ceiling (2.6 m, in view from
    # about 2.9 m) must not come nearer; noise at 3.5 m is ~9 cm and the 8th-nearest sample sits low
    fine = fs.bearings_rad[:, None] + np.linspace(-fs.half_width_rad, fs.half_width_rad, 41)[None, :]
    expected = ray_to_room(fine, (1.0, 2.0), ROOM).min(axis=1)
    assert np.all(fs.ranges_m > expected - 0.30), (fs.ranges_m, expected)
    inner = slice(2, -2)  # edge sectors: part of their span is outside the camera's view from its offset mount
    assert np.all(fs.ranges_m[inner] < expected[inner] + 0.10), (fs.ranges_m, expected)
    assert fs.nearest(-0.1, 0.1) == pytest.approx(3.5, abs=0.3)


def test_ceiling_is_an_obstacle_only_below_max_height(room):
    bundle, info = room
    high = free_space_from_depth(bundle.depth, info, replace(CFG, max_height_m=3.0))
    centre = np.abs(deg(high)) < 10
    assert np.all(high.ranges_m[centre] < 3.1)  # the 2.6 m ceiling, in view from 2.9 m, in front of the 3.5 m wall


def test_beyond_max_range_is_free(room):
    bundle, info = room
    fs = free_space_from_depth(bundle.depth, info, replace(CFG, max_range_m=2.5))
    assert np.all(np.isinf(fs.ranges_m[np.abs(deg(fs)) < 30]))  # walls at >= 2.6 m
    assert fs.clear_ahead(0.38, 2.4) and not fs.unknown.any()


# ------------------------------------------------------------------------------------- box straight ahead
@pytest.fixture(scope="module")
def box_ahead():  # front face at world x 2.2: 1.2 m from the robot centre, 0.6 m wide
    return render([box((2.4, 3.0), (0.4, 0.6, 0.8))])


def test_box_ahead_range_and_extent(box_ahead):
    bundle, info = box_ahead
    fs = free_space_from_depth(bundle.depth, info, CFG)
    b = deg(fs)
    centre = np.abs(b) < 4
    assert np.all(np.abs(fs.ranges_m[centre] - 1.2) < 0.05), fs.ranges_m[centre]
    covered = np.abs(b) < 12  # the face spans +-14 degrees
    expected = 1.2 / np.cos(np.maximum(np.abs(fs.bearings_rad[covered]) - fs.half_width_rad, 0.0))
    assert np.all(np.abs(fs.ranges_m[covered] - expected) < 0.05)
    assert np.all(np.isinf(fs.ranges_m[np.abs(b) > 17]))  # side walls beyond 4 m, far wall at 7 m
    assert fs.nearest(-0.05, 0.05) == pytest.approx(1.2, abs=0.05)
    assert fs.nearest(0.4, 0.8) == math.inf
    assert fs.points_body.shape[1] == 2 and len(fs.points_body) > 100
    assert np.count_nonzero(np.abs(fs.points_body[:, 1]) > 0.45) < CFG.min_points  # all on the box but strays


def test_box_ahead_blocks_the_corridor(box_ahead):
    bundle, info = box_ahead
    fs = free_space_from_depth(bundle.depth, info, CFG)
    assert fs.clear_ahead(0.38, 1.1) and not fs.clear_ahead(0.38, 1.3)
    heading = fs.best_heading(0.0, 2.0)
    assert heading is not None and 0.3 < abs(heading) < 0.6  # just past the box's edge (14 deg) plus the width
    assert fs.best_heading(0.2, 1.0) == pytest.approx(0.2)  # short of the box: the preferred bearing itself


def test_target_box_is_not_excluded_by_accident(box_ahead):
    bundle, info = box_ahead
    fs = free_space_from_depth(bundle.depth, info, CFG, exclude=[(600.0, 0.0, 40.0, 40.0)])  # elsewhere
    assert fs.nearest(-0.05, 0.05) == pytest.approx(1.2, abs=0.05)


def test_stray_points_are_rejected_but_a_cluster_counts(box_ahead):
    bundle, info = box_ahead
    rows, cols = np.arange(2, 480, 4), np.arange(2, 640, 4)  # the pixels the default stride samples
    c0 = int(np.searchsorted(cols, info.cx - info.fx * math.tan(math.radians(30))))  # 30 deg to the left
    r0 = int(np.searchsorted(rows, info.cy))  # the horizon: 0.40 m high
    depth = bundle.depth.copy()
    depth[rows[r0:r0 + CFG.min_points - 1], cols[c0]] = 0.9  # one short of min_points
    fs = free_space_from_depth(depth, info, CFG)
    assert np.all(np.isinf(fs.ranges_m[deg(fs) > 20]))
    depth[rows[r0:r0 + 4, None], cols[c0:c0 + 4]] = 0.9
    fs = free_space_from_depth(depth, info, CFG)
    k = int(np.argmin(fs.ranges_m))
    assert 26 < deg(fs)[k] < 34 and fs.ranges_m[k] == pytest.approx(0.9 / math.cos(math.radians(30)), abs=0.08)


# --------------------------------------------------------------------------------- cylinder to the left
def test_cylinder_left_shows_in_left_sectors_only():
    bundle, info = render([cylinder((2.5, 4.0), 0.2, 1.0)])  # body (1.5, 1.0): 33.7 deg left, 1.60 m to surface
    fs = free_space_from_depth(bundle.depth, info, CFG)
    b = deg(fs)
    hit = np.isfinite(fs.ranges_m)
    assert hit.any() and np.all(b[hit] > 20) and np.all(b[hit] < 45)
    k = int(np.argmin(fs.ranges_m))
    assert abs(b[k] - 33.7) < 4 and fs.ranges_m[k] == pytest.approx(math.hypot(1.5, 1.0) - 0.2, abs=0.05)
    assert fs.clear_ahead(0.38, 3.5)


# ----------------------------------------------------------------------------- low object, tall object
def test_low_object_is_floor_and_a_bit_higher_is_not():
    bundle, info = render([box((2.4, 3.0), (0.4, 0.6, 0.04)), box((2.4, 2.2), (0.3, 0.3, 0.15))])
    fs = free_space_from_depth(bundle.depth, info, CFG)
    b = deg(fs)
    assert np.all(np.isinf(fs.ranges_m[np.abs(b) < 10]))  # the 4 cm slab ahead: under the floor margin
    assert fs.clear_ahead(0.38, 3.0)
    # the 15 cm box at body (1.25, -0.8): 32.6 deg right, nearest face ~1.37 m
    k = int(np.argmin(fs.ranges_m))
    assert -40 < b[k] < -25 and 1.2 < fs.ranges_m[k] < 1.45
    assert np.all(np.isinf(fs.ranges_m[b > -20]))


def test_overhead_is_ignored_and_tall_objects_count():
    # a 1.4 m ceiling stands in for an overhang (only floor-standing extrusions exist): in view from ~1.3 m,
    # above max_height_m, so it must be ignored; a floor-to-ceiling box still counts at its base
    bundle, info = render([box((3.2, 2.2), (0.4, 0.4, 1.4))], wall_height_m=1.4)
    fs = free_space_from_depth(bundle.depth, info, CFG)
    b = deg(fs)
    assert np.all(np.isinf(fs.ranges_m[np.abs(b) < 12]))
    k = int(np.argmin(fs.ranges_m))  # box: body (2.2, -0.8), near corner (2.0, -0.6): ~2.09 m at -16.7 deg
    assert -26 < b[k] < -10 and fs.ranges_m[k] == pytest.approx(2.09, abs=0.08)
    low_ceiling = free_space_from_depth(bundle.depth, info, replace(CFG, max_height_m=2.0))
    assert np.all(low_ceiling.ranges_m[np.abs(b) < 12] < 1.6)


# -------------------------------------------------------------------------------------- excluded target
def test_excluded_target_is_not_an_obstacle():
    bundle, info = render([cylinder((2.5, 4.0), 0.2, 1.0)], target_xy=(3.0, 3.0))  # human 2 m ahead
    target = next(t for t in bundle.truth.boxes["left"] if t.actor == "target")
    assert target.box is not None
    seen = free_space_from_depth(bundle.depth, info, CFG)
    assert seen.nearest(-0.05, 0.05) == pytest.approx(1.8, abs=0.12)  # body radius ~0.2 m
    fs = free_space_from_depth(bundle.depth, info, CFG, exclude=[target.box])
    b = deg(fs)
    assert np.all(np.isinf(fs.ranges_m[np.abs(b) < 15]))
    assert not fs.unknown.any()  # the floor in front of the target is still seen
    assert fs.nearest(0.4, 0.8) == pytest.approx(seen.nearest(0.4, 0.8))  # the cylinder is untouched
    assert fs.clear_ahead(0.38, 3.0) and not seen.clear_ahead(0.38, 3.0)


# ------------------------------------------------------------------------------------ gap between boxes
@pytest.fixture(scope="module")
def gap():  # fronts at body x 1.3, inner edges at y = +-0.4, outer at +-0.8: a 0.8 m gap
    return render([box((2.5, 3.6), (0.4, 0.4, 0.8)), box((2.5, 2.4), (0.4, 0.4, 0.8))])


@pytest.mark.parametrize("with_points", [True, False], ids=["points", "sectors"])
def test_gap_corridor_and_heading(gap, with_points):
    bundle, info = gap
    fs = free_space_from_depth(bundle.depth, info, CFG)
    if not with_points:
        fs = replace(fs, points_body=None)  # the conservative sector-only test
    assert fs.clear_ahead(0.38, 3.5)
    assert not fs.clear_ahead(1.0, 3.5) and fs.clear_ahead(1.0, 1.2)
    toward_right_box = math.atan2(-0.6, 1.5)
    heading = fs.best_heading(toward_right_box, 2.5)
    assert heading is not None and abs(heading) < math.radians(8)  # into the gap, not around the box
    assert fs.best_heading(toward_right_box, 1.0) == pytest.approx(toward_right_box)
    assert fs.best_heading(0.0, 2.5) == 0.0


# ------------------------------------------------------------------------------------------- no depth
def test_no_depth_is_unknown_not_free(box_ahead):
    bundle, info = box_ahead
    fs = free_space_from_depth(np.full_like(bundle.depth, np.nan), info, CFG)
    assert fs.unknown.all() and np.all(fs.ranges_m == 0.0)
    assert not fs.clear_ahead(0.38, 0.5) and fs.best_heading(0.0, 0.5) is None
    assert fs.nearest(-0.1, 0.1) == 0.0 and len(fs.points_body) == 0
    assert fs.blind_m == pytest.approx(0.05 + 0.40 / math.tan(math.atan(240 / 320)), abs=0.01)  # floor from 0.58 m
    half = bundle.depth.copy()
    half[:, : info.width // 2] = np.nan  # left half of the image blinded: the left sectors
    fs = free_space_from_depth(half, info, CFG)
    assert fs.unknown[deg(fs) > 3].all() and not fs.unknown[deg(fs) < -3].any()
    assert fs.nearest(0.1, 0.2) == 0.0 and fs.nearest(-0.2, -0.1) == pytest.approx(1.2, abs=0.05)
    assert not fs.clear_ahead(0.38, 0.4)  # strict: the straight corridor touches the unknown half near the robot
    # a heading picks only corridors that stay out of the unknown half beyond where the camera sees the floor
    assert fs.best_heading(-0.6, 2.0) == pytest.approx(-0.6) and fs.best_heading(0.0, 2.0) < -0.2
    edge = bundle.depth.copy()
    edge[:, :40] = np.nan  # only the leftmost sector blinded: it still meets the corridor next to the robot
    fs = free_space_from_depth(edge, info, CFG)
    assert fs.unknown[-1] and not fs.unknown[:-1].any() and not fs.clear_ahead(0.38, 1.1)
    assert replace(fs, unknown=None).clear_ahead(0.38, 1.1)  # it is the flag that closes it


def test_config_and_frame_are_checked(box_ahead):
    """Bad settings and a depth image of another size are refused (the cost per frame, against full-frame work
    measured in the same run, is in ``python -m bench.bench_depth``)."""
    for bad in ({"floor_margin_m": 1.2}, {"floor_margin_m": -0.01}, {"stride": 0}, {"sectors": 0},
                {"min_points": 0}, {"max_range_m": 0.0}, {"robot_radius_m": -0.1}):
        with pytest.raises(ValueError):
            ObstacleConfig(**bad)
    bundle, info = box_ahead
    with pytest.raises(ValueError, match=r"depth is \(100, 640\), camera 'left' is 480x640"):
        free_space_from_depth(bundle.depth[:100], info, CFG)
    with pytest.raises(ValueError, match="pinhole"):
        free_space_from_depth(bundle.depth, replace(info, model="omni"), CFG)
    coarse = free_space_from_depth(bundle.depth, info, replace(CFG, stride=8))  # a coarser stride, same box
    centre = np.abs(deg(coarse)) < 4
    assert np.all(np.abs(coarse.ranges_m[centre] - 1.2) < 0.05) and not coarse.unknown.any()


def test_the_memory_keeps_what_stays_put_not_a_body_walking_past() -> None:
    """A box seen from the robot at rest for 1 s counts; a body 0.5 m wide crossing at 1 m/s covers each cell for
    half a second, under the memory's 0.8 s, and none of its cells counts, however long they stay in the horizon."""
    from perception.obstacles import ObstacleMemory

    memory = ObstacleMemory()
    assert memory.persist_s == 0.8
    box = np.array([[1.0, y] for y in np.linspace(-0.1, 0.1, 5)])
    for k in range(16):
        t = k / 15
        memory.add(t, box, (0.0, 0.0, 0.0))
        body = np.array([[0.4, y] for y in np.linspace(-0.25, 0.25, 11)]) + [0.0, -0.8 + t]  # crossing, 0.4 m ahead
        memory.add(t, body, (0.0, 0.0, 0.0))
    kept = memory.points_body((0.0, 0.0, 0.0))
    assert len(kept) and np.all(np.abs(kept[:, 0] - 1.0) < 0.06), "only the box"
    assert ObstacleMemory(persist_s=0.0).persist_s == 0.0
