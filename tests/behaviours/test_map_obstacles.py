"""MapObstacles (free space by bearing from the depth image, the target's own pixels removed, the obstacle
memory fed) and UpdateMap (the occupancy grid from that free space and any laser scan; the target's last known
position in the objects layer), on depth maps drawn from geometry: a wall 2 m ahead over the left half of
the view, open space (a far wall at 8 m, beyond the 4 m obstacle range) over the right half."""

from __future__ import annotations

import math

import numpy as np
import pytest
from py_trees.common import Status

from behaviours.context import (
    BODIES,
    FRAME,
    FREE_SPACE,
    MAP_GRID,
    MAP_OBJECTS,
    OBSTACLE_MEMORY,
    ROBOT_POSE,
    TARGET_BOX,
    TARGET_DEPTH,
    TARGET_LAST_KNOWN,
)
from behaviours.perceive import MapObstacles, UpdateMap
from perception.frames import LaserInfo, LaserScan
from perception.mapping.grid import FREE, OCCUPIED, UNKNOWN
from perception.mapping.objects import TARGET_LAST_KNOWN as LAST_KNOWN_KEY
from perception.projection import box_depth
from tests.behaviours.conftest import Board, tick
from tests.behaviours.scenes import H, bundle, flat_depth

WALL_X = 2.02  # body frame: the camera (0.05 m ahead of the centre) sees the wall at z-depth 1.97
TARGET_BOX_PX = (420.0, 140.0, 60.0, 200.0)  # a person 1 m away on the right, 20 degrees off the axis
CRATE_PX = (430.0, 300.0, 40.0, 40.0)  # a low crate half a metre away, in front of the person's legs


def _depth(person: bool = False, crate: bool = False) -> np.ndarray:
    patches = [((0, 0, 320, H), WALL_X - 0.05)]
    if person:
        patches.append((TARGET_BOX_PX, 1.0))
    if crate:
        patches.append((CRATE_PX, 0.5))
    return flat_depth(8.0, tuple(patches))


def _sectors(free, lo_deg: float, hi_deg: float) -> np.ndarray:
    b = np.degrees(free.bearings_rad)
    return free.ranges_m[(b > lo_deg) & (b < hi_deg)]


def _obstacles(make_ctx, settings=None, pose=(0.0, 0.0, 0.0)):
    """A cell counts from its first sighting here (memory_persist_s 0): each test shows the memory one view."""
    settings = dict(settings or {})
    settings["avoid"] = {"memory_persist_s": 0.0, **settings.get("avoid", {})}
    ctx = make_ctx(settings, pose=pose)
    node, bb = MapObstacles("MapObstacles", ctx), Board(ctx)
    bb[ROBOT_POSE] = np.array(pose, float)
    return ctx, node, bb


# -- MapObstacles ----------------------------------------------------------------------------------------------
def test_free_space_from_a_depth_image_with_a_wall(make_ctx) -> None:
    ctx, node, bb = _obstacles(make_ctx)
    assert len(ctx.obstacle_memory) == 0
    bb[FRAME] = bundle(t=1.0, tick=0, depth=_depth())
    assert tick(node) == Status.SUCCESS
    free = bb[FREE_SPACE]
    assert not free.unknown.any()
    left, right = _sectors(free, 5, 50), _sectors(free, -50, -5)
    assert len(left) >= 10 and len(right) >= 10
    assert np.all((left >= WALL_X - 0.01) & (left <= WALL_X / math.cos(math.radians(46))))
    assert np.all(np.isinf(right)), "seen free to the obstacle range"
    assert not free.clear_ahead(0.5, 2.5) and free.best_heading(0.0, 2.5) < 0, "the way round is to the right"
    assert node.feedback_message == f"nearest obstacle {WALL_X:.2f} m"
    assert bb[OBSTACLE_MEMORY] is ctx.obstacle_memory and len(ctx.obstacle_memory) > 0
    remembered = ctx.obstacle_memory.points_body((0.0, 0.0, 0.0))
    assert np.all(np.abs(remembered[:, 0] - WALL_X) < 0.06) and np.all(remembered[:, 1] > -0.1)


