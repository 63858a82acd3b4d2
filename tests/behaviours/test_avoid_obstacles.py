"""AvoidObstacles alone: a filter on the command chosen this tick, over a FreeSpace built by free_space_from_depth
from a synthetic z-depth image (a flat wall facing the camera at a known depth, across the whole view or half of
it), and over the obstacle memory (OBSTACLE_MEMORY) for what is out of view.

The camera (tests/behaviours/conftest.py) is level, 0.05 m ahead of the robot centre and 0.4 m up, so a wall at
z-depth D stands D + 0.05 m ahead of the centre. With the defaults (robot radius 0.19 m, danger_m 0.2, slow_m
0.25) the escalation starts for a wall up to 0.39 m ahead of the centre (D <= 0.34) and the steering band reaches
0.64 m (D <= 0.59); beyond, the chosen 0.4 m/s is kept while the robot can stop in the room it has (reaction_s
0.25, brake_decel_mps2 1.0: 0.4 m/s needs 0.38 m from its edge, 0.57 m from its centre).
"""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest

from behaviours.act import AvoidObstacles
from behaviours.context import (
    AVOID_STAGE,
    CLOCK,
    CMD_VELOCITY,
    FREE_SPACE,
    MAP_GRID,
    MODE,
    OBSTACLE_MEMORY,
    ROBOT_POSE,
)
from perception.avoidance import ADJUST, BACK_OFF, CLEAR, OTHER_SIDE, SLOW, STEER, STOP, safe_speed
from perception.obstacles import FreeSpace, ObstacleMemory, free_space_from_depth
from tests.behaviours.conftest import Board, tick
from tests.grids import free_grid, occupy

Status = py_trees.common.Status
CHOSEN = (0.4, 0.0, 0.0)  # what Decide chose this tick (driving straight forward)
TURNING = (0.4, 0.0, 0.4)  # ... or on an arc to the left, 1 m in radius
OPEN = 5.0  # a wall beyond max_range_m (4 m): seen, and free
STOP_AT, SLOW_AT = 0.39, 0.64  # from the robot centre (module doc)


def free_space(ctx, left: float, right: float | None = None) -> FreeSpace:
    """A wall at z-depth ``left`` over the image's left half and ``right`` over its right half (body frame: the
    left half of the image is the robot's left, positive bearings)."""
    cam = ctx.camera
    depth = np.empty((cam.height, cam.width))
    depth[:, : cam.width // 2] = left
    depth[:, cam.width // 2:] = left if right is None else right
    return free_space_from_depth(depth, cam, ctx.obstacle_config)


def board_for(ctx, free: FreeSpace | None, t: float = 0.0, pose=(0.0, 0.0, 0.0)) -> Board:
    board = Board(ctx)
    board.write(**{FREE_SPACE: free, CLOCK: t, ROBOT_POSE: np.array(pose, dtype=float)})
    return board


def choose(board: Board, cmd=CHOSEN, mode: str = "approaching") -> None:
    """What Decide writes every tick before the filter."""
    board.write(**{CMD_VELOCITY: cmd, MODE: mode})


def filtered(node, board: Board, cmd=CHOSEN, mode: str = "approaching", t: float | None = None):
    if t is not None:
        board[CLOCK] = t
    choose(board, cmd, mode)
    status = tick(node)
    return status, board[CMD_VELOCITY], board[MODE], board[AVOID_STAGE]


def test_the_synthetic_walls_are_where_they_were_put(make_ctx) -> None:
    ctx = make_ctx()
    a = ctx.config.avoid
    assert (a.danger_m, a.slow_m, ctx.obstacle_config.robot_radius_m) == (0.2, 0.25, 0.19)
    node = AvoidObstacles("AvoidObstacles", ctx)
    stop, slow = node.reach(free_space(ctx, OPEN))
    assert (stop, slow) == (pytest.approx(STOP_AT), pytest.approx(SLOW_AT))
    wall = free_space(ctx, 0.5)
    assert wall.nearest(-0.05, 0.05) == pytest.approx(0.55, abs=0.01)
    assert node.ahead(wall, *CHOSEN[::2], 2.0) == pytest.approx(0.55, abs=0.01)
    assert node.ahead(free_space(ctx, 0.3), *CHOSEN[::2], 2.0) == pytest.approx(0.35, abs=0.01)
    open_view = free_space(ctx, OPEN)
    assert not open_view.unknown.any() and np.isinf(open_view.ranges_m).all()


# ------------------------------------------------------------------------------------------------ clear
@pytest.mark.parametrize("depth", [OPEN, 2.0, 1.1])
def test_a_clear_corridor_lets_the_command_pass_unchanged(make_ctx, depth: float) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, depth))
    status, cmd, mode, stage = filtered(node, board)
    assert status == Status.SUCCESS
    assert cmd == CHOSEN and mode == "approaching" and stage == CLEAR


