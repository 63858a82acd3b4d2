"""TargetInSight and Follow alone: the standoff held by range, the turn before driving, the modes, rotate_only,
and the bearing-only cases (a ray of an omnidirectional camera, or a box's pixel)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import py_trees
import pytest

from behaviours.act import Follow, TargetInSight
from behaviours.context import (
    CMD_VELOCITY,
    FLEET_ASSIGNMENT,
    FLEET_ESTIMATE,
    MODE,
    ROBOT_POSE,
    TARGET_BOX,
    TARGET_ESTIMATE,
    TARGET_RAY,
    TARGET_STATUS,
    TARGET_VELOCITY,
)
from perception.fleet_fusion import FleetEstimate
from perception.triangulation import Ray
from tests.behaviours.conftest import Board, tick

Status = py_trees.common.Status
BOX = (300.0, 200.0, 40.0, 120.0)


@pytest.fixture
def make_ctx(make_ctx):
    """A robot target: it fits in the camera's view at the 1.5 m standoff, which these tests hold it at (a
    person's standoff: test_a_person_is_followed_as_far_as_they_fit_in_view)."""
    return lambda settings=None, **kw: make_ctx(settings, **{"target_class": "robot", **kw})


def estimate(x: float, y: float):
    return (np.array([x, y]), np.eye(2) * 0.01)


def fleet_estimate(x: float, y: float) -> FleetEstimate:
    return FleetEstimate(xy=np.array([x, y]), cov=np.eye(2) * 0.02, t=0.0, sources={"other": 1.0})


def follow(ctx, pose=(0.0, 0.0, 0.0), **keys):
    """Tick a fresh Follow with the pose and ``keys`` on the board: (status, command, mode, feedback)."""
    node = Follow("Follow", ctx)
    board = Board(ctx)
    board[ROBOT_POSE] = np.array(pose, dtype=float)
    board.write(**keys)
    status = tick(node)
    return status, board[CMD_VELOCITY], board[MODE], node.feedback_message


# ------------------------------------------------------------------------------------------------ TargetInSight
@pytest.mark.parametrize(("keys", "seen"), [
    ({}, False),
    ({TARGET_BOX: BOX}, True),
    ({TARGET_ESTIMATE: estimate(3.0, 0.0)}, True),
    ({TARGET_BOX: BOX, TARGET_ESTIMATE: estimate(3.0, 0.0)}, True),
    ({FLEET_ESTIMATE: fleet_estimate(3.0, 1.0)}, True),  # fleet.follow_fleet is on by default
    ({TARGET_BOX: None, TARGET_ESTIMATE: None, FLEET_ESTIMATE: None}, False),
])
def test_target_in_sight(make_ctx, keys: dict, seen: bool) -> None:
    ctx = make_ctx()
    Board(ctx).write(**keys)
    node = TargetInSight("TargetInSight", ctx)
    assert tick(node) == (Status.SUCCESS if seen else Status.FAILURE)


def test_the_fleets_estimate_counts_only_with_follow_fleet(make_ctx) -> None:
    ctx = make_ctx({"fleet": {"follow_fleet": False}})
    Board(ctx)[FLEET_ESTIMATE] = fleet_estimate(3.0, 1.0)
    assert tick(TargetInSight("TargetInSight", ctx)) == Status.FAILURE
    ctx = make_ctx()
    Board(ctx)[FLEET_ESTIMATE] = fleet_estimate(3.0, 1.0)
    node = TargetInSight("TargetInSight", ctx)
    assert tick(node) == Status.SUCCESS and node.feedback_message == "the fleet sees it"


# ------------------------------------------------------------------------------------------------ Follow: range
def test_far_target_straight_ahead_drives_at_full_speed_approaching(make_ctx) -> None:
    ctx = make_ctx()
    f = ctx.config.follow
    status, cmd, mode, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(4.0, 0.0), TARGET_BOX: BOX})
    assert status == Status.SUCCESS
    assert cmd == pytest.approx((f.approach_speed_mps, 0.0, 0.0))
    assert mode == "approaching"


