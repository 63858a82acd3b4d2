"""Recovery: GoToLastKnown, Search and HoldLost alone, then the Recover subtree of behaviours.tree.build_recover
(attempts, then hold) and its preemption by the Decide selector when the target is back.

Every stage is timed on the mission clock: the tests set CLOCK by hand, in steps of 0.25 s (binary fractions, so
a stage's time is up on an exact tick). Where the robot must turn or drive, ``drive`` integrates the command
into ROBOT_POSE, as the localiser would report it.
"""

from __future__ import annotations

import math

import numpy as np
import py_trees
import pytest

from behaviours.act import GoToLastKnown, HoldLost, Search, body_frame
from behaviours.context import (
    CLOCK,
    CMD_VELOCITY,
    FRAME_LAST_GOOD_T,
    LOCALISATION_OK,
    MAP_GRID,
    MODE,
    ROBOT_POSE,
    TARGET_BOX,
    TARGET_ESTIMATE,
    TARGET_EVER_SEEN,
    TARGET_LAST_KNOWN,
    TARGET_LAST_VELOCITY,
    TARGET_STATUS,
)
from behaviours.tree import build_mission_tree, build_recover
from tests.behaviours.conftest import Board, tick
from tests.grids import free_grid, occupy

Status = py_trees.common.Status
DT = 0.25
STOP = (0.0, 0.0, 0.0)


def drive(board: Board, dt: float) -> None:
    """Move the robot by this tick's command for ``dt`` (body frame: x forward, yaw rate about z)."""
    x, y, th = (float(v) for v in board[ROBOT_POSE])
    vx, _, wz = board[CMD_VELOCITY]
    th = th + wz * dt
    board[ROBOT_POSE] = np.array([x + vx * math.cos(th) * dt, y + vx * math.sin(th) * dt,
                                  (th + math.pi) % (2 * math.pi) - math.pi])


def lost_board(ctx, last_known=(5.0, 0.0), pose=(0.0, 0.0, 0.0)) -> Board:
    """The target was seen, is not now; the last measured position on the board; frames and localisation fine."""
    board = Board(ctx)
    board.write(**{TARGET_EVER_SEEN: True, TARGET_BOX: None, TARGET_ESTIMATE: None, LOCALISATION_OK: True,
                   TARGET_LAST_KNOWN: (np.array(last_known, dtype=float), 0.0), ROBOT_POSE: np.array(pose, float)})
    return board


def at(board: Board, t: float) -> None:
    board.write(**{CLOCK: t, FRAME_LAST_GOOD_T: t})


# ------------------------------------------------------------------------------------------------ GoToLastKnown
def test_go_to_last_known_drives_toward_it_and_faces_it(make_ctx) -> None:
    ctx = make_ctx()
    f = ctx.config.follow
    node = GoToLastKnown("GoToLastKnown", ctx)
    board = lost_board(ctx, last_known=(3.0, 0.0))
    at(board, 0.0)
    assert tick(node) == Status.RUNNING
    assert board[MODE] == "going_to_last_known" and board[CMD_VELOCITY] == (ctx.config.recovery.max_speed_mps, 0.0, 0.0)
    assert node.feedback_message == "3.00 m to the last known position"
    board[TARGET_LAST_KNOWN] = (np.array([0.0, 3.0]), 0.0)  # to the left: turn first, no speed yet
    assert tick(node) == Status.RUNNING
    vx, vy, wz = board[CMD_VELOCITY]
    assert vx == pytest.approx(0.0, abs=1e-9) and vy == 0.0 and wz == pytest.approx(f.max_yaw_rate_rps)
    board[TARGET_LAST_KNOWN] = (np.array([1.0, 0.0]), 0.0)  # near: slows down toward arrive_m
    assert tick(node) == Status.RUNNING
    assert board[CMD_VELOCITY] == pytest.approx((0.6 * (1.0 - 0.7) + 0.1, 0.0, 0.0))