def test_without_a_free_space_map_nothing_is_filtered(make_ctx) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, None)
    assert filtered(node, board) == (Status.SUCCESS, CHOSEN, "approaching", CLEAR)


@pytest.mark.parametrize("cmd", [(0.0, 0.0, 0.0), (0.02, 0.0, 0.5), (-0.3, 0.0, 0.0), (0.0, 0.0, -1.2)])
@pytest.mark.parametrize("depth", [0.3, 0.8])
def test_not_driving_forward_nothing_is_filtered(make_ctx, cmd, depth: float) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, depth))
    assert filtered(node, board, cmd=cmd, mode="tracking") == (Status.SUCCESS, cmd, "tracking", CLEAR)
    assert not node.escalation.active


# ------------------------------------------------------------------------------------------------ steer
@pytest.mark.parametrize(("left", "right", "turn"), [(3.0, 0.5, 1.0), (0.5, 3.0, -1.0)])
def test_blocked_within_slow_m_slows_and_steers_toward_free_space(make_ctx, left, right, turn: float) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    free = free_space(ctx, left, right)
    board = board_for(ctx, free)
    status, (vx, vy, wz), mode, stage = filtered(node, board)
    assert status == Status.SUCCESS
    assert mode == "avoiding" and stage == STEER
    # slowed by how far into the steering band the wall is: (0.55 - 0.39) / 0.25 of the speed
    assert vx == pytest.approx(CHOSEN[0] * (0.55 - STOP_AT) / (SLOW_AT - STOP_AT), abs=0.02) and vy == 0.0
    best = free.best_heading(0.0, SLOW_AT)
    assert best is not None and np.sign(best) == turn
    assert wz == pytest.approx(2.0 * best) and np.sign(wz) == turn  # toward the open half
    assert "slowing, turning " + ("left" if turn > 0 else "right") in node.feedback_message
    assert not node.escalation.active


def test_steer_keeps_at_least_a_fifth_of_the_speed(make_ctx) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, 3.0, 0.38))  # 0.43 m ahead: just beyond the escalation's 0.39
    _, (vx, _, wz), mode, stage = filtered(node, board)
    assert (mode, stage) == ("avoiding", STEER)
    assert vx == pytest.approx(0.2 * CHOSEN[0]) and wz > 0


def test_steer_with_no_free_heading_in_view_turns_to_the_escalations_side(make_ctx) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    free = free_space(ctx, 0.5)  # a wall across the whole view, 0.55 m ahead
    assert free.best_heading(0.0, SLOW_AT) is None
    board = board_for(ctx, free)
    _, (vx, _, wz), mode, stage = filtered(node, board)
    assert (mode, stage) == ("avoiding", STEER)
    assert 0.0 < vx < CHOSEN[0] and wz == pytest.approx(0.9 * node.escalation.side)


# ------------------------------------------------------------------------------------------------ escalation
AVOID = {"avoid": {"stop_s": 0.5, "back_off_s": 1.25}}  # binary fractions: stages change on exact ticks
T0, DT = 10.0, 0.125