@pytest.mark.parametrize(("rng", "v"), [
    (1.5, 0.0),  # at the standoff: hold
    (1.75, 0.6 * 0.25),  # a little beyond: k_linear * (range - standoff)
    (1.2, 0.6 * -0.3),  # a little nearer: back away gently
    (1.0, -0.3),
    (0.79, -0.3),  # below min_distance_m: back away
    (0.3, -0.3),
])
def test_holds_the_standoff(make_ctx, rng: float, v: float) -> None:
    ctx = make_ctx()
    f = ctx.config.follow
    assert (f.standoff_m, f.min_distance_m, f.k_linear) == (1.5, 0.8, 0.6)
    status, cmd, mode, feedback = follow(ctx, **{TARGET_ESTIMATE: estimate(rng, 0.0)})
    assert status == Status.SUCCESS
    assert cmd == pytest.approx((v, 0.0, 0.0), abs=1e-9)
    assert mode == "tracking" and feedback.startswith(f"tracking: range {round(rng, 2)} m")


def test_speed_is_scaled_by_range_below_twice_the_standoff(make_ctx) -> None:
    ctx = make_ctx({"follow": {"k_linear": 5.0}})
    _, cmd, mode, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(2.0, 0.0)})
    assert cmd[0] == pytest.approx(ctx.config.follow.approach_speed_mps * 2.0 / 3.0)  # approach * range / 2 standoff
    assert mode == "approaching"


def test_range_and_bearing_are_from_the_robots_pose(make_ctx) -> None:
    ctx = make_ctx()
    # robot at (1, 1) facing +y; the target 1.75 m straight ahead of it
    _, cmd, mode, _ = follow(ctx, pose=(1.0, 1.0, math.pi / 2), **{TARGET_ESTIMATE: estimate(1.0, 2.75)})
    assert cmd == pytest.approx((0.6 * 0.25, 0.0, 0.0), abs=1e-9)
    assert mode == "tracking"
    # and 1 m to its right: turn right
    _, cmd, _, _ = follow(ctx, pose=(1.0, 1.0, math.pi / 2), **{TARGET_ESTIMATE: estimate(2.0, 1.0)})
    assert cmd[0] == pytest.approx(0.0, abs=1e-9) and cmd[2] == pytest.approx(-1.2)


# ------------------------------------------------------------------------------------------------ Follow: bearing
@pytest.mark.parametrize("side", [1.0, -1.0])
def test_turns_toward_the_bearing_before_driving(make_ctx, side: float) -> None:
    ctx = make_ctx()
    f = ctx.config.follow
    # beside it (90 degrees): turn at the yaw-rate limit, no forward speed at all
    _, cmd, _, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(0.0, side * 4.0)})
    assert cmd[0] == pytest.approx(0.0, abs=1e-9) and cmd[1] == 0.0
    assert cmd[2] == pytest.approx(side * f.max_yaw_rate_rps)
    # 20 degrees off: turn by k_yaw * bearing, forward speed cut by cos(1.5 * bearing)
    b = math.radians(20.0)
    _, cmd, mode, feedback = follow(ctx, **{TARGET_ESTIMATE: estimate(4.0 * math.cos(b), side * 4.0 * math.sin(b))})
    assert cmd[2] == pytest.approx(side * f.k_yaw * b)
    assert cmd[0] == pytest.approx(f.approach_speed_mps * math.cos(1.5 * b))
    assert mode == "approaching" and feedback.endswith(f"bearing {side * 20:.0f} deg")
    # behind it: turn, do not drive
    _, cmd, _, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(-3.0, side * 0.1)})
    assert cmd[0] == pytest.approx(0.0, abs=1e-9) and abs(cmd[2]) == pytest.approx(f.max_yaw_rate_rps)


def test_backing_away_also_waits_for_the_turn(make_ctx) -> None:
    ctx = make_ctx()
    _, cmd, _, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(0.0, 0.5)})  # 0.5 m away, to the left
    assert cmd[0] == pytest.approx(0.0, abs=1e-9) and cmd[2] > 0


# ------------------------------------------------------------------------------------------------ Follow: modes
def test_mode_reacquiring_when_the_target_status_says_so(make_ctx) -> None:
    ctx = make_ctx()
    _, cmd, mode, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(4.0, 0.0), TARGET_STATUS: "reacquiring"})
    assert mode == "reacquiring" and cmd[0] == pytest.approx(ctx.config.follow.approach_speed_mps)
    _, _, mode, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(4.0, 0.0), TARGET_STATUS: "tracking"})
    assert mode == "approaching"