def test_go_to_last_known_succeeds_on_arrival_within_arrive_m(make_ctx) -> None:
    ctx = make_ctx({"recovery": {"arrive_m": 0.5}})
    node = GoToLastKnown("GoToLastKnown", ctx)
    board = lost_board(ctx, last_known=(3.0, 0.0), pose=(2.25, 0.0, 0.0))
    at(board, 0.0)
    assert tick(node) == Status.RUNNING  # 0.75 m
    board.write(**{CMD_VELOCITY: STOP, MODE: "x", ROBOT_POSE: np.array([2.5, 0.0, 0.0])})  # exactly arrive_m
    assert tick(node) == Status.SUCCESS and node.feedback_message == "arrived"
    assert board[CMD_VELOCITY] == STOP and board[MODE] == "x"  # nothing written on arrival


def test_go_to_last_known_drives_there_and_arrives(make_ctx) -> None:
    ctx = make_ctx()
    node = GoToLastKnown("GoToLastKnown", ctx)
    board = lost_board(ctx, last_known=(2.0, 1.5))
    t = 0.0
    while True:
        at(board, t)
        if tick(node) != Status.RUNNING:
            break
        drive(board, 0.1)
        t += 0.125
    assert node.status == Status.SUCCESS and node.feedback_message == "arrived"
    assert t < ctx.config.recovery.go_to_last_known_s
    rng, bearing = body_frame(board[ROBOT_POSE], (2.0, 1.5))
    assert 0.6 < rng <= 0.7 and abs(bearing) < 0.1  # stopped short of it, facing it


def test_go_to_last_known_times_out_on_the_mission_clock(make_ctx) -> None:
    ctx = make_ctx()
    assert ctx.config.recovery.go_to_last_known_s == 8.0
    node = GoToLastKnown("GoToLastKnown", ctx)
    board = lost_board(ctx, last_known=(5.0, 0.0))
    for t in np.arange(100.0, 108.0 + DT / 2, DT):  # its clock starts at its first tick
        at(board, float(t))
        assert tick(node) == Status.RUNNING, t
    at(board, 108.25)
    assert tick(node) == Status.SUCCESS and node.feedback_message == "timed out"


def test_go_to_last_known_without_a_last_known_position_is_done(make_ctx) -> None:
    ctx = make_ctx()
    node = GoToLastKnown("GoToLastKnown", ctx)
    board = lost_board(ctx)
    board[TARGET_LAST_KNOWN] = None
    at(board, 0.0)
    assert tick(node) == Status.SUCCESS and board[MODE] is None


def test_a_last_known_position_on_an_occupied_cell_moves_the_goal_to_free_floor(make_ctx) -> None:
    ctx = make_ctx({"recovery": {"plan": False}})  # straight at the goal (the path round the box: below)
    grid = occupy(free_grid(), 2.5, -1.5, 3.5, 1.5)  # a 1 m x 3 m box; the target was measured on its face
    last = np.array([3.0, 0.0])
    assert grid.is_occupied(last)
    goal = grid.nearest_free(last, max_radius_m=1.0, clearance_m=0.2)
    assert goal is not None and np.linalg.norm(goal - last) > 0.7
    node = GoToLastKnown("GoToLastKnown", ctx)
    board = lost_board(ctx, last_known=tuple(last), pose=(3.0, -2.5, math.pi / 2))  # south of the box, facing it
    board[MAP_GRID] = grid
    at(board, 0.0)
    assert tick(node) == Status.RUNNING
    rng, bearing = body_frame(board[ROBOT_POSE], goal)
    f = ctx.config.follow
    expected_wz = float(np.clip(f.k_yaw * bearing, -f.max_yaw_rate_rps, f.max_yaw_rate_rps))
    # turns to the free floor beside the box, not at the measured point straight ahead (which would be wz 0)
    assert board[CMD_VELOCITY][2] == pytest.approx(expected_wz) and abs(expected_wz) > 0.3
    assert node.feedback_message == f"{rng:.2f} m to the last known position"
    # within arrive_m of the free goal (but not of the measured point): arrived
    board[ROBOT_POSE] = np.array([goal[0], goal[1] - 0.6, math.pi / 2])
    assert np.linalg.norm(board[ROBOT_POSE][:2] - last) > 0.9
    assert tick(node) == Status.SUCCESS and node.feedback_message == "arrived"


