"""EstimateTarget with the default ranging (``depth_image``, built by build_context): a FrameBundle whose depth map
shows a flat target at a known z-depth; the world estimate (Luo eq. 3-5, the body's radius added), the bearing
ray, the target filter's estimate while it is fresh (``target.coast_s``) and the last known position."""

from __future__ import annotations

import math

import numpy as np
import pytest
from py_trees.common import Status

from behaviours.context import (
    FRAME,
    ROBOT_COV,
    ROBOT_POSE,
    TARGET_BOX,
    TARGET_DEPTH,
    TARGET_ESTIMATE,
    TARGET_LAST_KNOWN,
    TARGET_RAY,
    TARGET_WORLD,
)
from behaviours.perceive import EstimateTarget
from perception.ranging.depth_image import DepthImageRanging
from tests.behaviours.conftest import Board, tick
from tests.behaviours.scenes import CENTRE_BOX, bundle, flat_depth

POSE = (1.0, 2.0, math.pi / 2)  # facing +y
MOUNT = (0.05, 0.03, 0.4)  # the conftest camera's
RADIUS = 0.13  # a person's, near surface to axis
FX = 320.0
RANGE = 2.5


def _truth(box, depth_m: float, pose=POSE) -> np.ndarray:
    """Where the axis of an upright body stands whose near surface shows at z-depth ``depth_m`` in the box centre:
    along the horizontal line of sight through the centre pixel, one radius beyond the surface."""
    u = box[0] + (box[2] - 1) / 2.0
    lateral = -(u - 319.5) / FX * depth_m  # camera frame: x forward, y left
    bearing = math.atan2(lateral, depth_m)
    body = np.array([MOUNT[0] + depth_m + RADIUS * math.cos(bearing), MOUNT[1] + lateral + RADIUS * math.sin(bearing)])
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return np.array([pose[0] + c * body[0] - s * body[1], pose[1] + s * body[0] + c * body[1]])


def _estimate(make_ctx, settings=None):
    ctx = make_ctx(settings, pose=POSE)
    node, bb = EstimateTarget("EstimateTarget", ctx), Board(ctx)
    bb.write(**{ROBOT_POSE: np.array(POSE), ROBOT_COV: np.diag([1e-4, 1e-4, 1e-5])})
    return ctx, node, bb


def _frame(t: float, box=CENTRE_BOX, depth_m: float = RANGE, background_m: float = 7.0):
    return bundle(t=t, tick=round(t * 15), depth=flat_depth(background_m, ((box, depth_m),)))


@pytest.mark.parametrize("box", [CENTRE_BOX, (440.0, 180.0, 60.0, 120.0), (60.0, 200.0, 40.0, 90.0)])
def test_a_flat_target_at_a_known_range_lands_near_the_truth(make_ctx, box) -> None:
    ctx, node, bb = _estimate(make_ctx)
    assert isinstance(ctx.ranging, DepthImageRanging)
    bb.write(**{FRAME: _frame(1.0, box), TARGET_BOX: box})
    assert tick(node) == Status.SUCCESS
    truth = _truth(box, RANGE)
    world = bb[TARGET_WORLD]
    np.testing.assert_allclose(world.xy, truth, atol=0.01)
    assert np.all(np.linalg.eigvalsh(world.cov) > 0)
    assert bb[TARGET_DEPTH].depth_m == pytest.approx(RANGE, abs=1e-6)
    xy, t = bb[TARGET_LAST_KNOWN]
    np.testing.assert_allclose(xy, world.xy)
    assert t == 1.0
    mean, cov = bb[TARGET_ESTIMATE]
    np.testing.assert_allclose(mean, truth, atol=0.01)
    ray = bb[TARGET_RAY]
    camera = np.array([POSE[0] - MOUNT[1], POSE[1] + MOUNT[0]])  # the mount turned by 90 degrees
    np.testing.assert_allclose(ray.origin[:2], camera, atol=1e-9)
    to_target = truth - camera
    along = float(np.dot(ray.direction[:2], to_target / np.linalg.norm(to_target)))
    assert along > 0.999 * np.linalg.norm(ray.direction[:2]), "the ray points at the target"