def test_following_the_fleets_estimate_when_it_has_none_of_its_own(make_ctx) -> None:
    ctx = make_ctx()
    _, cmd, mode, _ = follow(ctx, **{FLEET_ESTIMATE: fleet_estimate(4.0, 0.0)})
    assert mode == "following_fleet" and cmd == pytest.approx((ctx.config.follow.approach_speed_mps, 0.0, 0.0))
    # its own estimate wins over the fleet's
    _, cmd, mode, _ = follow(ctx, **{FLEET_ESTIMATE: fleet_estimate(4.0, 0.0), TARGET_ESTIMATE: estimate(1.5, 0.0)})
    assert mode == "tracking" and cmd == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


def test_without_follow_fleet_the_fleets_estimate_is_not_driven_to(make_ctx) -> None:
    ctx = make_ctx({"fleet": {"follow_fleet": False}})
    b = 0.25
    u = ctx.camera.cx - ctx.camera.fx * math.tan(b) - 20.0  # box centre 0.25 rad left of the axis
    _, cmd, mode, _ = follow(ctx, **{FLEET_ESTIMATE: fleet_estimate(4.0, -2.0), TARGET_BOX: (u, 200.0, 40.0, 120.0)})
    assert mode == "tracking" and cmd == pytest.approx((0.0, 0.0, 1.8 * b))  # its own box's bearing


def test_observing_when_the_target_is_assigned_to_another_robot(make_ctx) -> None:
    ctx = make_ctx()
    keys = {TARGET_ESTIMATE: estimate(4.0, 1.0)}
    _, cmd, mode, _ = follow(ctx, **keys, **{FLEET_ASSIGNMENT: {"target": "other"}})
    assert mode == "observing"
    assert cmd[0] == 0.0 and cmd[2] == pytest.approx(1.8 * math.atan2(1.0, 4.0))  # keeps it in view
    _, cmd, mode, _ = follow(ctx, **keys, **{FLEET_ASSIGNMENT: {"target": ctx.robot}})
    assert mode == "approaching" and cmd[0] > 0.3
    _, _, mode, _ = follow(ctx, **keys, **{FLEET_ASSIGNMENT: {}})
    assert mode == "approaching"


def test_rotate_only_turns_without_driving(make_ctx) -> None:
    ctx = make_ctx({"follow": {"rotate_only": True}})
    for xy in ((4.0, 1.0), (0.3, 0.1), (1.5, 0.0)):
        _, cmd, mode, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(*xy)})
        assert cmd == pytest.approx((0.0, 0.0, 1.8 * math.atan2(xy[1], xy[0])))
        assert mode == "tracking"


# ------------------------------------------------------------------------------------------------ bearing only
def test_bearing_only_from_a_ray(make_ctx) -> None:
    ctx = make_ctx()
    world = 0.5  # the ray's world bearing; the robot faces 0.3: 0.2 rad to its left
    ray = Ray(np.array([1.0, 2.0, 0.4]), np.array([math.cos(world), math.sin(world), 0.0]))
    status, cmd, mode, feedback = follow(ctx, pose=(1.0, 2.0, 0.3), **{TARGET_RAY: ray, TARGET_BOX: BOX})
    assert status == Status.SUCCESS
    assert cmd == pytest.approx((0.0, 0.0, 1.8 * 0.2))  # no range: turn only
    assert mode == "tracking" and feedback == "tracking: range None m, bearing 11 deg"


@pytest.mark.parametrize("bearing", [0.2, -0.2, 0.0])
def test_bearing_only_from_the_box_pixel(make_ctx, bearing: float) -> None:
    ctx = make_ctx()
    cam = ctx.camera
    u = cam.cx - cam.fx * math.tan(bearing)  # the box centre's column (left of the centre: positive bearing)
    box = (u - 20.0, 200.0, 40.0, 120.0)
    status, cmd, mode, _ = follow(ctx, **{TARGET_BOX: box})
    assert status == Status.SUCCESS
    assert cmd == pytest.approx((0.0, 0.0, 1.8 * bearing), abs=1e-9)
    assert mode == "tracking"