def test_the_target_is_no_obstacle_but_what_stands_before_it_is(make_ctx) -> None:
    depth = _depth(person=True, crate=True)
    sample = box_depth(depth, TARGET_BOX_PX)
    assert sample.depth_m == pytest.approx(1.0)

    ctx, node, bb = _obstacles(make_ctx)
    bb.write(**{FRAME: bundle(depth=_depth(person=True)), TARGET_BOX: None, TARGET_DEPTH: None})
    tick(node)
    assert _sectors(bb[FREE_SPACE], -24, -17).min() < 1.2, "without the box the person is an obstacle"

    ctx, node, bb = _obstacles(make_ctx)
    bb.write(**{FRAME: bundle(depth=_depth(person=True)), TARGET_BOX: TARGET_BOX_PX, TARGET_DEPTH: sample})
    assert tick(node) == Status.SUCCESS
    free = bb[FREE_SPACE]
    assert np.all(np.isinf(_sectors(free, -50, -5))) and not free.unknown.any()

    ctx, node, bb = _obstacles(make_ctx)
    bb.write(**{FRAME: bundle(depth=depth), TARGET_BOX: TARGET_BOX_PX, TARGET_DEPTH: sample})
    tick(node)
    crate = _sectors(bb[FREE_SPACE], -22, -13)
    assert crate.min() == pytest.approx(0.55, abs=0.1), "the crate in front of the target stays"


def test_a_box_without_its_depth_removes_nothing(make_ctx) -> None:
    ctx, node, bb = _obstacles(make_ctx)
    bb.write(**{FRAME: bundle(depth=_depth(person=True)), TARGET_BOX: TARGET_BOX_PX, TARGET_DEPTH: None})
    tick(node)
    assert _sectors(bb[FREE_SPACE], -24, -17).min() < 1.2


def test_the_map_is_rebuilt_every_map_every_frames(make_ctx) -> None:
    ctx, node, bb = _obstacles(make_ctx, {"avoid": {"map_every": 3}})
    built = []
    for k in range(1, 8):
        bb[FRAME] = bundle(t=k / 15, tick=k, depth=_depth())
        assert tick(node) == Status.SUCCESS
        built.append(bb[FREE_SPACE])
    # tick 1 builds (no map yet), then every third tick: 3 and 6
    assert [built[i] is not built[i - 1] for i in range(1, 7)] == [False, True, False, False, True, False]


def test_no_depth_no_free_space(make_ctx) -> None:
    ctx, node, bb = _obstacles(make_ctx)
    bb[FRAME] = bundle(depth=_depth())
    tick(node)
    bb[FRAME] = bundle(t=0.1, tick=1, depth=None)
    assert tick(node) == Status.SUCCESS
    assert bb[FREE_SPACE] is None


def test_the_memory_keeps_the_wall_in_the_world_frame(make_ctx) -> None:
    pose = (1.0, -2.0, math.pi / 2)  # facing +y: the wall 2 m ahead is at world y = 0.02
    ctx, node, bb = _obstacles(make_ctx, pose=pose)
    bb[FRAME] = bundle(t=3.0, depth=_depth())
    tick(node)
    world = ctx.obstacle_memory.points_body((0.0, 0.0, 0.0))  # body frame at the world origin: world points
    assert np.all(np.abs(world[:, 1] - (pose[1] + WALL_X)) < 0.06)
    assert np.all(world[:, 0] < pose[0] + 0.1), "left of the robot, which faces +y"


def _remembered_near(ctx, xy, radius=0.3) -> int:
    pts = ctx.obstacle_memory.points_body((0.0, 0.0, 0.0))
    return int(np.count_nonzero(np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1]) < radius))


def _detection(box, class_name: str = "person"):
    from perception.detectors.base import Detection

    return Detection(box, 0.9, 0 if class_name == "person" else 1, class_name)


