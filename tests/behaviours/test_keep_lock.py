"""KeepLock's nodes alone: IsLocked, TrackStep (the locked tracker, from TRACKER), VerifyTrack (Algorithm 1's
pHash/IoU check and the learnt appearance), ConfirmLock (the detector every ``tracking.confirm_every`` frames),
MarkTracking. The verifier and the appearance model are the real ones, on rendered frames of two people."""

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
    TARGET_LAST_SEEN_T,
    TARGET_LOCKED,
    TARGET_SOURCE,
    TARGET_STATUS,
    TRACKER,
    VERIFY,
)
from behaviours.perceive import Acquire, ConfirmLock, IsLocked, MarkTracking, TrackStep, VerifyTrack
from perception.detectors.base import Detection
from tests.behaviours.conftest import Board, FixedDetector, FixedTracker, tick
from tests.behaviours.scenes import bundle, people


def _det(box, score: float = 0.8, label: str = "person") -> Detection:
    return Detection(tuple(float(v) for v in box), score, 0, label, "fixed")


def _background(box):
    """A box of the target's size on the wall and floor beside it (a track that slid off)."""
    x, y, w, h = box
    return (x - 120.0, y + 40.0, w, h)


# -- IsLocked --------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("locked, status", [(True, Status.SUCCESS), (False, Status.FAILURE), (None, Status.FAILURE)])
def test_is_locked(make_ctx, locked, status) -> None:
    ctx = make_ctx()
    node, bb = IsLocked("IsLocked", ctx), Board(ctx)
    if locked is not None:
        bb[TARGET_LOCKED] = locked
    assert tick(node) == status


# -- TrackStep -------------------------------------------------------------------------------------------------
class RecordingTracker(FixedTracker):
    def __init__(self) -> None:
        super().__init__()
        self.frames: list[np.ndarray] = []

    def update(self, frame):
        self.frames.append(frame)
        return super().update(frame)


def test_track_step_uses_the_tracker_on_the_blackboard(make_ctx) -> None:
    factory_tracker = FixedTracker()
    ctx = make_ctx(tracker=factory_tracker)
    node, bb = TrackStep("TrackStep", ctx), Board(ctx)
    locked = RecordingTracker()
    locked.init(None, (100, 120, 40, 80))
    frame = bundle(t=0.5, tick=7)
    bb.write(**{FRAME: frame, TRACKER: locked, TARGET_LOCKED: True, TARGET_SOURCE: "detector"})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_BOX] == (100.0, 120.0, 40.0, 80.0)
    assert all(isinstance(v, float) for v in bb[TARGET_BOX])
    assert bb[TARGET_SOURCE] == "tracker"
    assert bb[TARGET_LOCKED] is True
    assert len(locked.frames) == 1 and locked.frames[0] is frame.images["left"]
    assert factory_tracker.inits == 0, "TrackStep does not make trackers"


def test_track_step_failure_drops_the_lock_and_the_box(make_ctx) -> None:
    ctx = make_ctx()
    node, bb = TrackStep("TrackStep", ctx), Board(ctx)
    lost = FixedTracker()  # box None: the tracker reports failure
    bb.write(**{FRAME: bundle(), TRACKER: lost, TARGET_LOCKED: True, TARGET_BOX: (1.0, 2.0, 3.0, 4.0),
                TARGET_SOURCE: "tracker"})
    assert tick(node) == Status.FAILURE
    assert bb[TARGET_LOCKED] is False
    assert bb[TARGET_BOX] is None


# -- VerifyTrack -----------------------------------------------------------------------------------------------
def _verify_ctx(make_ctx, settings=None, reference=None):
    """Locked on the red target in frame 0: the verifier's reference (``reference``, the target by default) and
    the learnt appearance (always the target)."""
    scene = people()
    ctx = make_ctx(settings, pose=scene.pose)
    ctx.verifier.reset(scene.image(0), reference or scene.target)
    ctx.appearance.learn(scene.image(0), scene.target)
    node, bb = VerifyTrack("VerifyTrack", ctx), Board(ctx)
    bb[TARGET_LOCKED] = True
    return scene, ctx, node, bb


def _verify(node, bb, scene, k: int, box) -> Status:
    bb.write(**{FRAME: scene.frame(k, tick=k), TARGET_BOX: box})
    return tick(node)