def test_bearing_from_the_box_of_a_camera_mounted_sideways(make_ctx) -> None:
    ctx = make_ctx()
    ctx.camera = dataclasses.replace(ctx.camera, yaw_rad=math.pi / 2)
    box = (ctx.camera.cx - 20.0, 200.0, 40.0, 120.0)  # centred in a camera looking left
    _, cmd, _, _ = follow(ctx, **{TARGET_BOX: box})
    assert cmd == pytest.approx((0.0, 0.0, ctx.config.follow.max_yaw_rate_rps))


# ------------------------------------------------------------------------------------------------ Follow: pace
def velocity(vx: float, vy: float, std: float = 0.05):
    return (np.array([vx, vy]), np.eye(2) * std ** 2)


def test_a_target_walking_away_at_the_standoff_is_followed_at_its_pace(make_ctx) -> None:
    """At the standoff the range error is zero: without the target's own speed the robot would stand still and
    settle wherever the lag makes the range error big enough to give 1.2 m/s."""
    ctx = make_ctx()
    f = ctx.config.follow
    weight = 1.0 / (1.0 + (0.05 / f.feedforward_std_mps) ** 2)
    _, cmd, mode, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(f.standoff_m, 0.0), TARGET_VELOCITY: velocity(1.2, 0)})
    assert cmd == pytest.approx((1.2 * weight, 0.0, 0.0), abs=1e-9) and cmd[0] > 1.15
    _, cmd, _, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(f.standoff_m, 0.0), TARGET_VELOCITY: None})  # no pace
    assert cmd == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)
    _, cmd, _, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(4.0, 0.0), TARGET_VELOCITY: velocity(2.0, 0)})
    assert cmd[0] == pytest.approx(f.max_speed_mps), "never past the speed limit"


def test_a_target_walking_toward_the_robot_slows_it_and_one_walking_across_turns_it(make_ctx) -> None:
    ctx = make_ctx()
    f = ctx.config.follow
    _, still, _, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(2.5, 0.0), TARGET_VELOCITY: None})
    _, toward, _, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(2.5, 0.0), TARGET_VELOCITY: velocity(-0.5, 0)})
    weight = 1.0 / (1.0 + (0.05 / f.feedforward_std_mps) ** 2)
    assert still[0] == pytest.approx(f.approach_speed_mps * 2.5 / 3.0)  # the approach, range-scaled
    assert toward[0] == pytest.approx(f.k_linear * 1.0 - 0.5 * weight)  # its speed toward the robot comes off
    _, across, _, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(2.0, 0.0), TARGET_VELOCITY: velocity(0.0, 1.0)})
    assert across[2] == pytest.approx(0.5 / (1.0 + (0.05 / f.feedforward_std_mps) ** 2), abs=1e-9)  # 1 m/s at 2 m


def test_an_uncertain_velocity_counts_for_less(make_ctx) -> None:
    ctx = make_ctx()
    sure = follow(ctx, **{TARGET_ESTIMATE: estimate(1.5, 0.0), TARGET_VELOCITY: velocity(1.0, 0.0, 0.05)})[1]
    unsure = follow(ctx, **{TARGET_ESTIMATE: estimate(1.5, 0.0), TARGET_VELOCITY: velocity(1.0, 0.0, 0.6)})[1]
    assert sure[0] > 0.95 and unsure[0] == pytest.approx(1.0 / (1.0 + 4.0), abs=1e-9)


# ------------------------------------------------------------------------------------------------ Follow: give way
def test_a_target_walking_at_the_robot_makes_it_step_aside_to_its_own_side(make_ctx) -> None:
    ctx = make_ctx()
    f = ctx.config.follow
    # 1.2 m ahead, walking straight back at the robot at 1 m/s, its line 0.2 m to the robot's right
    _, cmd, mode, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(1.2, -0.2), TARGET_VELOCITY: velocity(-1.0, 0.0)})
    # it reaches the robot in 1.2 s: clearing its line by give_way_clearance_m in that time takes 0.5 m/s
    need = (f.give_way_clearance_m - 0.2) / 1.2
    assert mode == "giving_way" and cmd[1] == pytest.approx(min(f.give_way_mps, need))
    assert cmd[0] < 0.0, "and backs away"
    # facing +y (the same geometry turned a quarter): the step is still to the robot's left, its body +y
    _, cmd, _, _ = follow(ctx, pose=(0.0, 0.0, math.pi / 2),
                          **{TARGET_ESTIMATE: estimate(0.2, 1.2), TARGET_VELOCITY: velocity(0.0, -1.0)})
    assert cmd[1] > 0.3