def test_a_free_last_known_position_is_the_goal(make_ctx) -> None:
    ctx = make_ctx()
    node = GoToLastKnown("GoToLastKnown", ctx)
    board = lost_board(ctx, last_known=(3.0, 0.0), pose=(3.0, -2.0, math.pi / 2))
    board[MAP_GRID] = occupy(free_grid(), -4.0, 3.0, -3.0, 4.0)  # a wall elsewhere
    at(board, 0.0)
    assert tick(node) == Status.RUNNING
    assert board[CMD_VELOCITY] == pytest.approx((ctx.config.recovery.max_speed_mps, 0.0, 0.0), abs=1e-9)
    assert node.feedback_message == "2.00 m to the last known position"


WALKING = (np.array([0.5, 0.0]), 1e-4 * np.eye(2))  # 0.5 m/s along +x, known to 1 cm/s


def test_go_to_last_known_drives_to_where_a_walking_target_should_be_by_now(make_ctx) -> None:
    ctx = make_ctx({"recovery": {"plan": False}})
    node = GoToLastKnown("GoToLastKnown", ctx)
    board = lost_board(ctx, last_known=(3.0, 0.0), pose=(0.0, -2.0, 0.0))
    board[TARGET_LAST_VELOCITY] = WALKING
    for t, goal in ((1.0, (3.5, 0.0)), (2.0, (4.0, 0.0)), (10.0, (4.5, 0.0))):  # carried on for predict_s (3 s)
        at(board, t)
        node.t0 = t  # the stage's own time-out is not what this test is about
        assert tick(node) == Status.RUNNING
        rng, bearing = body_frame(board[ROBOT_POSE], goal)
        f = ctx.config.follow
        assert board[CMD_VELOCITY][2] == pytest.approx(float(np.clip(f.k_yaw * bearing, -f.max_yaw_rate_rps,
                                                                     f.max_yaw_rate_rps)))
        assert node.feedback_message == f"{rng:.2f} m to where it was heading"


def test_a_standing_target_or_no_prediction_keeps_the_last_known_position(make_ctx) -> None:
    for settings, velocity in (({}, (np.array([0.02, 0.0]), 1e-4 * np.eye(2))),
                               ({"recovery": {"predict_s": 0.0}}, WALKING)):
        ctx = make_ctx(settings)
        node = GoToLastKnown("GoToLastKnown", ctx)
        board = lost_board(ctx, last_known=(3.0, 0.0))
        board[TARGET_LAST_VELOCITY] = velocity
        board[MAP_GRID] = None
        at(board, 2.0)
        assert tick(node) == Status.RUNNING and node.feedback_message == "3.00 m to the last known position"


def test_the_prediction_stops_short_of_a_wall_on_the_map(make_ctx) -> None:
    ctx = make_ctx({"recovery": {"plan": False}})
    node = GoToLastKnown("GoToLastKnown", ctx)
    board = lost_board(ctx, last_known=(3.0, 0.0), pose=(0.0, 0.0, 0.0))
    board[TARGET_LAST_VELOCITY] = WALKING
    board[MAP_GRID] = occupy(free_grid(), 3.8, -2.0, 4.2, 2.0)  # a wall across its way, 0.8 m on
    at(board, 3.0)  # carried on 1.5 m: through the wall
    assert tick(node) == Status.RUNNING
    rng = float(node.feedback_message.split(" m ")[0])
    assert 3.4 <= rng <= 3.65 and node.feedback_message.endswith("where it was heading")  # 0.25 m before it


