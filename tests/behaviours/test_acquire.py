"""Acquire: detect, choose the target, (re-)initialise the tracker. The first lock takes the most confident
detection (nearest the image centre on ties) and makes the tracker; a later lock takes only a detection that
looks like the learnt target (and lies where the target filter says it can be) and counts a reacquisition
after a spell unseen."""

from __future__ import annotations

import numpy as np
import pytest
from py_trees.common import Status

from behaviours.context import (
    CLOCK,
    DETECTIONS,
    FRAME,
    ROBOT_POSE,
    TARGET_BOX,
    TARGET_EVER_SEEN,
    TARGET_LAST_SEEN_T,
    TARGET_LOCKED,
    TARGET_SOURCE,
    TARGET_STATUS,
    TRACKER,
)
from behaviours.perceive import Acquire
from perception.detectors.base import Detection
from tests.behaviours.conftest import Board, FixedDetector, FixedTracker, tick
from tests.behaviours.scenes import bundle, people


def _det(box, score: float, label: str = "person") -> Detection:
    return Detection(tuple(float(v) for v in box), score, 0, label, "fixed")


def _acquire(make_ctx, detections, pose=(0.0, 0.0, 0.0), settings=None):
    det, trk = FixedDetector(detections), FixedTracker()
    ctx = make_ctx(settings, detector=det, tracker=trk, pose=pose)
    made = []
    factory = ctx.tracker_factory

    def counting_factory():
        made.append(factory())
        return made[-1]

    ctx.tracker_factory = counting_factory
    node, bb = Acquire("Acquire", ctx), Board(ctx)
    bb[ROBOT_POSE] = np.array(pose, float)
    return ctx, node, bb, det, trk, made


# -- first lock ------------------------------------------------------------------------------------------------
def test_first_lock_takes_the_most_confident_detection_and_makes_the_tracker(make_ctx) -> None:
    edge, centre = (560.0, 150.0, 50.0, 120.0), (295.0, 150.0, 50.0, 120.0)
    dets = [_det(centre, 0.6), _det(edge, 0.9), _det((300, 100, 80, 80), 0.99, "robot")]
    ctx, node, bb, det, trk, made = _acquire(make_ctx, dets)
    bb.write(**{FRAME: bundle(t=2.0, tick=30), CLOCK: 2.0})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_BOX] == edge, "0.9 at the edge beats 0.6 in the centre"
    assert [d.score for d in bb[DETECTIONS]] == [0.6, 0.9], "the target's class only"
    assert made == [trk] and bb[TRACKER] is trk
    assert trk.inits == 1 and trk.box == edge
    assert bb[TARGET_LOCKED] is True and bb[TARGET_EVER_SEEN] is True
    assert bb[TARGET_SOURCE] == "detector" and bb[TARGET_STATUS] == "tracking"
    assert bb[TARGET_LAST_SEEN_T] == 2.0
    assert ctx.appearance.learnt and ctx.verifier.ref_box == edge
    assert ctx.counters.detector_runs == 1
    assert ctx.counters.reacquisitions == 0 and ctx.counters.reinitialisations == 0


def test_first_lock_prefers_the_centre_among_equally_confident_detections(make_ctx) -> None:
    left, centre, right = (20.0, 150.0, 50.0, 120.0), (300.0, 150.0, 50.0, 120.0), (600.0, 150.0, 40.0, 120.0)
    ctx, node, bb, det, trk, made = _acquire(make_ctx, [_det(left, 0.8), _det(centre, 0.8), _det(right, 0.8)])
    bb.write(**{FRAME: bundle(), CLOCK: 0.0})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_BOX] == centre


def test_no_detection_fails_and_makes_no_tracker(make_ctx) -> None:
    ctx, node, bb, det, trk, made = _acquire(make_ctx, [_det((300, 100, 80, 80), 0.99, "robot")])
    bb.write(**{FRAME: bundle(t=1.0), CLOCK: 1.0})
    assert tick(node) == Status.FAILURE
    assert bb[DETECTIONS] == [] and det.calls == 1 and ctx.counters.detector_runs == 1
    assert made == [] and bb[TRACKER] is None
    assert bb[TARGET_LOCKED] is None and bb[TARGET_BOX] is None and bb[TARGET_EVER_SEEN] is None
    assert bb[TARGET_STATUS] is None and bb[TARGET_LAST_SEEN_T] is None