@pytest.mark.parametrize(("left", "right", "side"), [(3.0, 0.3, 1.0), (0.3, 3.0, -1.0)])
def test_blocked_within_the_stopping_distance_stops_backs_off_turns_to_the_roomier_side_then_clears(
        make_ctx, left: float, right: float, side: float) -> None:
    ctx = make_ctx(AVOID)
    a = ctx.config.avoid
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, left, right), t=T0)  # 0.35 m ahead, and it stays there
    expected = [(STOP, (0.0, 0.0, 0.0))] * 4 + [(BACK_OFF, (-a.back_off_speed_mps, 0.0, 0.0))] * 10 \
        + [(OTHER_SIDE, (0.0, 0.0, 0.9 * side))] * 10
    seen = []
    for k, (stage, cmd) in enumerate(expected):
        t = T0 + k * DT
        # Decide's choice changes under it: the escalation owns the command while the way is blocked
        chosen = CHOSEN if k % 2 == 0 else TURNING
        status, got, mode, got_stage = filtered(node, board, cmd=chosen, t=t)
        assert status == Status.SUCCESS
        assert (got_stage, got, mode) == (stage, cmd, "avoiding"), t
        assert node.feedback_message == f"avoiding: {stage.replace('_', ' ')}"
        seen.append(got_stage)
    assert seen.index(BACK_OFF) * DT == a.stop_s and (seen.index(OTHER_SIDE) - seen.index(BACK_OFF)) * DT == \
        a.back_off_s
    # turned away, the wall leaves the view: the escalation is over at once, and the chosen command passes
    board[FREE_SPACE] = free_space(ctx, OPEN)
    status, cmd, mode, stage = filtered(node, board, t=T0 + len(expected) * DT)
    assert (status, cmd, mode, stage) == (Status.SUCCESS, CHOSEN, "approaching", CLEAR)
    assert not node.escalation.active


def test_a_stop_ends_as_soon_as_the_path_is_clear_again(make_ctx) -> None:
    """Someone stepped across the path 0.35 m ahead and walked on: no back-off from a free corridor."""
    ctx = make_ctx(AVOID)
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, 0.3), t=T0)
    assert filtered(node, board)[1:] == ((0.0, 0.0, 0.0), "avoiding", STOP)
    board[FREE_SPACE] = free_space(ctx, OPEN)
    assert filtered(node, board, t=T0 + DT) == (Status.SUCCESS, CHOSEN, "approaching", CLEAR)


def test_a_back_off_ends_once_the_path_is_clear_to_the_slowing_distance(make_ctx) -> None:
    ctx = make_ctx(AVOID)
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, 0.3), t=T0)
    filtered(node, board)
    assert filtered(node, board, t=T0 + 0.5)[3] == BACK_OFF
    board[FREE_SPACE] = free_space(ctx, 0.45)  # backed off to 0.5 m: beyond the stop, inside the steering band
    assert filtered(node, board, t=T0 + 0.625)[3] == BACK_OFF, "a margin against stopping again at once"
    board[FREE_SPACE] = free_space(ctx, 0.7)  # 0.75 m: clear of the steering band, room to stop from 0.4 m/s
    assert filtered(node, board, t=T0 + 0.75) == (Status.SUCCESS, CHOSEN, "approaching", CLEAR)


def test_a_wall_still_there_after_the_escalation_starts_it_again(make_ctx) -> None:
    ctx = make_ctx(AVOID)
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, 3.0, 0.3), t=T0)
    for k in range(24):
        filtered(node, board, t=T0 + k * DT)
    assert board[AVOID_STAGE] == OTHER_SIDE
    filtered(node, board, t=T0 + 3.0)  # the escalation is over on this tick
    status, cmd, mode, stage = filtered(node, board, t=T0 + 3.125)
    assert (status, cmd, mode, stage) == (Status.SUCCESS, (0.0, 0.0, 0.0), "avoiding", STOP)
    assert T0 + 3.0 <= node.escalation.since <= T0 + 3.125  # a fresh escalation, with its whole stop ahead


def test_the_tick_the_escalation_ends_does_not_drive_at_a_wall_still_in_danger(make_ctx) -> None:
    ctx = make_ctx(AVOID)
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, 3.0, 0.3), t=T0)
    for k in range(24):
        filtered(node, board, t=T0 + k * DT)
    status, (vx, _, _), mode, stage = filtered(node, board, t=T0 + 3.0)
    assert vx <= 0.0 and mode == "avoiding", (vx, mode, stage)


def test_the_watchdog_stop_wins_over_a_running_escalation(make_ctx) -> None:
    """Frames went stale mid-escalation: the view it backs off on is stale too, so the robot stands still."""
    ctx = make_ctx(AVOID)
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, 0.3), t=T0)
    assert filtered(node, board)[3] == STOP
    assert filtered(node, board, t=T0 + 0.75)[3] == BACK_OFF
    status, cmd, mode, stage = filtered(node, board, cmd=(0.0, 0.0, 0.0), mode="stopped", t=T0 + 1.0)
    assert (status, cmd, mode, stage) == (Status.SUCCESS, (0.0, 0.0, 0.0), "stopped", CLEAR)
    assert not node.escalation.active