def test_verify_passes_a_track_on_the_target(make_ctx) -> None:
    scene, ctx, node, bb = _verify_ctx(make_ctx)
    for k in (1, 2, 3):
        assert _verify(node, bb, scene, k, scene.target) == Status.SUCCESS
        res = bb[VERIFY]
        assert res.checked and res.ok and not res.track_wrong
        assert res.hamming <= ctx.config.tracking.hamming_max and res.iou == pytest.approx(1.0)
    assert bb[TARGET_LOCKED] is True and bb[TARGET_BOX] == scene.target
    assert ctx.counters.verification_failures == 0


def test_verify_drops_a_jump_to_the_bystander_after_fail_limit(make_ctx) -> None:
    scene, ctx, node, bb = _verify_ctx(make_ctx)
    assert ctx.config.tracking.fail_limit == 2
    assert _verify(node, bb, scene, 1, scene.bystander) == Status.SUCCESS, "one odd frame is forgiven"
    assert bb[VERIFY].checked and not bb[VERIFY].ok
    assert bb[TARGET_LOCKED] is True and bb[TARGET_BOX] == scene.bystander
    assert _verify(node, bb, scene, 2, scene.bystander) == Status.FAILURE
    assert bb[TARGET_LOCKED] is False and bb[TARGET_BOX] is None
    assert ctx.counters.verification_failures == 2


def test_verify_forgives_one_odd_frame(make_ctx) -> None:
    scene, ctx, node, bb = _verify_ctx(make_ctx)
    boxes = [scene.bystander, scene.target, scene.bystander, scene.target]
    assert [_verify(node, bb, scene, k, b) for k, b in enumerate(boxes, 1)] == [Status.SUCCESS] * 4
    assert bb[TARGET_LOCKED] is True and bb[TARGET_BOX] == scene.target
    assert ctx.counters.verification_failures == 2


def test_verify_appearance_alone_drops_a_track_that_phash_and_iou_pass(make_ctx) -> None:
    """The verifier's reference followed the track onto the bystander (frame to frame it never jumped), so
    pHash and IoU pass; the look learnt at lock time does not, and after fail_limit ticks the lock goes."""
    scene, ctx, node, bb = _verify_ctx(make_ctx, reference=people().bystander)
    assert _verify(node, bb, scene, 1, scene.bystander) == Status.SUCCESS
    assert bb[VERIFY].ok, "pHash and IoU see nothing wrong"
    assert _verify(node, bb, scene, 2, scene.bystander) == Status.FAILURE
    assert bb[VERIFY].ok
    assert "appearance" in node.feedback_message
    assert bb[TARGET_LOCKED] is False and bb[TARGET_BOX] is None
    assert ctx.counters.verification_failures == 0


def test_verify_phash_and_iou_alone_with_the_appearance_check_off(make_ctx) -> None:
    scene, ctx, node, bb = _verify_ctx(make_ctx, {"tracking": {"appearance_min": 0.0, "fail_limit": 3}})
    assert ctx.verifier.config.fail_limit == 3
    statuses = [_verify(node, bb, scene, k, _background(scene.target)) for k in (1, 2, 3)]
    assert statuses == [Status.SUCCESS, Status.SUCCESS, Status.FAILURE]
    assert bb[VERIFY].track_wrong and "iou" in bb[VERIFY].reason
    assert "track wrong" in node.feedback_message
    assert bb[TARGET_LOCKED] is False and bb[TARGET_BOX] is None
    assert ctx.counters.verification_failures == 3


# -- ConfirmLock -----------------------------------------------------------------------------------------------
def _confirm_ctx(make_ctx, detections, box, settings=None, scene=None):
    """Locked (tracker on the blackboard) on ``box``; the detector will answer ``detections``."""
    pose = scene.pose if scene is not None else (0.0, 0.0, 0.0)
    det = FixedDetector(detections)
    ctx = make_ctx(settings, detector=det, pose=pose)
    trk = FixedTracker()
    image = scene.image(0) if scene is not None else bundle().images["left"]
    trk.init(image, box)
    ctx.verifier.reset(image, box)
    ctx.appearance.learn(image, scene.target if scene is not None else box)
    node, bb = ConfirmLock("ConfirmLock", ctx), Board(ctx)
    bb.write(**{TRACKER: trk, TARGET_BOX: tuple(float(v) for v in box), TARGET_SOURCE: "tracker",
                ROBOT_POSE: np.array(pose, float), TARGET_LOCKED: True})
    return ctx, node, bb, det, trk