def test_people_are_obstacles_now_but_never_remembered(make_ctx) -> None:
    """A bystander 1 m away (detected, not the target) blocks this tick's free space but does not enter the
    memory; the target without its depth does not either; the wall does."""
    person_xy = (1.05, -0.37)  # where TARGET_BOX_PX's pixels at 1 m z-depth land in the body frame
    for target_box, dets in ((None, [_detection(TARGET_BOX_PX)]), (TARGET_BOX_PX, [])):
        ctx, node, bb = _obstacles(make_ctx)
        bb.write(**{FRAME: bundle(depth=_depth(person=True)), TARGET_BOX: target_box, TARGET_DEPTH: None,
                    BODIES: dets})
        tick(node)
        assert _sectors(bb[FREE_SPACE], -24, -17).min() < 1.2, "the person blocks the view now"
        assert _remembered_near(ctx, person_xy) == 0, "but is not remembered"
        assert _remembered_near(ctx, (WALL_X, 0.8)) > 0, "the wall is"


def test_a_body_of_another_class_is_not_remembered_either(make_ctx) -> None:
    """The mission follows a person; a robot the detector boxes at the same place is a body too, not a wall."""
    ctx, node, bb = _obstacles(make_ctx)
    bb.write(**{FRAME: bundle(depth=_depth(person=True)), TARGET_BOX: None, TARGET_DEPTH: None,
                BODIES: [_detection(TARGET_BOX_PX, "robot")]})
    tick(node)
    assert _sectors(bb[FREE_SPACE], -24, -17).min() < 1.2, "the robot blocks the view now"
    assert _remembered_near(ctx, (1.05, -0.37)) == 0, "but is not remembered"


def test_a_detectors_boxes_cover_the_ticks_it_skips(make_ctx) -> None:
    ctx, node, bb = _obstacles(make_ctx, {"avoid": {"map_every": 1}})
    bb.write(**{FRAME: bundle(t=0.0, tick=0, depth=_depth()), TARGET_BOX: None, TARGET_DEPTH: None,
                BODIES: [_detection(TARGET_BOX_PX)]})
    tick(node)
    bb.write(**{FRAME: bundle(t=0.2, tick=1, depth=_depth(person=True)), BODIES: None})  # not run this tick
    tick(node)
    assert _remembered_near(ctx, (1.05, -0.37)) == 0
    bb.write(**{FRAME: bundle(t=1.0, tick=2, depth=_depth(person=True)), BODIES: None})  # boxes too old
    tick(node)
    assert _remembered_near(ctx, (1.05, -0.37)) > 0, "an unboxed body is remembered..."
    bb.write(**{FRAME: bundle(t=1.2, tick=3, depth=_depth()), BODIES: None})  # ... until it is seen through
    tick(node)
    assert _remembered_near(ctx, (1.05, -0.37)) == 0
    assert _remembered_near(ctx, (WALL_X, 0.8)) > 0, "what is still there stays"


def test_what_the_view_does_not_reach_is_kept(make_ctx) -> None:
    """Cells beside the robot (out of the camera's view) and behind an obstacle are not forgotten."""
    ctx, node, bb = _obstacles(make_ctx, {"avoid": {"map_every": 1}})
    ctx.obstacle_memory.add(0.0, np.array([[0.0, 0.6], [0.0, 0.65], [3.0, 1.0]]), (0.0, 0.0, 0.0))
    bb.write(**{FRAME: bundle(t=0.1, tick=0, depth=_depth()), TARGET_BOX: None, TARGET_DEPTH: None, BODIES: None})
    tick(node)
    assert _remembered_near(ctx, (0.0, 0.62), 0.1) == 2, "beside the robot"
    assert _remembered_near(ctx, (3.0, 1.0), 0.1) == 1, "behind the wall (2 m ahead on the left)"


# -- UpdateMap -------------------------------------------------------------------------------------------------
def _mapping(make_ctx, settings=None, pose=(0.0, 0.0, 0.0)):
    ctx, obstacles, bb = _obstacles(make_ctx, settings, pose)
    return ctx, obstacles, UpdateMap("UpdateMap", ctx), bb


def test_the_grid_gets_the_wall_as_occupied_cells(make_ctx) -> None:
    ctx, obstacles, node, bb = _mapping(make_ctx)
    grid = bb[MAP_GRID]
    assert grid is ctx.world_map and not (grid.classes() == OCCUPIED).any()
    bb[FRAME] = bundle(tick=0, depth=_depth())
    tick(obstacles)
    assert tick(node) == Status.SUCCESS
    assert grid.scans == 1
    assert grid.state((2.05, 0.8)) == OCCUPIED and grid.state((2.05, 1.5)) == OCCUPIED
    assert grid.state((2.05, -0.8)) != OCCUPIED, "the right half is open"
    occupied = np.argwhere(grid.classes() == OCCUPIED)
    xs = grid.cell_centre(occupied[:, ::-1])[:, 0]
    assert np.all(np.abs(xs - 2.05) < 0.1), "only the wall's cells"