def test_the_escalation_survives_from_tick_to_tick_in_the_tree(make_ctx) -> None:
    """py_trees calls initialise() on every tick after a SUCCESS: the escalation must not be reset there."""
    ctx = make_ctx(AVOID)
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, 0.3), t=T0)
    assert filtered(node, board)[3] == STOP
    assert filtered(node, board, t=T0 + 0.25)[3] == STOP
    assert filtered(node, board, t=T0 + 0.5)[1:] == ((-0.15, 0.0, 0.0), "avoiding", BACK_OFF)


# ------------------------------------------------------------------------------------------------ memory
def remember(ctx, points_body, pose=(0.0, 0.0, 0.0), t: float = 0.0) -> ObstacleMemory:
    """Points seen over the memory's persist_s, as a static obstacle is while the robot approaches."""
    memory = ObstacleMemory()
    for dt in (-memory.persist_s, 0.0):
        memory.add(t + dt, np.array(points_body, dtype=float), pose)
    return memory


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (2.0, 1.0, 1.5707963267948966)])
def test_remembered_obstacles_out_of_view_also_block(make_ctx, pose) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    free = free_space(ctx, OPEN)  # the camera sees nothing ahead
    assert free.blind_m > 0.45
    # a low box 0.4 m ahead of the centre, under the camera's view of the floor (blind_m about 0.58 m)
    board = board_for(ctx, free, t=T0, pose=pose)
    board[OBSTACLE_MEMORY] = remember(ctx, [(0.35, 0.0), (0.37, 0.06), (0.35, -0.06)], pose=pose)
    status, cmd, mode, stage = filtered(node, board, t=T0)
    assert status == Status.SUCCESS
    assert (cmd, mode, stage) == ((0.0, 0.0, 0.0), "avoiding", STOP)
    assert node.escalation.active and node.escalation.side == 1.0  # nothing in view on either side: left


BESIDE = [(0.25, 0.26), (0.27, 0.27), (0.24, 0.25)]  # a box 46 degrees left, 0.17 m from the robot's edge


def test_remembered_obstacles_beside_the_view_block_too(make_ctx) -> None:
    ctx = make_ctx({"avoid": {"adjust_yaw_rps": 0.0}})  # no arc adjustment: the box in the margin stops the robot
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, OPEN), t=T0)
    board[OBSTACLE_MEMORY] = remember(ctx, BESIDE)
    assert filtered(node, board)[1:] == ((0.0, 0.0, 0.0), "avoiding", STOP)


@pytest.mark.parametrize("cmd", [CHOSEN, (0.4, 0.0, 0.2)])
def test_a_box_in_the_margin_beside_the_path_bends_the_arc_away_and_keeps_the_mode(make_ctx, cmd) -> None:
    """Straight on, or turning toward it, the robot's margin brushes the box; a little less to the left is clear:
    that arc is driven at the chosen speed, the mode stays, and nothing escalates."""
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, OPEN), t=T0)
    board[OBSTACLE_MEMORY] = remember(ctx, BESIDE)
    status, (vx, vy, wz), mode, stage = filtered(node, board, cmd=cmd, mode="going_to_last_known")
    assert (status, mode, stage, vx, vy) == (Status.SUCCESS, "going_to_last_known", ADJUST, cmd[0], 0.0)
    assert cmd[2] - ctx.config.avoid.adjust_yaw_rps <= wz < cmd[2]  # away from the box, by no more than allowed
    assert node.ahead(board[FREE_SPACE], vx, wz, SLOW_AT) == math.inf  # the arc driven is clear
    assert not node.escalation.active and node.feedback_message.startswith("obstacle by the path: arc adjusted")


def test_following_a_target_the_arc_is_not_adjusted(make_ctx) -> None:
    """Following, the arc keeps the camera on the target: a box in the margin is left to the steering band and
    the escalation, as before, not driven past at the chosen speed."""
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, OPEN), t=T0)
    board[OBSTACLE_MEMORY] = remember(ctx, BESIDE)
    assert filtered(node, board, mode="tracking")[1:] == ((0.0, 0.0, 0.0), "avoiding", STOP)


def test_a_box_straight_ahead_is_not_steered_past_by_a_small_adjustment(make_ctx) -> None:
    """No arc within adjust_yaw_rps clears a box on the robot's line: the escalation stops it as before."""
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, OPEN), t=T0)
    board[OBSTACLE_MEMORY] = remember(ctx, [(0.35, 0.0), (0.37, 0.06), (0.35, -0.06)])
    assert filtered(node, board)[1:] == ((0.0, 0.0, 0.0), "avoiding", STOP)