def _confirm(node, bb, tick_no: int, frame=None) -> Status:
    bb[FRAME] = frame if frame is not None else bundle(t=tick_no / 15, tick=tick_no)
    return tick(node)


def test_confirm_runs_the_detector_every_confirm_every_ticks(make_ctx) -> None:
    box = (300.0, 150.0, 50.0, 120.0)
    ctx, node, bb, det, trk = _confirm_ctx(make_ctx, [_det(box)], box, {"tracking": {"confirm_every": 4}})
    ran = []
    for k in range(1, 10):
        assert _confirm(node, bb, k) == Status.SUCCESS
        ran.append(bb[DETECTIONS] is not None)
    assert ran == [k % 4 == 0 for k in range(1, 10)]
    assert det.calls == 2 and ctx.counters.detector_runs == 2
    assert bb[TARGET_BOX] == box and trk.inits == 1


def test_confirm_off_tick_clears_the_detections_and_keeps_the_box(make_ctx) -> None:
    box = (300.0, 150.0, 50.0, 120.0)
    ctx, node, bb, det, trk = _confirm_ctx(make_ctx, [_det(box)], box)
    bb[DETECTIONS] = [_det(box)]  # the last detector run's
    assert _confirm(node, bb, 3) == Status.SUCCESS
    assert bb[DETECTIONS] is None and det.calls == 0
    assert bb[TARGET_BOX] == box and bb[TARGET_SOURCE] == "tracker"


def test_confirm_keeps_a_track_the_detection_agrees_with(make_ctx) -> None:
    box = (300.0, 150.0, 50.0, 120.0)
    close = (302.0, 148.0, 52.0, 118.0)  # same size within resize_ratio
    ctx, node, bb, det, trk = _confirm_ctx(make_ctx, [_det(close), _det((0, 0, 30, 30), 0.99, "robot")], box)
    learnt = ctx.appearance.n_learnt
    assert _confirm(node, bb, 10) == Status.SUCCESS
    assert [d.box for d in bb[DETECTIONS]] == [close], "only the target's class"
    assert bb[TARGET_BOX] == box and bb[TARGET_SOURCE] == "tracker"
    assert trk.inits == 1 and ctx.counters.reinitialisations == 0
    assert ctx.appearance.n_learnt == learnt + 1, "a confirmed box refreshes the learnt look"
    assert "confirmed" in node.feedback_message


def test_confirm_resizes_the_box_from_an_overlapping_detection(make_ctx) -> None:
    box = (300.0, 150.0, 50.0, 100.0)
    bigger = (295.0, 145.0, 62.0, 115.0)  # IoU 0.70, 24 % wider and 15 % taller
    ctx, node, bb, det, trk = _confirm_ctx(make_ctx, [_det(bigger)], box)
    assert _confirm(node, bb, 20) == Status.SUCCESS
    assert bb[TARGET_BOX] == bigger and bb[TARGET_SOURCE] == "detector"
    assert trk.inits == 2 and trk.box == bigger, "the tracker restarted on the detection's box"
    assert ctx.verifier.ref_box == bigger
    assert ctx.counters.reinitialisations == 0, "a size correction is no re-initialisation"


def test_confirm_with_no_detection_keeps_the_track(make_ctx) -> None:
    box = (300.0, 150.0, 50.0, 120.0)
    ctx, node, bb, det, trk = _confirm_ctx(make_ctx, [], box)
    assert _confirm(node, bb, 0) == Status.SUCCESS
    assert bb[DETECTIONS] == [] and det.calls == 1
    assert bb[TARGET_BOX] == box and trk.inits == 1


def test_confirm_never_replaces_the_track_with_the_bystander(make_ctx) -> None:
    scene = people()
    for track in (scene.target, _background(scene.target)):  # on the target, or slid onto the wall
        ctx, node, bb, det, trk = _confirm_ctx(make_ctx, [_det(scene.bystander, 0.95)], track, scene=scene)
        assert _confirm(node, bb, 10, scene.frame(1, tick=10)) == Status.SUCCESS
        assert bb[TARGET_BOX] == track and bb[TARGET_SOURCE] == "tracker"
        assert trk.inits == 1 and trk.box == track
        assert ctx.counters.reinitialisations == 0
        assert "none is the target" in node.feedback_message