def test_free_cells_build_up_over_rebuilt_free_spaces(make_ctx) -> None:
    ctx, obstacles, node, bb = _mapping(make_ctx)
    grid = ctx.world_map
    for k in range(0, 12, 2):  # map_every = 2: a new free space each time
        bb[FRAME] = bundle(t=k / 15, tick=k, depth=_depth())
        tick(obstacles)
        tick(node)
    assert grid.scans == 6
    assert grid.state((1.0, 0.4)) == FREE, "between the robot and the wall"
    assert grid.state((2.5, -1.0)) == FREE, "along an open sector"
    assert grid.state((2.05, 0.8)) == OCCUPIED
    assert grid.state((3.0, 0.8)) == UNKNOWN, "behind the wall"


def test_the_same_free_space_is_not_mapped_twice(make_ctx) -> None:
    ctx, obstacles, node, bb = _mapping(make_ctx)
    bb[FRAME] = bundle(tick=0, depth=_depth())
    tick(obstacles)
    tick(node)
    bb[FRAME] = bundle(t=1 / 15, tick=1, depth=_depth())  # off tick: MapObstacles keeps its map
    tick(obstacles)
    assert tick(node) == Status.SUCCESS
    assert ctx.world_map.scans == 1


def test_a_laser_scan_is_mapped(make_ctx) -> None:
    ctx, obstacles, node, bb = _mapping(make_ctx)
    info = LaserInfo("laser", 181, -math.pi / 2, math.pi / 180, 0.05, 8.0, mount_m=(0.1, 0.0, 0.2))
    ranges = np.full(181, np.nan, np.float32)
    ranges[80:101] = 3.03  # a wall 3 m ahead across +-10 degrees
    bb[FRAME] = bundle(depth=None, scans={"laser": LaserScan(0.0, info, ranges)})
    tick(obstacles)
    assert tick(node) == Status.SUCCESS
    assert bb[FREE_SPACE] is None and ctx.world_map.scans == 1
    assert ctx.world_map.state((3.15, 0.05)) == OCCUPIED


def test_the_objects_layer_gets_the_last_known_target(make_ctx) -> None:
    ctx, obstacles, node, bb = _mapping(make_ctx)
    objects = bb[MAP_OBJECTS]
    assert objects is ctx.map_objects and objects.keyed(LAST_KNOWN_KEY) is None
    bb.write(**{FRAME: bundle(), TARGET_LAST_KNOWN: (np.array([3.0, -1.0]), 2.5)})
    assert tick(node) == Status.SUCCESS
    obj = objects.keyed(LAST_KNOWN_KEY)
    assert obj.xy == (3.0, -1.0) and obj.last_seen == 2.5 and obj.count == 1
    tick(node)  # the same sighting again
    assert objects.keyed(LAST_KNOWN_KEY).count == 1
    bb[TARGET_LAST_KNOWN] = (np.array([3.2, -0.9]), 2.6)
    tick(node)
    obj = objects.keyed(LAST_KNOWN_KEY)
    assert obj.xy == pytest.approx((3.2, -0.9)) and obj.last_seen == 2.6 and obj.count == 2
    assert len(objects) == 1, "one entry, replaced"


def test_without_a_map_update_map_does_nothing(make_ctx) -> None:
    ctx, obstacles, node, bb = _mapping(make_ctx, {"map": {"enabled": False}})
    assert ctx.world_map is None and bb[MAP_GRID] is None and bb[MAP_OBJECTS] is None
    bb.write(**{FRAME: bundle(depth=_depth()), TARGET_LAST_KNOWN: (np.array([3.0, -1.0]), 2.5)})
    tick(obstacles)
    assert tick(node) == Status.SUCCESS
    assert bb[MAP_GRID] is None and bb[MAP_OBJECTS] is None
