"""NoTarget: neither tracker nor detector has the target this tick. Waiting before the first sighting, coasting
up to ``target.coast_s`` after TARGET_LAST_SEEN_T, lost after; the box and its source are cleared."""

from __future__ import annotations

import pytest
from py_trees.common import Status

from behaviours.context import CLOCK, TARGET_BOX, TARGET_EVER_SEEN, TARGET_LAST_SEEN_T, TARGET_SOURCE, TARGET_STATUS
from behaviours.perceive import NoTarget
from tests.behaviours.conftest import Board, tick


def _no_target(make_ctx, settings=None, **board):
    ctx = make_ctx(settings)
    node, bb = NoTarget("NoTarget", ctx), Board(ctx)
    bb.write(**{TARGET_BOX: (10.0, 20.0, 30.0, 40.0), TARGET_SOURCE: "tracker"})
    bb.write(**board)
    return ctx, node, bb


def test_waiting_before_the_first_sighting(make_ctx) -> None:
    ctx, node, bb = _no_target(make_ctx, **{CLOCK: 12.0})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_STATUS] == "waiting"
    assert bb[TARGET_BOX] is None and bb[TARGET_SOURCE] is None
    assert "waiting" in node.feedback_message


def test_waiting_ignores_a_stray_last_seen_time(make_ctx) -> None:
    ctx, node, bb = _no_target(make_ctx, **{CLOCK: 12.0, TARGET_EVER_SEEN: False, TARGET_LAST_SEEN_T: 11.9})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_STATUS] == "waiting"


@pytest.mark.parametrize("unseen_s, status", [(0.0, "coasting"), (0.3, "coasting"), (0.5, "coasting"),
                                              (0.7, "lost"), (5.0, "lost")])
def test_coasting_then_lost_on_the_default_horizon(make_ctx, unseen_s, status) -> None:
    ctx, node, bb = _no_target(make_ctx, **{TARGET_EVER_SEEN: True, TARGET_LAST_SEEN_T: 10.0,
                                            CLOCK: 10.0 + unseen_s})
    assert ctx.config.target.coast_s == 0.6
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_STATUS] == status
    assert bb[TARGET_BOX] is None and bb[TARGET_SOURCE] is None
    assert bb[TARGET_LAST_SEEN_T] == 10.0, "NoTarget does not move the last sighting"


def test_the_horizon_itself_still_coasts(make_ctx) -> None:
    ctx, node, bb = _no_target(make_ctx, **{TARGET_EVER_SEEN: True, TARGET_LAST_SEEN_T: 0.0, CLOCK: 0.6})
    tick(node)
    assert bb[TARGET_STATUS] == "coasting"


@pytest.mark.parametrize("coast_s, unseen_s, status", [(2.0, 1.5, "coasting"), (2.0, 2.5, "lost"),
                                                       (0.2, 0.3, "lost"), (0.2, 0.1, "coasting")])
def test_the_horizon_is_target_coast_s(make_ctx, coast_s, unseen_s, status) -> None:
    ctx, node, bb = _no_target(make_ctx, {"target": {"coast_s": coast_s}},
                               **{TARGET_EVER_SEEN: True, TARGET_LAST_SEEN_T: 3.0, CLOCK: 3.0 + unseen_s})
    tick(node)
    assert bb[TARGET_STATUS] == status


def test_a_target_seen_but_never_timed_is_lost(make_ctx) -> None:
    ctx, node, bb = _no_target(make_ctx, **{TARGET_EVER_SEEN: True, CLOCK: 1.0})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_STATUS] == "lost"


def test_ticks_in_a_row_go_from_coasting_to_lost(make_ctx) -> None:
    ctx, node, bb = _no_target(make_ctx, **{TARGET_EVER_SEEN: True, TARGET_LAST_SEEN_T: 2.01})
    statuses = []
    for k in range(1, 16):
        bb[CLOCK] = 2.0 + k / 15
        tick(node)
        statuses.append(bb[TARGET_STATUS])
    assert statuses == ["coasting"] * 9 + ["lost"] * 6  # unseen 0.59 s at the 9th tick, 0.66 s at the 10th