def test_confirm_moves_a_drifted_track_to_the_matching_detection(make_ctx) -> None:
    scene = people()
    drifted = _background(scene.target)
    ctx, node, bb, det, trk = _confirm_ctx(make_ctx, [_det(scene.bystander, 0.95), _det(scene.target, 0.7)],
                                           drifted, scene=scene)
    assert _confirm(node, bb, 10, scene.frame(1, tick=10)) == Status.SUCCESS
    assert bb[TARGET_BOX] == scene.target and bb[TARGET_SOURCE] == "reinit"
    assert trk.inits == 2 and trk.box == scene.target
    assert ctx.verifier.ref_box == scene.target
    assert ctx.counters.reinitialisations == 1


def test_confirm_refuses_a_matching_detection_where_the_target_cannot_be(make_ctx) -> None:
    """The target filter puts the target 3 m to the side of where the detection's depth places it."""
    scene = people()
    drifted = _background(scene.target)
    ctx, node, bb, det, trk = _confirm_ctx(make_ctx, [_det(scene.target)], drifted, scene=scene)
    frame = scene.frame(1, tick=10)
    ctx.target_filter.update(frame.t, (3.6, 0.4), np.eye(2) * 0.01)
    assert _confirm(node, bb, 10, frame) == Status.SUCCESS
    assert bb[TARGET_BOX] == drifted and trk.inits == 1
    assert ctx.counters.reinitialisations == 0


# -- MarkTracking ----------------------------------------------------------------------------------------------
def test_mark_tracking(make_ctx) -> None:
    ctx = make_ctx()
    node, bb = MarkTracking("MarkTracking", ctx), Board(ctx)
    bb.write(**{CLOCK: 4.25, TARGET_STATUS: "reacquiring", TARGET_LAST_SEEN_T: 1.0})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_STATUS] == "tracking"
    assert bb[TARGET_LAST_SEEN_T] == 4.25


# -- across a re-lock ------------------------------------------------------------------------------------------
def _slide_off_lose_and_relock(make_ctx, slid_first: bool):
    """Lock on the target (Acquire), [one tick on the wall beside it (VerifyTrack), then the tracker loses it
    (TrackStep)], the detector re-locks on the target (Acquire): the VerifyTrack node, ready for the next tick."""
    scene = people()
    trk = FixedTracker()
    ctx = make_ctx(detector=FixedDetector([_det(scene.target, 0.9)]), tracker=trk, pose=scene.pose)
    bb = Board(ctx)
    acquire, track, verify = Acquire("Acquire", ctx), TrackStep("TrackStep", ctx), VerifyTrack("VerifyTrack", ctx)
    bb.write(**{FRAME: scene.frame(0, t=0.0, tick=1), CLOCK: 0.0, ROBOT_POSE: np.array(scene.pose)})
    assert tick(acquire) == Status.SUCCESS
    if slid_first:
        bb.write(**{FRAME: scene.frame(1, t=0.1, tick=2), TARGET_BOX: _background(scene.target)})
        assert tick(verify) == Status.SUCCESS  # one odd frame: forgiven
        trk.box = None
        bb.write(**{FRAME: scene.frame(0, t=0.2, tick=3), CLOCK: 0.2})
        assert tick(track) == Status.FAILURE and bb[TARGET_LOCKED] is False
        assert tick(acquire) == Status.SUCCESS and bb[TARGET_BOX] == scene.target
        assert ctx.verifier.consecutive_fails == 0, "the re-lock resets the verifier's count"
    return scene, ctx, bb, verify


def test_after_a_fresh_lock_one_odd_frame_is_forgiven(make_ctx) -> None:
    scene, ctx, bb, verify = _slide_off_lose_and_relock(make_ctx, slid_first=False)
    bb.write(**{FRAME: scene.frame(1, t=0.3, tick=4), TARGET_BOX: _background(scene.target)})
    assert tick(verify) == Status.SUCCESS
    assert bb[TARGET_LOCKED] is True


def test_after_a_relock_one_odd_frame_is_forgiven_too(make_ctx) -> None:
    scene, ctx, bb, verify = _slide_off_lose_and_relock(make_ctx, slid_first=True)
    bb.write(**{FRAME: scene.frame(1, t=0.3, tick=4), TARGET_BOX: _background(scene.target)})
    assert tick(verify) == Status.SUCCESS
    assert bb[TARGET_LOCKED] is True