def test_the_estimate_coasts_within_coast_s_then_is_dropped(make_ctx) -> None:
    ctx, node, bb = _estimate(make_ctx)
    coast = ctx.config.target.coast_s
    for k, y in enumerate((2.6, 2.5, 2.4)):  # walking towards the robot (which faces +y)
        bb.write(**{FRAME: _frame(1.0 + k / 15, depth_m=y), TARGET_BOX: CENTRE_BOX})
        tick(node)
    last_t = 1.0 + 2 / 15
    last_xy = bb[TARGET_LAST_KNOWN][0]

    bb.write(**{FRAME: _frame(last_t + 0.5 * coast), TARGET_BOX: None})  # depth in view, but no box
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_WORLD] is None and bb[TARGET_DEPTH] is None and bb[TARGET_RAY] is None
    mean, _ = bb[TARGET_ESTIMATE]
    np.testing.assert_allclose(mean, ctx.target_filter.predict(last_t + 0.5 * coast)[0])
    assert mean[1] < last_xy[1], "predicted on towards the robot"
    np.testing.assert_allclose(bb[TARGET_LAST_KNOWN][0], last_xy)
    assert bb[TARGET_LAST_KNOWN][1] == last_t

    bb.write(**{FRAME: _frame(last_t + coast + 0.05), TARGET_BOX: None})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_ESTIMATE] is None
    assert bb[TARGET_LAST_KNOWN][1] == last_t, "the last known position stays for recovery"
    assert node.feedback_message == "no estimate"


def test_the_coast_horizon_is_target_coast_s(make_ctx) -> None:
    ctx, node, bb = _estimate(make_ctx, {"target": {"coast_s": 2.0}})
    bb.write(**{FRAME: _frame(1.0), TARGET_BOX: CENTRE_BOX})
    tick(node)
    bb.write(**{FRAME: _frame(2.5), TARGET_BOX: None})
    tick(node)
    assert bb[TARGET_ESTIMATE] is not None
    bb.write(**{FRAME: _frame(3.1), TARGET_BOX: None})
    tick(node)
    assert bb[TARGET_ESTIMATE] is None


def test_a_box_without_depth_gives_a_bearing_only(make_ctx) -> None:
    ctx, node, bb = _estimate(make_ctx)
    bb.write(**{FRAME: _frame(1.0, depth_m=np.nan, background_m=np.nan), TARGET_BOX: CENTRE_BOX})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_WORLD] is None and bb[TARGET_DEPTH] is None
    assert bb[TARGET_RAY] is not None
    assert bb[TARGET_ESTIMATE] is None and bb[TARGET_LAST_KNOWN] is None
    assert ctx.target_filter.estimate() is None
    assert node.feedback_message == "bearing only"


def test_a_frame_without_a_depth_map_gives_a_bearing_only(make_ctx) -> None:
    ctx, node, bb = _estimate(make_ctx)
    bb.write(**{FRAME: bundle(t=1.0), TARGET_BOX: CENTRE_BOX})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_WORLD] is None and bb[TARGET_RAY] is not None and bb[TARGET_ESTIMATE] is None


def test_a_measurement_the_filter_gates_out_is_no_last_known_position(make_ctx) -> None:
    ctx, node, bb = _estimate(make_ctx)
    bb.write(**{FRAME: _frame(1.0), TARGET_BOX: CENTRE_BOX})
    tick(node)
    known = bb[TARGET_LAST_KNOWN]
    bb.write(**{FRAME: _frame(1.0 + 1 / 15, depth_m=5.5), TARGET_BOX: CENTRE_BOX})  # 3 m further in 1/15 s
    assert tick(node) == Status.SUCCESS
    np.testing.assert_allclose(bb[TARGET_WORLD].xy, _truth(CENTRE_BOX, 5.5), atol=0.02)  # measured all the same
    assert ctx.target_filter.stats.rejected == 1
    assert bb[TARGET_LAST_KNOWN][1] == known[1]
    np.testing.assert_allclose(bb[TARGET_LAST_KNOWN][0], known[0])
    np.testing.assert_allclose(bb[TARGET_ESTIMATE][0], _truth(CENTRE_BOX, RANGE), atol=0.05)


def test_the_bearing_ray_and_the_world_estimate_share_the_line_of_sight(make_ctx) -> None:
    ctx, node, bb = _estimate(make_ctx)
    box = (440.0, 180.0, 60.0, 120.0)
    bb.write(**{FRAME: _frame(1.0, box), TARGET_BOX: box})
    tick(node)
    ray, world = bb[TARGET_RAY], bb[TARGET_WORLD]
    to_world = world.xy - ray.origin[:2]
    ray_bearing = math.atan2(ray.direction[1], ray.direction[0])
    assert math.atan2(to_world[1], to_world[0]) == pytest.approx(ray_bearing, abs=1e-6)