# ------------------------------------------------------------------------------------------------ Search
def sweep(board: Board, node, dt: float = 0.05, t0: float = 0.0, limit: int = 2000):
    """Tick and turn by the commanded yaw rate until the search ends: [(t, wz, turned so far)], status."""
    out, turned, t = [], 0.0, t0
    for _ in range(limit):
        at(board, t)
        if tick(node) != Status.RUNNING:
            return out, node.status, t
        wz = board[CMD_VELOCITY][2]
        assert board[MODE] == "searching" and board[CMD_VELOCITY][:2] == (0.0, 0.0)
        out.append((t, wz, turned))
        drive(board, dt)
        turned += wz * dt
        t += dt
    raise AssertionError("the search never ended")


def tick_at(board: Board, node, t: float) -> py_trees.common.Status:
    at(board, t)
    return tick(node)


def signs(samples) -> list[float]:
    s = [math.copysign(1.0, wz) for _, wz, _ in samples]
    return [v for i, v in enumerate(s) if i == 0 or v != s[i - 1]]


def test_search_turns_left_then_right_then_sweeps_all_round(make_ctx) -> None:
    ctx = make_ctx()
    r = ctx.config.recovery
    node = Search("Search", ctx)
    # heading near +pi: the sweep crosses the wrap; the last known position straight ahead: left first
    board = lost_board(ctx, last_known=(-3.0, 2.5), pose=(1.0, 2.0, 3.0))
    board[MAP_GRID] = None
    samples, status, t = sweep(board, node)
    assert status == Status.FAILURE and node.feedback_message == "searched all round"
    assert t <= r.search_s  # done by sweeping, not by the time-out
    assert signs(samples) == [1.0, -1.0, 1.0]
    assert all(abs(wz) == r.search_yaw_rate_rps for _, wz, _ in samples)
    a = math.radians(r.search_angle_deg)
    turned = [x for _, _, x in samples]
    assert max(turned[: len(turned) // 3]) == pytest.approx(a, abs=0.07)  # left by the search angle
    assert min(turned) == pytest.approx(-a, abs=0.07)  # right past the start by as much
    assert turned[-1] == pytest.approx(2 * math.pi - a, abs=0.07)  # then all round


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_search_first_faces_a_target_that_walked_past_the_robot(make_ctx, side: float) -> None:
    """Last measured 1 m to the side, walking on behind the robot: where it should be now is some 150 degrees
    round. The first turn goes as far as faces that, then the sweep goes on round the same way: turning back by
    the search angle would look where it is not."""
    ctx = make_ctx()
    r = ctx.config.recovery
    node = Search("Search", ctx)
    board = lost_board(ctx, last_known=(0.0, side * 1.0))
    board[MAP_GRID] = None
    board[TARGET_LAST_VELOCITY] = (np.array([-1.2, 0.0]), np.eye(2) * 0.01)
    at(board, 1.5)  # lost at t 0, 1.5 s ago: 1.8 m on behind
    expected = math.atan2(side * 1.0, -1.8)
    turned, t, phases = 0.0, 1.5, {}
    while tick_at(board, node, t) == Status.RUNNING:
        phases.setdefault(node.feedback_message, turned)  # how far it had turned when each phase began
        wz = board[CMD_VELOCITY][2]
        assert math.copysign(1.0, wz) == side, "one way all along"
        drive(board, 0.05)
        turned += wz * 0.05
        t += 0.05
    first = "left" if side > 0 else "right"
    assert list(phases) == [first + " (where it was heading)", "wide sweep (where it was heading)"]
    assert phases["wide sweep (where it was heading)"] == pytest.approx(expected, abs=0.07)  # faced it first
    assert turned == pytest.approx(side * (abs(expected) + 2 * math.pi - math.radians(r.search_angle_deg)), abs=0.07)
    assert node.feedback_message == "searched all round" and t - 1.5 <= r.search_s


def test_search_feedback_names_each_phase(make_ctx) -> None:
    ctx = make_ctx()
    node = Search("Search", ctx)
    board = lost_board(ctx)
    seen = []
    t = 0.0
    while tick_at(board, node, t) == Status.RUNNING:
        if not seen or seen[-1] != node.feedback_message:
            seen.append(node.feedback_message)
        drive(board, 0.05)
        t += 0.05
    assert seen == ["left", "right", "wide sweep"]


def test_search_turns_first_away_from_a_wall_on_the_map(make_ctx) -> None:
    ctx = make_ctx()
    node = Search("Search", ctx)
    board = lost_board(ctx)
    # the left sweep (60 degrees) would face a wall 0.5 m away; the map's reach is map.search_clearance_m (1 m)
    board[MAP_GRID] = occupy(free_grid(), 0.1, 0.4, 0.7, 1.0)
    assert tick_at(board, node, 0.0) == Status.RUNNING
    assert board[CMD_VELOCITY][2] < 0 and node.feedback_message == "right (wall on the left)"
    samples, status, _ = sweep(board, node, t0=0.05)
    assert status == Status.FAILURE and signs(samples) == [-1.0, 1.0, -1.0]
    turned = [x for _, _, x in samples]
    assert min(turned[: len(turned) // 3]) == pytest.approx(-math.radians(60), abs=0.07)  # right by the angle
    assert max(turned) == pytest.approx(math.radians(60), abs=0.07)  # left past the start by as much
    assert turned[-1] == pytest.approx(-(2 * math.pi - math.radians(60)), abs=0.07)  # all round, to the right


@pytest.mark.parametrize("walls", [[(0.4, -1.0, 0.7, -0.4)], [(0.1, 0.4, 0.7, 1.0), (0.4, -1.0, 0.7, -0.4)], []])
def test_search_turns_left_first_unless_only_the_left_is_walled(make_ctx, walls) -> None:
    ctx = make_ctx()
    node = Search("Search", ctx)
    board = lost_board(ctx)
    grid = free_grid()
    for w in walls:
        occupy(grid, *w)
    board[MAP_GRID] = grid
    assert tick_at(board, node, 0.0) == Status.RUNNING
    assert board[CMD_VELOCITY] == (0.0, 0.0, ctx.config.recovery.search_yaw_rate_rps)
    assert node.feedback_message == "left"


@pytest.mark.parametrize("last, velocity, first, why", [
    ((3.0, 0.0), (np.array([0.0, -0.6]), 1e-4 * np.eye(2)), -1.0, " (where it was heading)"),  # walked off right
    ((3.0, 0.0), (np.array([0.0, 0.6]), 1e-4 * np.eye(2)), 1.0, " (where it was heading)"),
    ((2.0, -2.0), None, -1.0, " (toward the last known position)"),
    ((2.0, 2.0), None, 1.0, " (toward the last known position)"),
    ((3.0, 0.05), None, 1.0, ""),  # straight ahead: left, as without
])
def test_search_turns_first_to_the_side_where_the_target_should_be(make_ctx, last, velocity, first, why) -> None:
    ctx = make_ctx()
    node = Search("Search", ctx)
    board = lost_board(ctx, last_known=last)
    board[TARGET_LAST_VELOCITY] = velocity
    board[MAP_GRID] = None
    assert tick_at(board, node, 2.0) == Status.RUNNING
    assert board[CMD_VELOCITY] == (0.0, 0.0, first * ctx.config.recovery.search_yaw_rate_rps)
    assert node.feedback_message == ("left" if first > 0 else "right") + why
    samples, status, _ = sweep(board, node, t0=2.05)
    assert status == Status.FAILURE and signs(samples) == [first, -first, first]


def test_a_wall_on_the_side_where_the_target_should_be_turns_the_search_the_other_way_first(make_ctx) -> None:
    ctx = make_ctx()
    node = Search("Search", ctx)
    board = lost_board(ctx, last_known=(3.0, 0.0))
    board[TARGET_LAST_VELOCITY] = (np.array([0.0, -0.6]), 1e-4 * np.eye(2))
    board[MAP_GRID] = occupy(free_grid(), 0.4, -1.0, 0.7, -0.4)  # the right sweep would face it
    assert tick_at(board, node, 2.0) == Status.RUNNING
    assert board[CMD_VELOCITY][2] > 0 and node.feedback_message == "left (wall on the right)"


def test_search_fails_when_its_time_is_up(make_ctx) -> None:
    ctx = make_ctx()
    assert ctx.config.recovery.search_s == 14.0
    node = Search("Search", ctx)
    board = lost_board(ctx)  # the robot does not turn (held by something): only the clock ends it
    for t in np.arange(50.0, 64.0 + DT / 2, DT):
        assert tick_at(board, node, float(t)) == Status.RUNNING, t
        assert board[MODE] == "searching"
    assert tick_at(board, node, 64.25) == Status.FAILURE and node.feedback_message == "search timed out"


# ------------------------------------------------------------------------------------------------ HoldLost
def test_hold_lost_turns_in_place_reports_lost_and_counts_the_loss_once(make_ctx) -> None:
    ctx = make_ctx()
    node = HoldLost("HoldLost", ctx)
    board = lost_board(ctx)
    board.write(**{CMD_VELOCITY: (0.3, 0.0, 0.5), TARGET_STATUS: "coasting"})
    for k in range(5):
        at(board, k * DT)
        assert tick(node) == Status.RUNNING
        assert board[MODE] == "lost" and board[TARGET_STATUS] == "lost"
        assert board[CMD_VELOCITY] == (0.0, 0.0, ctx.config.recovery.lost_yaw_rps), "turning in place, watching"
    assert ctx.counters.lost_events == 1 and ctx.config.recovery.lost_yaw_rps > 0.0
    node.stop(Status.INVALID)  # preempted (the target came back), then lost again
    assert tick(node) == Status.RUNNING and ctx.counters.lost_events == 2


def test_hold_lost_holds_still_with_no_lost_turn(make_ctx) -> None:
    ctx = make_ctx({"recovery": {"lost_yaw_rps": 0.0}})
    node = HoldLost("HoldLost", ctx)
    board = lost_board(ctx)
    at(board, 0.0)
    assert tick(node) == Status.RUNNING
    assert board[CMD_VELOCITY] == STOP and node.feedback_message == "target lost; holding still"


# ------------------------------------------------------------------------------------------------ Recover
def run(node, board: Board, t0: float, t1: float, dt: float = DT, move: bool = False):
    """Tick from t0 to t1 inclusive: [(t, status, mode, recovery attempts so far)]."""
    out = []
    for t in np.arange(t0, t1 + dt / 2, dt):
        at(board, float(t))
        out.append((float(t), tick(node), board[MODE], board.ctx.counters.recovery_attempts))
        if move:
            drive(board, dt)
    return out


def first(log, mode: str) -> float:
    return next(e[0] for e in log if e[2] == mode)


def collapsed(log) -> list[str]:
    modes = [e[2] for e in log]
    return [m for i, m in enumerate(modes) if i == 0 or m != modes[i - 1]]


def test_recover_does_nothing_for_a_target_never_seen(make_ctx) -> None:
    ctx = make_ctx()
    node = build_recover(ctx)
    board = lost_board(ctx)
    board[TARGET_EVER_SEEN] = False
    at(board, 0.0)
    assert tick(node) == Status.FAILURE
    assert board[MODE] is None and ctx.counters.recovery_attempts == 0


def test_recover_one_attempt_goes_to_last_known_then_searches_then_holds(make_ctx) -> None:
    ctx = make_ctx()
    assert ctx.config.recovery.attempts == 1
    node = build_recover(ctx)
    board = lost_board(ctx, last_known=(5.0, 0.0))  # the robot is held where it is: every stage times out
    log = run(node, board, 0.0, 30.0)
    assert collapsed(log) == ["going_to_last_known", "searching", "lost"]
    assert first(log, "searching") == 8.25  # go_to_last_known_s (8) after its start, then past it
    assert first(log, "lost") == 22.5  # search_s (14) after the search began
    assert all(e[1] == Status.RUNNING for e in log)  # HoldLost runs until the target is back
    assert ctx.counters.recovery_attempts == 1 and ctx.counters.lost_events == 1
    assert board[CMD_VELOCITY] == (0.0, 0.0, ctx.config.recovery.lost_yaw_rps) and board[TARGET_STATUS] == "lost"


def test_recover_drives_to_last_known_arrives_sweeps_and_holds(make_ctx) -> None:
    ctx = make_ctx()
    node = build_recover(ctx)
    board = lost_board(ctx, last_known=(3.0, 1.0))
    log = run(node, board, 0.0, 30.0, dt=0.05, move=True)
    assert collapsed(log) == ["going_to_last_known", "searching", "lost"]
    assert first(log, "searching") < 8.0  # arrived, not timed out
    assert first(log, "lost") - first(log, "searching") <= 14.0  # swept all round, not timed out
    x, y, _ = board[ROBOT_POSE]
    assert math.hypot(3.0 - x, 1.0 - y) <= 0.75
    assert ctx.counters.recovery_attempts == 1 and ctx.counters.lost_events == 1


def test_recover_three_attempts_before_holding(make_ctx) -> None:
    ctx = make_ctx({"recovery": {"attempts": 3}})
    node = build_recover(ctx)
    board = lost_board(ctx)
    log = run(node, board, 0.0, 75.0)
    assert collapsed(log) == ["going_to_last_known", "searching"] * 3 + ["lost"]
    assert ctx.counters.recovery_attempts == 3 and ctx.counters.lost_events == 1
    # each attempt: go (8 s and a tick), search (14 s and a tick); the next begins on the following tick
    starts = [e[0] for i, e in enumerate(log) if e[2] == "going_to_last_known" and (i == 0 or log[i - 1][2] != e[2])]
    assert starts == [0.0, 22.75, 45.5]
    assert first(log, "lost") == 68.0
    attempts = {t: n for t, _, _, n in log}
    assert (attempts[0.0], attempts[22.5], attempts[22.75], attempts[45.25], attempts[45.5], attempts[75.0]) == \
        (1, 1, 2, 2, 3, 3)


def decide(ctx) -> py_trees.behaviour.Behaviour:
    """The Decide selector of the whole mission tree (Watchdog, FollowTarget, Recover, WaitForTarget)."""
    return next(n for n in build_mission_tree(ctx).iterate() if n.name == "Decide")


def see(board: Board, xy=(3.0, 0.0)) -> None:
    board.write(**{TARGET_BOX: (300.0, 200.0, 40.0, 120.0), TARGET_ESTIMATE: (np.array(xy), np.eye(2) * 0.01),
                   TARGET_LAST_KNOWN: (np.array(xy), 0.0)})


def unsee(board: Board) -> None:
    board.write(**{TARGET_BOX: None, TARGET_ESTIMATE: None})


def test_decide_waits_for_a_first_sighting(make_ctx) -> None:
    ctx = make_ctx()
    node = decide(ctx)
    board = lost_board(ctx)
    board[TARGET_EVER_SEEN] = False
    log = run(node, board, 0.0, 2.0)
    assert all(e[1] == Status.SUCCESS and e[2] == "detecting" for e in log)
    assert board[CMD_VELOCITY] == STOP and ctx.counters.recovery_attempts == 0


def test_the_target_back_preempts_recover_and_a_later_loss_starts_from_attempt_one(make_ctx) -> None:
    ctx = make_ctx({"recovery": {"attempts": 2}})
    node = decide(ctx)
    board = lost_board(ctx)
    log = run(node, board, 0.0, 35.0)
    assert collapsed(log) == ["going_to_last_known", "searching", "going_to_last_known", "searching"]
    assert ctx.counters.recovery_attempts == 2  # in the second attempt's search

    see(board)  # the target is back
    at(board, 35.25)
    assert tick(node) == Status.SUCCESS and board[MODE] == "approaching"
    assert node.current_child.name == "FollowTarget"
    recover = next(n for n in node.children if n.name == "Recover")
    assert all(n.status == Status.INVALID for n in recover.iterate())  # every stage reset

    unsee(board)  # and gone again: attempt 1 of 2, from GoToLastKnown, on a fresh clock
    at(board, 36.0)
    assert tick(node) == Status.RUNNING and board[MODE] == "going_to_last_known"
    assert ctx.counters.recovery_attempts == 3
    log = [(36.0, node.status, board[MODE], 3)] + run(node, board, 36.25, 90.0)
    assert first(log, "searching") == 44.25
    assert collapsed(log) == ["going_to_last_known", "searching"] * 2 + ["lost"]
    assert first(log, "lost") == 36.0 + 2 * 22.75 - DT  # two full attempts again
    assert ctx.counters.recovery_attempts == 4 and ctx.counters.lost_events == 1


def test_the_target_back_while_holding_lost_and_lost_again_recovers_again(make_ctx) -> None:
    ctx = make_ctx()
    node = decide(ctx)
    board = lost_board(ctx)
    log = run(node, board, 0.0, 25.0)
    assert collapsed(log)[-1] == "lost" and ctx.counters.lost_events == 1
    see(board)
    at(board, 25.25)
    assert tick(node) == Status.SUCCESS and board[MODE] == "approaching"
    unsee(board)
    log = run(node, board, 25.5, 50.0)
    assert collapsed(log) == ["going_to_last_known", "searching", "lost"]
    assert first(log, "lost") == 25.5 + 22.5
    assert ctx.counters.recovery_attempts == 2 and ctx.counters.lost_events == 2


def test_go_to_last_known_drives_round_a_box_on_the_map_not_into_it(make_ctx) -> None:
    """The last known position lies behind a 1 m x 3 m box: the robot drives round it, never nearer its face than
    its radius, and arrives; without the plan it heads straight for the face."""
    grid = occupy(free_grid(), 1.5, -1.5, 2.5, 1.5)
    goal = (4.0, 0.0)

    def run(plan: bool) -> tuple[float, str, list[str]]:
        ctx = make_ctx({"recovery": {"plan": plan, "go_to_last_known_s": 40.0}})
        node = GoToLastKnown("GoToLastKnown", ctx)
        board = lost_board(ctx, last_known=goal)
        board[MAP_GRID] = grid
        nearest, t, said = math.inf, 0.0, []
        while t < 40.0:
            at(board, t)
            if tick(node) != Status.RUNNING:
                break
            said.append(node.feedback_message)
            drive(board, 0.1)
            x, y = board[ROBOT_POSE][:2]
            nearest = min(nearest, math.hypot(max(1.5 - x, 0.0, x - 2.5), max(-1.5 - y, 0.0, y - 1.5)))
            t += 0.1
            if nearest == 0.0:  # inside the box: stop there
                break
        return nearest, node.feedback_message, said

    nearest, last, said = run(plan=True)
    radius = make_ctx().obstacle_config.robot_radius_m
    assert last == "arrived" and nearest > radius, (nearest, last)
    assert any("round an obstacle" in m for m in said)
    nearest, _, _ = run(plan=False)
    assert nearest < radius  # straight at it: into the box (avoidance would have had to stop it)
