"""The detector on a worker thread, beside the tracking loop, so that no tick waits for a detection.

onnxruntime and OpenCV release the GIL while they compute, so the tick goes on tracking while the network runs.
One detection is in flight at a time; its result comes back with what the caller handed in with the frame (the
frame itself and the box it was checked against), because by the time it is read the lock has moved on.

Two ways to read it, chosen by ``latency_ticks``:
- a number N (simulated runs): the result of the frame of tick k is read at tick k + N exactly, waiting for it
  if it is not done yet, so that a run is the same whatever the machine's speed: the detector's latency is
  modelled as N ticks;
- None (live runs): the result is read at the first tick after it is done.
"""

from __future__ import annotations

import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class Finished:
    detections: list  # perception.detectors.base.Detection, of the frame submitted
    tick: int  # the tick the frame was submitted at
    context: Any  # what the caller handed in with it
    compute_ms: float  # the detector's own time, on the worker
    wait_ms: float  # how long the reading tick waited for it (simulated runs, a detector slower than N ticks)


class BackgroundDetector:
    def __init__(self, detector: Any, latency_ticks: int | None = 1) -> None:
        if latency_ticks is not None and latency_ticks < 1:
            raise ValueError(f"latency_ticks must be at least 1, or None (as soon as done); got {latency_ticks}")
        self.detector, self.latency_ticks = detector, latency_ticks
        self._pool: ThreadPoolExecutor | None = None
        self._pending: tuple[Future, int, Any] | None = None
        self._lock = threading.Lock()
        self.submitted = self.finished = self.discarded = 0

    @property
    def busy(self) -> bool:
        return self._pending is not None

    def submit(self, image: Any, tick: int, context: Any = None) -> bool:
        """Start detecting on ``image``; False (nothing started) while a detection is still in flight."""
        if self._pending is not None:
            return False
        if self._pool is None:
            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="detector")
        self._pending = (self._pool.submit(self._detect, image), tick, context)
        self.submitted += 1
        return True

    def collect(self, tick: int) -> Finished | None:
        """The finished detection to read at ``tick``, or None (nothing in flight, or not its tick yet). A failed
        detection raises here, in the loop's thread."""
        if self._pending is None:
            return None
        future, submitted, context = self._pending
        if self.latency_ticks is None:
            if not future.done():
                return None
        elif tick < submitted + self.latency_ticks:
            return None
        t0 = time.perf_counter()
        self._pending = None
        detections, compute_ms = future.result()
        self.finished += 1
        return Finished(detections, submitted, context, compute_ms, 1000.0 * (time.perf_counter() - t0))

    def drain(self) -> None:
        """Wait for the detection in flight and drop it: before the detector is used in the loop's own thread (one
        call at a time per detector), or when the lock it was checking is gone."""
        if self._pending is not None:
            future, _, _ = self._pending
            self._pending = None
            future.exception()  # waits; a failure of a result nobody reads is dropped with it
            self.discarded += 1

    def close(self) -> None:
        self.drain()
        if self._pool is not None:
            self._pool.shutdown(wait=True)
            self._pool = None

    def _detect(self, image: Any) -> tuple[list, float]:
        with self._lock:
            t0 = time.perf_counter()
            dets = self.detector.detect(image)
            return dets, 1000.0 * (time.perf_counter() - t0)