def test_remembered_obstacles_in_view_are_judged_by_the_current_view(make_ctx) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, OPEN), t=T0)
    # someone stood 0.8 m ahead and walked away: the depth image shows the corridor clear
    board[OBSTACLE_MEMORY] = remember(ctx, [(0.8, 0.0), (0.82, 0.05), (0.8, -0.05)])
    assert filtered(node, board) == (Status.SUCCESS, CHOSEN, "approaching", CLEAR)


def test_an_empty_or_missing_memory_blocks_nothing(make_ctx) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, OPEN))
    board[OBSTACLE_MEMORY] = ObstacleMemory()
    assert filtered(node, board) == (Status.SUCCESS, CHOSEN, "approaching", CLEAR)
    board[OBSTACLE_MEMORY] = None
    assert filtered(node, board) == (Status.SUCCESS, CHOSEN, "approaching", CLEAR)


# ------------------------------------------------------------------------------------------------ depth stream
def slab_depth(ctx, slabs) -> np.ndarray:
    """A z-depth image of the floor and of upright slabs facing the camera, each ``(x, y_right, y_left)`` in the
    body frame (0.8 m tall): what the camera sees of boxes and people standing square to it."""
    cam = ctx.camera
    mx, my, mz = cam.mount_m
    u = (np.arange(cam.width) - cam.cx) / cam.fx  # optical x / z (right)
    v = (np.arange(cam.height) - cam.cy) / cam.fy  # optical y / z (down)
    depth = np.full((cam.height, cam.width), OPEN)
    below = v > 1e-6
    depth[below, :] = np.minimum(depth[below, :], (mz / v[below])[:, None])  # the floor
    for x, y_lo, y_hi in slabs:
        d = x - mx
        if d <= 0.05:
            continue
        y = my - u * d  # body-frame lateral position of each column at that depth
        h = mz - v * d
        cols = (y >= y_lo) & (y <= y_hi)
        rows = (h >= 0.0) & (h <= 0.8)
        block = np.outer(rows, cols)
        depth[block] = np.minimum(depth[block], d)
    return depth


def test_a_scripted_depth_stream_stops_only_for_what_blocks_the_path(make_ctx) -> None:
    """Driving at 0.4 m/s past a box beside the path (its edge 0.32 m from the centreline: outside the robot's
    band of 0.29 m), then a person crossing the path ahead: the robot never stops, backs off or turns away while
    the band is free within its stopping distance, passes the box untouched, and stops for the person."""
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    half = 0.19 + ctx.config.avoid.side_margin_m
    dt, speed = 1 / 15, 0.4
    stages, blocked_ticks = [], []
    for k in range(60):
        t = k * dt
        travelled = speed * min(t, 2.0)  # it has driven 0.8 m by the time the person crosses
        box = (1.4 - travelled, 0.32, 0.8)  # left of the path, from 1.4 m ahead until the robot passes it
        person_y = -1.6 + 1.2 * max(0.0, t - 2.0)  # crossing from the right at 1.2 m/s after 2 s
        person = (1.15 - travelled, person_y - 0.25, person_y + 0.25)  # steps in 0.35 m ahead
        slabs = [s for s in (box, person) if s[0] > 0.1]
        depth = slab_depth(ctx, slabs)
        if k == 0:
            board = board_for(ctx, None, t=t)
        board[FREE_SPACE] = free_space_from_depth(depth, ctx.camera, ctx.obstacle_config)
        _, cmd, mode, stage = filtered(node, board, t=t)
        in_band = [s for s in slabs if s[1] <= half and s[2] >= -half]
        nearest = min((s[0] for s in in_band), default=np.inf)
        stages.append(stage)
        if stage in (STOP, BACK_OFF, OTHER_SIDE):
            blocked_ticks.append(k)
            assert nearest <= SLOW_AT + 0.05, f"t={t:.2f}: {stage} with the path free to {nearest:.2f} m"
        if nearest > SLOW_AT + 0.05:
            assert (cmd, stage) == (CHOSEN, CLEAR), f"t={t:.2f}: the box beside the path changed the command"
        if nearest < STOP_AT - 0.05:
            assert stage in (STOP, BACK_OFF), f"t={t:.2f}: the person {nearest:.2f} m ahead in the path must stop it"
    assert stages[:30] == [CLEAR] * 30, "driving past the box: nothing to avoid"
    assert blocked_ticks and stages[-1] == CLEAR, "it stopped for the person, and went on once they had passed"


