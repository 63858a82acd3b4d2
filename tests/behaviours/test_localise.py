"""Localise: odometry and IMU predict, marker fixes correct; ROBOT_POSE, ROBOT_COV and LOCALISATION_OK, which
goes False when no fix came for ``watchdog.localisation_timeout_s`` and the pose has grown uncertain."""

from __future__ import annotations

import numpy as np
import pytest
from py_trees.common import Status

from behaviours.context import CLOCK, FRAME, LOCALISATION_OK, ROBOT_COV, ROBOT_POSE
from behaviours.perceive import Localise
from perception.frames import MarkerPose, Odometry
from tests.behaviours.conftest import Board, tick
from tests.behaviours.scenes import bundle

DT = 0.1


def _localise(ctx):
    return Localise("Localise", ctx), Board(ctx)


def _step(node, bb, t: float, **frame) -> Status:
    bb.write(**{FRAME: bundle(t=t, tick=round(t / DT), **frame), CLOCK: t})
    return tick(node)


def test_writes_pose_covariance_and_ok(make_ctx) -> None:
    ctx = make_ctx(pose=(1.0, 2.0, 0.5))
    node, bb = _localise(ctx)
    assert _step(node, bb, 0.0, marker=MarkerPose(1.0, 2.0, 0.5)) == Status.SUCCESS
    pose, cov = bb[ROBOT_POSE], bb[ROBOT_COV]
    assert isinstance(pose, np.ndarray) and pose.shape == (3,)
    np.testing.assert_allclose(pose, (1.0, 2.0, 0.5), atol=1e-9)
    assert cov.shape == (3, 3) and np.all(np.linalg.eigvalsh(cov) > 0)
    assert bb[LOCALISATION_OK] is True
    assert ctx.localiser.stats.accepted == 1
    pose[0] = 99.0  # the blackboard holds a copy, not the localiser's state
    np.testing.assert_allclose(ctx.localiser.pose, (1.0, 2.0, 0.5), atol=1e-9)


def test_odometry_moves_the_pose_and_a_marker_fix_pulls_it_back(make_ctx) -> None:
    ctx = make_ctx()
    node, bb = _localise(ctx)
    drive = Odometry(0.0, 0.0, 0.0, 0.5, 0.0, 0.0)
    for k in range(11):
        _step(node, bb, k * DT, odometry=drive)
    assert bb[ROBOT_POSE][0] == pytest.approx(0.5, abs=0.01)  # 1 s at 0.5 m/s
    assert bb[ROBOT_POSE][1] == pytest.approx(0.0, abs=1e-6)
    before = np.trace(bb[ROBOT_COV][:2, :2])
    _step(node, bb, 1.1, odometry=drive, marker=MarkerPose(0.57, 0.01, 0.0))  # the wheels slipped a little
    assert 0.55 < bb[ROBOT_POSE][0] < 0.58 and bb[ROBOT_POSE][1] > 0.0
    assert np.trace(bb[ROBOT_COV][:2, :2]) < before
    assert bb[LOCALISATION_OK] is True


def test_no_fix_for_long_while_the_pose_stays_certain_is_still_ok(make_ctx) -> None:
    ctx = make_ctx({"watchdog": {"localisation_timeout_s": 0.5}})
    node, bb = _localise(ctx)
    _step(node, bb, 0.0, marker=MarkerPose(0.0, 0.0, 0.0))
    for k in range(1, 31):  # 3 s standing still without a fix
        _step(node, bb, k * DT)
    assert ctx.localiser.position_std() < ctx.localiser.config.stale_position_std_m
    assert bb[LOCALISATION_OK] is True


def _outage_then_no_fix(make_ctx, timeout_s: float) -> dict[float, bool]:
    """A fix at t=0, the wheel odometry silent from 0.1 to 1.0 s (the pose grows uncertain), back from 1.1 s,
    no fix again: LOCALISATION_OK per tick from 1.1 s."""
    ctx = make_ctx({"watchdog": {"localisation_timeout_s": timeout_s}})
    assert ctx.localiser.config.marker_timeout_s == timeout_s  # build_context wires the key to the localiser
    node, bb = _localise(ctx)
    _step(node, bb, 0.0, marker=MarkerPose(0.0, 0.0, 0.0))
    for k in range(1, 11):
        _step(node, bb, k * DT, odometry=None)
    out = {}
    for k in range(11, 41):
        assert _step(node, bb, k * DT) == Status.SUCCESS
        out[round(k * DT, 1)] = bb[LOCALISATION_OK]
    assert ctx.localiser.position_std() > ctx.localiser.config.stale_position_std_m
    return out


def test_an_uncertain_pose_without_a_fix_goes_stale_after_the_timeout(make_ctx) -> None:
    ok = _outage_then_no_fix(make_ctx, timeout_s=2.0)
    assert all(ok[t] for t in ok if t <= 2.0), ok
    assert not any(ok[t] for t in ok if t >= 2.1), ok


def test_short_and_long_timeouts_differ(make_ctx) -> None:
    short = _outage_then_no_fix(make_ctx, timeout_s=0.5)
    long_ = _outage_then_no_fix(make_ctx, timeout_s=5.0)
    assert not any(short.values()), "0.5 s without a fix has passed when the odometry comes back"
    assert all(long_.values()), "5 s without a fix have not passed by 4 s"


def test_a_fix_makes_a_stale_pose_ok_again(make_ctx) -> None:
    ctx = make_ctx({"watchdog": {"localisation_timeout_s": 0.5}})
    node, bb = _localise(ctx)
    _step(node, bb, 0.0, marker=MarkerPose(0.0, 0.0, 0.0))
    for k in range(1, 11):
        _step(node, bb, k * DT, odometry=None)
    _step(node, bb, 1.1)
    assert bb[LOCALISATION_OK] is False
    stale_cov = np.trace(bb[ROBOT_COV][:2, :2])
    _step(node, bb, 1.2, marker=MarkerPose(0.02, -0.01, 0.0))
    assert bb[LOCALISATION_OK] is True
    assert np.trace(bb[ROBOT_COV][:2, :2]) < 0.1 * stale_cov
    np.testing.assert_allclose(bb[ROBOT_POSE][:2], (0.02, -0.01), atol=0.01)


def test_silent_odometry_is_not_ok_even_with_a_recent_fix(make_ctx) -> None:
    ctx = make_ctx()
    node, bb = _localise(ctx)
    _step(node, bb, 0.0, marker=MarkerPose(0.0, 0.0, 0.0))
    for k in range(1, 8):
        _step(node, bb, k * DT, odometry=None, marker=MarkerPose(0.0, 0.0, 0.0))
    assert bb[LOCALISATION_OK] is False  # 0.7 s without odometry > its 0.5 s timeout
    assert node.feedback_message.endswith("STALE")
