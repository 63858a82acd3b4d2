"""The detector on a worker thread, beside the tracking loop, so that no tick waits for a detection.

onnxruntime and OpenCV release the GIL while they compute, so the tick goes on tracking while the network runs.
One detection is in flight at a time; its result comes back with what the caller handed in with the frame (the
frame itself and the box it was checked against), because by the time it is read the lock has moved on.

Two ways to read it, chosen by ``latency_ticks``:
- a number N (simulated runs): the result of the frame of tick k is read at tick k + N exactly, waiting for it
  if it is not done yet, so that a run is the same whatever the machine's speed: the detector's latency is
  modelled as N ticks;
- None (live runs): the result is read at the first tick after it is done.

A detector that hangs (a wedged GPU driver, a deadlocked runtime) must not hang the robot: no wait here lasts
longer than ``timeout_s``, and a detection still running past it raises :class:`DetectionTimedOut` once and
leaves the detector ``stuck`` (nothing more is handed to it) until that call returns, if it ever does. The worker
is a daemon thread, so a call that never returns does not keep the process from exiting either.
"""

from __future__ import annotations

import contextlib
import queue
import threading
import time
from concurrent.futures import Future, wait
from dataclasses import dataclass
from typing import Any

from perception.detectors.base import DetectorError

# generous: a first inference may build its engine (TensorRT) and a loaded CPU runs a network many times slower;
# a hang is a call that never returns, not a slow one
DEFAULT_TIMEOUT_S = 10.0


class DetectionTimedOut(DetectorError):
    """A detection ran past the time-out: the detector is taken to be stuck."""


@dataclass(frozen=True)
class Finished:
    detections: list  # perception.detectors.base.Detection, of the frame submitted
    tick: int  # the tick the frame was submitted at
    context: Any  # what the caller handed in with it
    compute_ms: float  # the detector's own time, on the worker
    wait_ms: float  # how long the reading tick waited for it (simulated runs, a detector slower than N ticks)


class BackgroundDetector:
    def __init__(self, detector: Any, latency_ticks: int | None = 1, timeout_s: float = DEFAULT_TIMEOUT_S) -> None:
        if latency_ticks is not None and latency_ticks < 1:
            raise ValueError(f"latency_ticks must be at least 1, or None (as soon as done); got {latency_ticks}")
        if not timeout_s > 0:
            raise ValueError(f"timeout_s must be > 0, got {timeout_s}")
        self.detector, self.latency_ticks, self.timeout_s = detector, latency_ticks, float(timeout_s)
        self._jobs: queue.SimpleQueue | None = None
        self._worker: threading.Thread | None = None
        self._pending: tuple[Future, int, Any, float] | None = None  # future, tick, context, wall time submitted
        self._stuck: Future | None = None  # the call that ran past the time-out, still running
        self._lock = threading.Lock()
        self.submitted = self.finished = self.discarded = self.timed_out = 0

    @property
    def busy(self) -> bool:
        return self._pending is not None

    @property
    def stuck(self) -> bool:
        """A detection ran past the time-out and has not returned: the detector takes nothing more until it does."""
        if self._stuck is not None and self._stuck.done():
            self._stuck = None  # it came back after all (its late result is dropped): usable again
        return self._stuck is not None

    def submit(self, image: Any, tick: int, context: Any = None) -> bool:
        """Start detecting on ``image``; False (nothing started) while a detection is still in flight, or the
        detector is stuck."""
        if self._pending is not None or self.stuck:
            return False
        self._pending = (self._run(image), tick, context, time.monotonic())
        self.submitted += 1
        return True

    def collect(self, tick: int) -> Finished | None:
        """The finished detection to read at ``tick``, or None (nothing in flight, or not its tick yet). A failed
        detection raises here, in the loop's thread; one past the time-out raises :class:`DetectionTimedOut`."""
        if self._pending is None:
            return None
        future, submitted, context, t_submit = self._pending
        t0 = time.perf_counter()
        if self.latency_ticks is None:
            if not future.done():
                if time.monotonic() - t_submit > self.timeout_s:
                    self._give_up(future)
                return None
        elif tick < submitted + self.latency_ticks:
            return None
        elif not self._wait(future, t_submit):
            self._give_up(future)
        self._pending = None
        detections, compute_ms = future.result()
        self.finished += 1
        return Finished(detections, submitted, context, compute_ms, 1000.0 * (time.perf_counter() - t0))

    def detect_now(self, image: Any) -> list:
        """Detect on ``image`` on the worker and wait for it, at most ``timeout_s``: a live run's acquisition, which
        must not hang the tick. Drains what is in flight first; :class:`DetectionTimedOut` when stuck."""
        self.drain()
        if self.stuck:
            raise DetectionTimedOut("detector: still stuck in an earlier call")
        future = self._run(image)
        if not self._wait(future, time.monotonic()):
            self._give_up(future)
        detections, _ = future.result()
        return detections

    def drain(self) -> None:
        """Wait for the detection in flight and drop it: before the detector is used in the loop's own thread (one
        call at a time per detector), or when the lock it was checking is gone. Raises :class:`DetectionTimedOut`
        when it does not come within the time-out (then ``stuck``)."""
        if self._pending is not None:
            future, _, _, t_submit = self._pending
            self._pending = None
            self.discarded += 1
            if not self._wait(future, t_submit):  # a failure of a result nobody reads is dropped with it; a hang
                self._give_up(future)  # is not

    def close(self) -> None:
        """Drop what is in flight and end the worker; never waits on a stuck call (its thread is a daemon)."""
        with contextlib.suppress(DetectionTimedOut):
            self.drain()
        if self._jobs is not None:
            self._jobs.put(None)
            if self._worker is not None and not self.stuck:
                self._worker.join(timeout=self.timeout_s)
            self._jobs = self._worker = None

    def _wait(self, future: Future, t_submit: float) -> bool:
        """Wait for ``future`` until ``timeout_s`` after ``t_submit``; whether it is done (result or failure)."""
        done, _ = wait([future], timeout=max(0.0, self.timeout_s - (time.monotonic() - t_submit)))
        return bool(done)

    def _give_up(self, future: Future) -> None:
        """The call in ``future`` ran past the time-out: the detector is stuck until it returns."""
        self._pending = None
        self._stuck = future
        self.timed_out += 1
        raise DetectionTimedOut(f"detector: no result within {self.timeout_s:g} s (stuck)")

    def _run(self, image: Any) -> Future:
        """Hand ``image`` to the worker thread (started on first use); its result or failure comes in the future."""
        if self._worker is None:
            self._jobs = queue.SimpleQueue()
            self._worker = threading.Thread(target=self._work, args=(self._jobs,), name="detector", daemon=True)
            self._worker.start()
        future: Future = Future()
        assert self._jobs is not None
        self._jobs.put((future, image))
        return future

    def _work(self, jobs: queue.SimpleQueue) -> None:
        while (job := jobs.get()) is not None:
            future, image = job
            if not future.set_running_or_notify_cancel():
                continue
            try:
                future.set_result(self._detect(image))
            except BaseException as exc:  # handed to the loop's thread
                future.set_exception(exc)

    def _detect(self, image: Any) -> tuple[list, float]:
        with self._lock:
            t0 = time.perf_counter()
            dets = self.detector.detect(image)
            return dets, 1000.0 * (time.perf_counter() - t0)