def test_a_sideways_step_is_kept_only_with_room_beside_the_robot(make_ctx) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, OPEN), t=T0)
    step_left = (0.0, 0.4, 0.0)
    assert filtered(node, board, cmd=step_left, mode="giving_way")[1] == step_left
    board[OBSTACLE_MEMORY] = remember(ctx, [(0.0, 0.3), (0.05, 0.32), (-0.05, 0.31)])  # a box at its left side
    assert filtered(node, board, cmd=step_left, mode="giving_way")[1] == (0.0, 0.0, 0.0)
    assert node.feedback_message == "no room to step aside"
    step_right = (0.0, -0.4, 0.0)
    assert filtered(node, board, cmd=step_right, mode="giving_way")[1] == step_right, "the other side is free"


# ------------------------------------------------------------------------------------------------ backing
BACKING = (-0.4, 0.0, 0.0)  # Follow backing away from a target walking at the robot


def test_backing_is_left_alone_with_nothing_behind(make_ctx) -> None:
    ctx = make_ctx()
    node = AvoidObstacles("AvoidObstacles", ctx)
    board = board_for(ctx, free_space(ctx, OPEN), t=T0)
    board[OBSTACLE_MEMORY] = remember(ctx, [(0.8, 0.0), (0.82, 0.05)])  # ahead: no matter backing
    board[MAP_GRID] = free_grid()
    assert filtered(node, board, cmd=BACKING, mode="tracking") == (Status.SUCCESS, BACKING, "tracking", CLEAR)


@pytest.mark.parametrize("where", ["memory", "map"])
def test_backing_stops_before_what_the_memory_or_the_map_holds_behind(make_ctx, where) -> None:
    """The camera does not see behind: a box 0.15 m behind the robot's edge (within danger_m), remembered or on the
    map, stops it backing (the mode stays: it is still following); 0.35 m behind, it backs no faster than it can
    stop in the room it has."""
    ctx = make_ctx()
    a = ctx.config.avoid
    radius = ctx.obstacle_config.robot_radius_m
    for gap, expect_stop in ((0.15, True), (0.35, False)):
        node = AvoidObstacles("AvoidObstacles", ctx)
        board = board_for(ctx, free_space(ctx, OPEN), t=T0)
        x = -(radius + gap)
        if where == "memory":
            board[OBSTACLE_MEMORY] = remember(ctx, [(x, -0.05), (x, 0.0), (x, 0.05)])
        else:
            board[MAP_GRID] = occupy(free_grid(), x - 0.1, -0.3, x, 0.3)
        status, (vx, vy, wz), mode, stage = filtered(node, board, cmd=BACKING, mode="tracking")
        assert (status, mode, stage, vy, wz) == (Status.SUCCESS, "tracking", SLOW, 0.0, 0.0)
        room = node.behind(BACKING[0], 0.0, 5.0) - radius
        assert room == pytest.approx(gap, abs=0.11)
        if expect_stop:
            assert vx == 0.0
        else:
            assert -BACKING[0] > -vx > 0.02
            assert -vx == pytest.approx(safe_speed(room, a.reaction_s, a.brake_decel_mps2, a.danger_m))
        assert node.feedback_message.startswith(f"obstacle {room:.2f} m behind")


def test_the_escalation_backs_off_no_further_than_the_room_behind(make_ctx) -> None:
    ctx = make_ctx(AVOID)
    node = AvoidObstacles("AvoidObstacles", ctx)
    radius = ctx.obstacle_config.robot_radius_m
    board = board_for(ctx, free_space(ctx, 0.3), t=T0)  # a wall 0.3 m ahead: stop, then back off
    board[OBSTACLE_MEMORY] = remember(ctx, [(-(radius + 0.15), -0.05), (-(radius + 0.15), 0.05)], t=T0)
    t = T0
    stages = []
    while t < T0 + 1.5:
        _, cmd, _, stage = filtered(node, board, t=t)
        stages.append(stage)
        assert cmd[0] >= 0.0  # never backs toward the box within danger_m behind
        t += DT
    assert BACK_OFF in stages
