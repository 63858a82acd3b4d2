"""The watchdog: Stale (no good frame for frame_timeout_s on the mission clock, or localisation stale) and the
Watchdog branch of the mission tree's Decide selector, which stops the robot ahead of everything else."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest

from behaviours.act import Stale
from behaviours.context import (
    CLOCK,
    CMD_VELOCITY,
    FRAME_LAST_GOOD_T,
    LOCALISATION_OK,
    MODE,
    ROBOT_POSE,
    TARGET_BOX,
    TARGET_ESTIMATE,
    TARGET_EVER_SEEN,
    TARGET_LAST_KNOWN,
)
from behaviours.tree import build_mission_tree
from tests.behaviours.conftest import Board, tick

Status = py_trees.common.Status


def decide(ctx) -> py_trees.behaviour.Behaviour:
    """The Decide selector of the whole mission tree, ticked on its own."""
    return next(n for n in build_mission_tree(ctx).iterate() if n.name == "Decide")


@pytest.mark.parametrize(("last_good", "stale"), [
    (10.0, False), (9.75, False), (9.5, False),  # exactly frame_timeout_s (0.5) old: not yet
    (9.5 - 1e-6, True), (8.0, True)])
def test_stale_after_the_frame_timeout_on_the_mission_clock(make_ctx, last_good: float, stale: bool) -> None:
    ctx = make_ctx()
    assert ctx.config.watchdog.frame_timeout_s == 0.5
    node = Stale("Stale", ctx)
    Board(ctx).write(**{CLOCK: 10.0, FRAME_LAST_GOOD_T: last_good, LOCALISATION_OK: True})
    assert tick(node) == (Status.SUCCESS if stale else Status.FAILURE)
    assert ("no good frame" in node.feedback_message) is stale


def test_stale_timeout_follows_the_config(make_ctx) -> None:
    ctx = make_ctx({"watchdog": {"frame_timeout_s": 2.0}})
    node = Stale("Stale", ctx)
    board = Board(ctx)
    board.write(**{CLOCK: 100.0, FRAME_LAST_GOOD_T: 98.0})
    assert tick(node) == Status.FAILURE
    board[CLOCK] = 100.25
    assert tick(node) == Status.SUCCESS


def test_stale_when_no_frame_was_ever_good(make_ctx) -> None:
    ctx = make_ctx()
    node = Stale("Stale", ctx)
    Board(ctx)[CLOCK] = 0.0
    assert tick(node) == Status.SUCCESS and "no good frame for inf s" in node.feedback_message


@pytest.mark.parametrize(("ok", "stale"), [(False, True), (True, False), (None, False)])
def test_stale_when_localisation_is_not_trustworthy(make_ctx, ok, stale: bool) -> None:
    ctx = make_ctx()
    node = Stale("Stale", ctx)
    board = Board(ctx)
    board.write(**{CLOCK: 5.0, FRAME_LAST_GOOD_T: 5.0})
    if ok is not None:
        board[LOCALISATION_OK] = ok
    assert tick(node) == (Status.SUCCESS if stale else Status.FAILURE)
    assert (node.feedback_message == "localisation stale") is stale


def _seeing_the_target(board: Board) -> None:
    board.write(**{ROBOT_POSE: np.array([0.0, 0.0, 0.0]), TARGET_BOX: (300.0, 200.0, 40.0, 120.0),
                   TARGET_ESTIMATE: (np.array([4.0, 0.0]), np.eye(2) * 0.01), TARGET_EVER_SEEN: True,
                   LOCALISATION_OK: True})


def test_watchdog_branch_stops_the_robot_even_with_the_target_in_sight(make_ctx) -> None:
    ctx = make_ctx()
    node = decide(ctx)
    board = Board(ctx)
    _seeing_the_target(board)
    board.write(**{CLOCK: 1.0, FRAME_LAST_GOOD_T: 1.0})
    assert tick(node) == Status.SUCCESS
    assert board[MODE] == "approaching" and board[CMD_VELOCITY][0] > 0.3  # following it

    board[CLOCK] = 1.75  # no good frame for 0.75 s
    assert tick(node) == Status.SUCCESS
    assert board[MODE] == "stopped" and board[CMD_VELOCITY] == (0.0, 0.0, 0.0)
    assert node.current_child.name == "Watchdog"

    board[FRAME_LAST_GOOD_T] = 1.75  # frames are back
    assert tick(node) == Status.SUCCESS
    assert board[MODE] == "approaching" and node.current_child.name == "FollowTarget"

    board[LOCALISATION_OK] = False
    assert tick(node) == Status.SUCCESS
    assert board[MODE] == "stopped" and board[CMD_VELOCITY] == (0.0, 0.0, 0.0)


def test_watchdog_stops_a_running_recovery_and_recovery_starts_over_after(make_ctx) -> None:
    ctx = make_ctx()
    node = decide(ctx)
    board = Board(ctx)
    board.write(**{ROBOT_POSE: np.array([0.0, 0.0, 0.0]), TARGET_EVER_SEEN: True, LOCALISATION_OK: True,
                   TARGET_LAST_KNOWN: (np.array([5.0, 0.0]), 0.0), CLOCK: 0.0, FRAME_LAST_GOOD_T: 0.0})
    assert tick(node) == Status.RUNNING and board[MODE] == "going_to_last_known"
    assert ctx.counters.recovery_attempts == 1
    board[CLOCK] = 1.0  # frames stopped
    assert tick(node) == Status.SUCCESS and board[MODE] == "stopped" and board[CMD_VELOCITY] == (0.0, 0.0, 0.0)
    board.write(**{CLOCK: 1.25, FRAME_LAST_GOOD_T: 1.25})
    assert tick(node) == Status.RUNNING and board[MODE] == "going_to_last_known"
    assert ctx.counters.recovery_attempts == 2  # the preempted recovery began again
