"""ConfirmLock with the detector on a worker thread (perception.detectors.background): the frame of tick k is
detected beside the loop and judged at tick k + latency_ticks against the box the tracker had on that frame."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from py_trees.common import Status

from behaviours.context import DETECTIONS, FRAME, ROBOT_POSE, TARGET_BOX, TARGET_LOCKED, TARGET_SOURCE, TRACKER
from behaviours.perceive import Acquire, ConfirmLock
from perception.detectors.background import BackgroundDetector
from perception.detectors.base import Detection
from tests.behaviours.conftest import Board, FixedDetector, FixedTracker, tick
from tests.behaviours.scenes import bundle

BOX = (300.0, 150.0, 50.0, 120.0)


class ThreadNoting(FixedDetector):
    """Notes the thread each call ran on; optionally slow."""

    def __init__(self, detections, delay_s: float = 0.0) -> None:
        super().__init__(detections)
        self.threads: list[str] = []
        self.delay_s = delay_s

    def detect(self, image):
        self.threads.append(threading.current_thread().name)
        if self.delay_s:
            time.sleep(self.delay_s)
        return super().detect(image)


def _det(box) -> Detection:
    return Detection(tuple(float(v) for v in box), 0.9, 0, "person")


def _locked(make_ctx, detector, latency: int = 1, confirm_every: int = 4):
    ctx = make_ctx({"detector": {"latency_ticks": latency}, "tracking": {"confirm_every": confirm_every}},
                   detector=detector)
    trk = FixedTracker()
    image = bundle().images["left"]
    trk.init(image, BOX)
    ctx.verifier.reset(image, BOX)
    ctx.appearance.learn(image, BOX)
    node, bb = ConfirmLock("ConfirmLock", ctx), Board(ctx)
    bb.write(**{TRACKER: trk, TARGET_BOX: BOX, TARGET_SOURCE: "tracker", ROBOT_POSE: np.zeros(3),
                TARGET_LOCKED: True})
    return ctx, node, bb, trk


def _tick(node, bb, k: int, box=None) -> Status:
    bb[FRAME] = bundle(t=k / 15, tick=k)
    if box is not None:
        bb[TARGET_BOX] = box
    return tick(node)


@pytest.mark.parametrize("latency", [1, 3])
def test_the_detection_of_tick_k_is_read_at_tick_k_plus_the_latency_on_another_thread(make_ctx, latency) -> None:
    det = ThreadNoting([_det(BOX)])
    ctx, node, bb, _ = _locked(make_ctx, det, latency)
    assert isinstance(ctx.background_detector, BackgroundDetector)
    read = []
    for k in range(0, 10):
        assert _tick(node, bb, k) == Status.SUCCESS
        read.append(bb[DETECTIONS] is not None)
    assert read == [k in (latency, 4 + latency, 8 + latency) for k in range(10)]
    assert det.threads and all(name.startswith("detector") for name in det.threads)
    ctx.background_detector.close()  # waits for the one in flight at the end
    assert ctx.counters.detector_runs == 3 and det.calls == 3


def test_a_slow_detector_is_waited_for_at_its_tick_so_the_run_does_not_depend_on_the_machine(make_ctx) -> None:
    det = ThreadNoting([_det(BOX)], delay_s=0.05)
    ctx, node, bb, _ = _locked(make_ctx, det, latency=1)
    _tick(node, bb, 0)
    assert bb[DETECTIONS] is None and ctx.background_detector.busy
    _tick(node, bb, 1)  # waits the 50 ms out: the result is read at its tick, whatever the speed
    assert bb[DETECTIONS] is not None and ctx.timings_ms["detect_wait"] > 20.0


def test_a_size_correction_keeps_the_trackers_motion_since_the_detections_frame(make_ctx) -> None:
    bigger = (302.0, 148.0, 62.0, 146.0)  # the detector's box on the frame of tick 0: larger than the track's
    ctx, node, bb, trk = _locked(make_ctx, ThreadNoting([_det(bigger)]), latency=1)
    _tick(node, bb, 0)
    moved = (320.0, 150.0, 50.0, 120.0)  # by tick 1 the track has moved 20 px right
    _tick(node, bb, 1, box=moved)
    assert bb[TARGET_BOX] == pytest.approx((322.0, 148.0, 62.0, 146.0))
    assert trk.inits == 2


def test_a_result_the_lock_no_longer_wants_is_dropped(make_ctx) -> None:
    det = ThreadNoting([_det(BOX)])
    ctx, node, bb, _ = _locked(make_ctx, det, latency=1, confirm_every=4)
    _tick(node, bb, 0)
    # the lock is lost for a while (ConfirmLock is not ticked), then held again at tick 11
    _tick(node, bb, 11)
    assert bb[DETECTIONS] is None, "the detections of tick 0 say nothing about tick 11"


def test_acquire_waits_for_a_detection_in_flight_before_using_the_detector_itself(make_ctx) -> None:
    det = ThreadNoting([_det(BOX)], delay_s=0.05)
    ctx, node, bb, _ = _locked(make_ctx, det, latency=2)
    _tick(node, bb, 0)
    assert ctx.background_detector.busy
    bb[FRAME] = bundle(t=1 / 15, tick=1)
    tick(Acquire("Acquire", ctx))
    assert not ctx.background_detector.busy and ctx.background_detector.discarded == 1
    assert det.calls == 2 and det.threads[-1] == threading.current_thread().name


# ------------------------------------------------------------------------------------------------ the wrapper
def test_one_detection_in_flight_at_a_time_and_a_live_read_as_soon_as_done() -> None:
    det = ThreadNoting([_det(BOX)], delay_s=0.02)
    bg = BackgroundDetector(det, latency_ticks=None)
    assert bg.submit(np.zeros((4, 4)), 0, "frame 0") and not bg.submit(np.zeros((4, 4)), 1, "frame 1")
    got = None
    for k in range(1, 200):
        got = bg.collect(k)
        if got is not None:
            break
        time.sleep(0.005)
    assert got is not None and got.tick == 0 and got.context == "frame 0" and got.compute_ms >= 15.0
    assert not bg.busy and bg.collect(k + 1) is None
    bg.close()


def test_a_failing_detector_raises_in_the_loops_thread_and_bad_latencies_are_refused() -> None:
    class Broken:
        def detect(self, image):
            raise RuntimeError("model file truncated")

    bg = BackgroundDetector(Broken(), latency_ticks=1)
    bg.submit(np.zeros((4, 4)), 0)
    with pytest.raises(RuntimeError, match="truncated"):
        bg.collect(1)
    assert not bg.busy
    with pytest.raises(ValueError, match="latency_ticks"):
        BackgroundDetector(Broken(), latency_ticks=0)