def test_a_far_target_walking_at_the_robot_makes_it_step_aside_in_proportion(make_ctx) -> None:
    """With time to spare the step is what the miss asks for, not less: the prediction three seconds out is
    uncertain, and a late step has to be fast."""
    ctx = make_ctx()
    f = ctx.config.follow
    _, cmd, _, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(2.8, -0.2), TARGET_VELOCITY: velocity(-1.0, 0.0)})
    assert cmd[1] == pytest.approx(f.give_way_mps * (1 - 0.2 / f.give_way_clearance_m))


def test_the_side_of_a_step_aside_is_kept_for_the_whole_pass(make_ctx) -> None:
    """A target walking nearly head-on: its line wobbles from one side of the robot to the other with the
    velocity's noise. The step keeps to the side it chose first, and ends once the target will pass clear."""
    ctx = make_ctx()
    node = Follow("Follow", ctx)
    board = Board(ctx)
    board[ROBOT_POSE] = np.array((0.0, 0.0, 0.0))
    steps = []
    for x, y in ((1.6, -0.05), (1.4, 0.05), (1.2, -0.03), (1.0, 0.06)):
        board.write(**{TARGET_ESTIMATE: estimate(x, y), TARGET_VELOCITY: velocity(-1.0, 0.0)})
        tick(node)
        steps.append(board[CMD_VELOCITY][1])
    assert steps[0] > 0.3 and all(s > 0.3 for s in steps), steps  # left first (its line is to the right), kept
    board.write(**{TARGET_ESTIMATE: estimate(1.0, 1.2), TARGET_VELOCITY: velocity(-1.0, 0.0)})  # clear now
    tick(node)
    assert board[CMD_VELOCITY][1] == 0.0 and node.give_side is None
    board.write(**{TARGET_ESTIMATE: estimate(1.2, 0.05), TARGET_VELOCITY: velocity(-1.0, 0.0)})  # a new pass
    tick(node)
    assert board[CMD_VELOCITY][1] < -0.3, "a new pass chooses its side afresh"


@pytest.mark.parametrize(("xy", "vxy"), [
    ((1.2, 1.0), (-1.0, 0.0)),  # its line passes 1 m to the side: clear
    ((1.2, 0.0), (1.0, 0.0)),  # walking away
    ((1.2, 0.0), (-0.2, 0.0)),  # hardly moving
    ((5.0, 0.0), (-1.0, 0.0)),  # it would get there in 5 s: later than the horizon
])
def test_no_step_aside_when_the_target_will_pass_clear(make_ctx, xy, vxy) -> None:
    ctx = make_ctx()
    _, cmd, mode, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(*xy), TARGET_VELOCITY: velocity(*vxy)})
    assert cmd[1] == 0.0 and mode != "giving_way"


def test_give_way_off_for_a_differential_base(make_ctx) -> None:
    ctx = make_ctx({"follow": {"give_way_mps": 0.0}})
    _, cmd, _, _ = follow(ctx, **{TARGET_ESTIMATE: estimate(1.2, -0.2), TARGET_VELOCITY: velocity(-1.0, 0.0)})
    assert cmd[1] == 0.0


def test_a_person_is_followed_as_far_as_they_fit_in_view(make_ctx) -> None:
    """The test camera: 0.4 m up, 0.05 m ahead, 640x480 at 90 degrees (73.7 degrees vertically). A person 1.75 m
    tall fits from 1.35 / tan(36.87 deg) = 1.8 m of the lens: the standoff is 1.8 + 0.05 + 0.13 (the body's
    near surface to its centre) + 0.1 = 2.08 m; a robot target fits at the configured 1.5 m."""
    person = make_ctx(target_class="person")
    node = Follow("Follow", person)
    assert node.standoff() == pytest.approx(2.08, abs=0.005)
    _, cmd, mode, _ = follow(person, **{TARGET_ESTIMATE: estimate(2.08, 0.0), TARGET_VELOCITY: None})
    assert cmd == pytest.approx((0.0, 0.0, 0.0), abs=1e-3) and mode == "tracking"
    assert Follow("Follow", make_ctx()).standoff() == 1.5
    off = make_ctx({"follow": {"keep_in_view": False}}, target_class="person")
    assert Follow("Follow", off).standoff() == 1.5