def test_the_target_class_is_the_robots_setting(make_ctx) -> None:
    det, trk = FixedDetector([_det((300, 100, 80, 80), 0.7, "robot"), _det((20, 100, 40, 120), 0.9)]), FixedTracker()
    ctx = make_ctx(detector=det, tracker=trk, target_class="robot")
    node, bb = Acquire("Acquire", ctx), Board(ctx)
    bb.write(**{FRAME: bundle(), CLOCK: 0.0, ROBOT_POSE: np.zeros(3)})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_BOX] == (300.0, 100.0, 80.0, 80.0)
    assert [d.label for d in bb[DETECTIONS]] == ["robot"]


# -- later locks: the learnt look ------------------------------------------------------------------------------
def _relock(make_ctx, detections, status: str):
    """Locked once on the red target in frame 0 (tracker on the blackboard, look learnt), then lost the lock;
    the target's status before this tick is ``status``."""
    scene = people()
    ctx, node, bb, det, trk, made = _acquire(make_ctx, [_det(scene.target, 0.9)], pose=scene.pose)
    bb.write(**{FRAME: scene.frame(0, t=0.0, tick=0), CLOCK: 0.0})
    assert tick(node) == Status.SUCCESS  # the first lock
    det.answer = list(detections)
    bb.write(**{TARGET_LOCKED: False, TARGET_BOX: None, TARGET_STATUS: status,
                FRAME: scene.frame(1, t=1.0, tick=15), CLOCK: 1.0})
    return scene, ctx, node, bb, det, trk, made


@pytest.mark.parametrize("status", ["coasting", "lost"])
def test_a_later_lock_takes_the_target_not_the_more_confident_bystander_and_counts_a_reacquisition(
        make_ctx, status) -> None:
    scene = people()
    scene, ctx, node, bb, det, trk, made = _relock(
        make_ctx, [_det(scene.bystander, 0.95), _det(scene.target, 0.6)], status)
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_BOX] == scene.target
    assert bb[TARGET_SOURCE] == "reinit" and bb[TARGET_STATUS] == "reacquiring"
    assert bb[TARGET_LOCKED] is True and bb[TARGET_LAST_SEEN_T] == 1.0
    assert made == [trk] and bb[TRACKER] is trk, "the tracker is re-initialised, not made again"
    assert trk.inits == 2 and trk.box == scene.target
    assert ctx.counters.reacquisitions == 1 and ctx.counters.reinitialisations == 1
    assert ctx.appearance.n_learnt == 1, "a later lock does not learn the look again"


def test_a_relock_in_the_tick_the_track_was_dropped_is_no_reacquisition(make_ctx) -> None:
    scene = people()
    scene, ctx, node, bb, det, trk, made = _relock(make_ctx, [_det(scene.target, 0.8)], "tracking")
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_STATUS] == "reacquiring" and bb[TARGET_SOURCE] == "reinit"
    assert ctx.counters.reacquisitions == 0 and ctx.counters.reinitialisations == 1


def test_a_later_lock_refuses_a_detection_that_does_not_look_like_the_target(make_ctx) -> None:
    scene = people()
    scene, ctx, node, bb, det, trk, made = _relock(make_ctx, [_det(scene.bystander, 0.95)], "lost")
    assert tick(node) == Status.FAILURE
    assert [d.box for d in bb[DETECTIONS]] == [scene.bystander], "what the detector saw, before the choice"
    assert bb[TARGET_LOCKED] is False and bb[TARGET_BOX] is None and bb[TARGET_STATUS] == "lost"
    assert trk.inits == 1 and trk.box == scene.target
    assert ctx.counters.reacquisitions == 0 and ctx.counters.reinitialisations == 0
    assert ctx.counters.detector_runs == 2


def test_a_later_lock_refuses_the_target_where_the_filter_says_it_cannot_be(make_ctx) -> None:
    scene = people()
    scene, ctx, node, bb, det, trk, made = _relock(make_ctx, [_det(scene.target, 0.9)], "coasting")
    ctx.target_filter.update(0.9, (3.6, 0.4), np.eye(2) * 0.01)  # 3 m to the side of the depth's answer
    assert tick(node) == Status.FAILURE
    assert bb[TARGET_LOCKED] is False and ctx.counters.reacquisitions == 0


def test_a_later_lock_takes_the_target_where_the_filter_expects_it(make_ctx) -> None:
    scene = people()
    scene, ctx, node, bb, det, trk, made = _relock(make_ctx, [_det(scene.target, 0.9)], "coasting")
    ctx.target_filter.update(0.9, (3.5, 3.4), np.eye(2) * 0.01)  # the target's true position
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_BOX] == scene.target and ctx.counters.reacquisitions == 1
