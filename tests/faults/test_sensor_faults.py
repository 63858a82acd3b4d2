"""Fault injection on the robot's senses and plugins (issue 22): frames, depth, detector, tracker, camera, clock and
odometry faults, injected into the real onboard loop (``app.mission_loop.run_robots`` ticking the mission tree).

Each test names its fault and asserts what the robot does about it: the bad input is skipped and counted, the loop
stays alive (the run ends ``completed``, every tick ran), the robot is stopped where going on would be unsafe, and
it carries on once the input is good again; or, for a user's mistake, a clear one-line error at start-up.

The stream is rendered once: a robot 3 m from a still target robot, standing still while it was recorded (so its
odometry reads standstill throughout, whatever the tree commands). Detector and tracker answer from the ground
truth (``sim_fixtures.scripted``) unless a test wraps them in a faulty one.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable, Iterator
from functools import lru_cache
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from app.config import mission_config
from app.mission_loop import run_robots
from app.rig import rig_from_dict
from app.rig_source import RigSource
from app.robot_io import STOP, RobotDescription, SourceInfo
from app.sources.base import ReadFailed, SourceError
from app.sources.images import ImagesSource
from perception.detectors.base import Detection
from perception.frames import CameraInfo, FrameBundle, Odometry
from perception.localisation import Localiser
from perception.target_filter import TargetFilter
from sim_fixtures.builder import build_scenario, robot_target, tracker
from sim_fixtures.scripted import ScriptedDetector, ScriptedTracker
from sim_fixtures.simulator import Simulator
from tests.conftest import KeepRuns

N = 32  # ticks of a run (15 Hz): about 2 s
RATE = 15.0
TIMEOUT_TICKS = 7  # a gap of frames the watchdog (frame_timeout_s 0.5) tolerates: 7 ticks, not 8 (0.53 s)
START = (1.5, 3.0, 0.0)
TARGET = (4.5, 3.0)


# ---------------------------------------------------------------------------------------------------- the loop
@lru_cache(maxsize=1)
def _rendered() -> tuple[tuple[FrameBundle, ...], dict[str, CameraInfo]]:
    sc = build_scenario(target=robot_target([TARGET, TARGET], loop=False), robots=[tracker(START)],
                        duration_s=4.0, dt_s=1 / RATE, size_m=(9.0, 6.0))
    sim = Simulator(sc)
    frames = [sim.reset()["tracker"]] + [sim.step({"tracker": STOP})["tracker"] for _ in range(N + 13)]
    return tuple(frames), dict(sim.camera_infos()["tracker"])


def frames(n: int = N) -> list[FrameBundle]:
    return list(_rendered()[0][:n])


class Frames:
    """A frame source that is not the simulator: the given bundles, one a tick; ``hook(k)`` runs before read k (a
    stall) and may return False to leave the robot out of that tick (its camera gave nothing at all)."""

    def __init__(self, bundles: list[FrameBundle], hook: Callable[[int], bool] | None = None) -> None:
        self.bundles, self.hook, self.k = bundles, hook, 0
        self.info = SourceInfo(name="faults", robots={"tracker": RobotDescription(_rendered()[1], START)},
                               target_class="robot")

    def read(self) -> dict[str, FrameBundle] | None:
        if self.k >= len(self.bundles):
            return None
        k, b = self.k, self.bundles[self.k]
        self.k += 1
        if self.hook is not None and self.hook(k) is False:
            return {}
        return {b.robot: b}

    def close(self) -> None:
        pass


class Sink:
    """Records what the safety layer passes on: commands and stops, in order."""

    def __init__(self) -> None:
        self.events: list[tuple[str, tuple[float, float, float] | None]] = []

    def send(self, robot: str, command) -> None:
        self.events.append(("send", tuple(float(v) for v in command)))

    def stop(self, robot: str) -> None:
        self.events.append(("stop", None))

    def close(self) -> None:
        pass

    @property
    def sent(self) -> list[tuple[float, float, float]]:
        return [c for kind, c in self.events if kind == "send" and c is not None]


@dataclasses.dataclass
class Run:
    report: dict[str, Any]
    lines: list[dict[str, Any]]
    ctx: Any  # behaviours.context.MissionContext
    sink: Sink
    wall_s: float

    def modes(self, ticks) -> list[str]:
        by_tick = {ln["tick"]: ln for ln in self.lines}
        return [by_tick[k]["mode"] for k in ticks]

    def line(self, tick: int) -> dict[str, Any]:
        return next(ln for ln in self.lines if ln["tick"] == tick)


class SleepClock:
    """A loop paced on the wall clock (a live run: the detector's results are read as soon as done)."""

    overruns = 0

    def __init__(self, period_s: float = 0.01) -> None:
        self.period_s = period_s

    def wait(self) -> None:
        time.sleep(self.period_s)


def run(bundles: list[FrameBundle], *, settings: dict | None = None,
        detector: Callable[[ScriptedDetector], Any] | None = None,
        tracker_: Callable[[ScriptedDetector], Any] | None = None, source: Any = None, clock: Any = None,
        deadman: bool = False, on_tick: Callable[[int, Any], None] | None = None) -> Run:
    """Run the mission loop on ``bundles`` (or ``source``); the detector and tracker answer from the rendered truth
    of each tick, wrapped by ``detector`` / ``tracker_`` when given."""
    truth = {b.tick: b for b in _rendered()[0]}
    scripted = ScriptedDetector(label="robot")
    det = detector(scripted) if detector else scripted
    trk = tracker_(scripted) if tracker_ else ScriptedTracker(scripted)
    keep, sink, lines = KeepRuns(), Sink(), []

    def tick(by_robot, bundles_) -> None:
        lines.extend(by_robot.values())
        if on_tick is not None and by_robot:
            on_tick(next(iter(by_robot.values()))["tick"], keep.runs["tracker"].ctx)

    t0 = time.perf_counter()
    report = run_robots(source or Frames(bundles), sink, mission_config(settings or {}), clock=clock,
                        detector_factory=lambda r: det, tracker_factory=lambda r: (lambda: trk),
                        before_tick=lambda r, b: scripted.see(truth.get(b.tick, b)), on_tick=tick, observers=[keep],
                        deadman=deadman)
    return Run(report, lines, keep.runs["tracker"].ctx, sink, time.perf_counter() - t0)


def at(bundles: list[FrameBundle], ticks, fault: Callable[[FrameBundle], FrameBundle]) -> list[FrameBundle]:
    """``bundles`` with ``fault`` applied to those of ``ticks``."""
    ticks = set(ticks)
    return [fault(b) if b.tick in ticks else b for b in bundles]


def image(b: FrameBundle, value: Any) -> FrameBundle:
    return dataclasses.replace(b, images={**b.images, "left": value})


def assert_alive(r: Run, n: int = N) -> None:
    """The loop ran every tick to the end and no command the robot got was NaN or infinite."""
    assert r.report["ended"] == "completed", r.report["ended"]
    assert len(r.lines) == n and [ln["tick"] for ln in r.lines] == list(range(n))
    assert r.sink.sent and all(math.isfinite(v) for cmd in r.sink.sent for v in cmd)
    assert all(all(math.isfinite(v) for v in ln["cmd"]) for ln in r.lines)
    assert r.report["safety"]["non_finite"] == 0, "the tree itself never asked for a NaN"


def stopped(ln: dict[str, Any]) -> bool:
    return ln["mode"] == "stopped" and ln["cmd"] == [0.0, 0.0, 0.0]


def test_the_fault_free_run_approaches_and_tracks() -> None:
    """The baseline every fault is measured against: it locks at once and drives up to the target."""
    r = run(frames())
    assert_alive(r)
    assert r.report["counters"]["skipped_frames"] == 0
    assert all(ln["mode"] == "approaching" and ln["cmd"][0] > 0.3 for ln in r.lines)
    assert all(ln["target_status"] == "tracking" for ln in r.lines)


# ------------------------------------------------------------------------------------------------------ frames
BAD = range(12, 22)  # ten bad frames: 0.67 s, past the watchdog's 0.5 s

FRAME_FAULTS: dict[str, Callable[[FrameBundle], FrameBundle]] = {
    "dropped (no image)": lambda b: dataclasses.replace(b, images={}),
    "corrupt: None image": lambda b: image(b, None),
    "corrupt: garbage bytes": lambda b: image(b, b"\x89PNG\r\n\x1a\n\x00garbage"),
    "corrupt: nested lists": lambda b: image(b, [[[0] * 3] * 640] * 480),
    "wrong size": lambda b: image(b, b.images["left"][:240, :320]),
    "wrong size: empty": lambda b: image(b, np.zeros((0, 0, 3), np.uint8)),
    "wrong shape: 4 channels": lambda b: image(b, np.dstack([b.images["left"], b.images["left"][:, :, :1]])),
    "wrong dtype: float": lambda b: image(b, b.images["left"].astype(np.float32)),
    "wrong dtype: uint16": lambda b: image(b, b.images["left"].astype(np.uint16) * 256),
    "depth wrong size": lambda b: dataclasses.replace(b, depth=b.depth[:240]),
    "depth in millimetres (uint16)": lambda b: dataclasses.replace(
        b, depth=(1000 * np.nan_to_num(b.depth)).astype(np.uint16)),
    "depth not an array": lambda b: dataclasses.replace(b, depth=[[1.0]]),
}


@pytest.mark.parametrize("fault", FRAME_FAULTS)
def test_a_bad_frame_is_skipped_and_counted_the_watchdog_stops_the_robot_then_it_resumes(fault: str) -> None:
    r = run(at(frames(), BAD, FRAME_FAULTS[fault]))
    assert_alive(r)
    assert r.report["counters"]["skipped_frames"] == len(BAD)
    first, last = BAD[0], BAD[-1]
    assert all(ln["mode"] == "approaching" for ln in r.lines[:first])
    # a short gap is tolerated (the target coasts on its estimate); past frame_timeout_s the watchdog stops it
    assert not any(stopped(r.line(k)) for k in range(first, first + TIMEOUT_TICKS))
    assert all(stopped(r.line(k)) for k in range(first + TIMEOUT_TICKS, last + 1))
    after = r.lines[last + 1:]
    assert after and all(ln["mode"] == "approaching" and ln["target_status"] == "tracking" for ln in after)


# ------------------------------------------------------------------------------------------------------- depth
DEPTH_FAULTS = {"NaN": np.nan, "zero": 0.0, "inf": np.inf, "-inf": -np.inf, "negative": -1.0}


@pytest.mark.parametrize("fault", DEPTH_FAULTS)
def test_an_all_invalid_depth_image_never_lets_the_robot_drive_forward(fault: str) -> None:
    """Depth all NaN / zero / infinite: the robot cannot see what is ahead, so it may not drive into it; the frame
    itself is good (tracking goes on, nothing is skipped)."""
    bad_from = 10
    r = run(at(frames(), range(bad_from, N), lambda b: dataclasses.replace(b, depth=np.full_like(
        b.depth, DEPTH_FAULTS[fault]))))
    assert_alive(r)
    assert all(ln["cmd"][0] > 0.3 for ln in r.lines[:bad_from]), "it was driving at the target"
    assert all(ln["cmd"][0] <= 0.0 for ln in r.lines[bad_from:]), [ln["cmd"] for ln in r.lines[bad_from:]]
    assert r.report["counters"]["skipped_frames"] == 0
    assert all(ln["target_box"] is not None for ln in r.lines), "still tracking"


# ---------------------------------------------------------------------------------------------------- detector
class Raising:
    """A detector that raises on the calls ``bad(call)`` says (a CUDA error, a truncated model), else answers."""

    names = ("robot",)

    def __init__(self, inner: ScriptedDetector, bad: Callable[[int], bool]) -> None:
        self.inner, self.bad, self.calls = inner, bad, 0

    def detect(self, img):
        self.calls += 1
        if self.bad(self.calls):
            raise RuntimeError("CUDA error: an illegal memory access was encountered")
        return self.inner.detect(img)


class Garbage(Raising):
    """A detector whose bad calls return boxes that are no boxes (NaN, negative size) and things that are no
    detections."""

    def detect(self, img):
        self.calls += 1
        if self.bad(self.calls):
            return [Detection((math.nan, 100.0, 40.0, 80.0), 0.9, 0, "robot"),
                    Detection((300.0, 200.0, -40.0, 80.0), 0.9, 0, "robot"), *(["not a detection"] * (self.calls % 2))]
        return self.inner.detect(img)


class Hanging(Raising):
    """A detector that never returns from its calls from ``at_call`` on, until ``release`` (a wedged driver)."""

    def __init__(self, inner: ScriptedDetector, at_call: int) -> None:
        super().__init__(inner, lambda call: False)
        self.at_call, self.gate = at_call, threading.Event()
        self.returned = 0

    def detect(self, img):
        self.calls += 1
        if self.calls >= self.at_call and not self.gate.is_set():
            self.gate.wait(30.0)
        self.returned += 1
        return self.inner.detect(img)


@pytest.fixture
def hung() -> Iterator[list[Hanging]]:
    """Hanging detectors made by a test; released at the end, whatever happened, so no worker is left behind."""
    made: list[Hanging] = []
    yield made
    for d in made:
        d.gate.set()


@pytest.fixture
def short_timeout() -> float:
    """The background detector's time-out (``detector.timeout_s``), shortened."""
    return 0.2


def with_timeout(timeout: float, settings: dict | None = None) -> dict:
    return {**(settings or {}), "detector": {"timeout_s": timeout}}


CONFIRM = {"tracking": {"confirm_every": 3}}


def test_a_detector_that_raises_while_tracking_is_counted_and_tracking_continues() -> None:
    r = run(frames(), settings=CONFIRM, detector=lambda s: Raising(s, lambda call: call > 1))
    assert_alive(r)
    c = r.report["counters"]
    assert c["detector_errors"] == c["detector_runs"] - 1 >= 8, c  # every confirmation failed, and was counted
    assert all(ln["target_status"] == "tracking" and ln["mode"] == "approaching" for ln in r.lines)


def test_a_detector_that_raises_before_the_first_lock_keeps_the_robot_waiting_until_it_works() -> None:
    r = run(frames(), detector=lambda s: Raising(s, lambda call: call <= 10))
    assert_alive(r)
    assert r.report["counters"]["detector_errors"] == 10
    assert all(ln["mode"] == "detecting" and ln["cmd"] == [0.0, 0.0, 0.0] for ln in r.lines[:10])
    assert r.lines[10]["target_source"] == "detector" and r.lines[-1]["target_status"] == "tracking"


def test_a_detector_returning_garbage_boxes_is_counted_and_they_never_reach_the_tracker() -> None:
    inits: list[tuple] = []

    class Checked(ScriptedTracker):
        def init(self, frame, box) -> None:
            inits.append(tuple(box))
            super().init(frame, box)

        reinit = init

    r = run(frames(), settings=CONFIRM, detector=lambda s: Garbage(s, lambda call: call <= 5 or call % 2 == 0),
            tracker_=lambda s: Checked(s))
    assert_alive(r)
    assert r.report["counters"]["detector_errors"] >= 8
    assert all(ln["cmd"] == [0.0, 0.0, 0.0] for ln in r.lines[:5])  # nothing usable: it waits
    assert inits and all(all(math.isfinite(v) for v in b) and b[2] > 0 and b[3] > 0 for b in inits)
    assert r.lines[-1]["target_status"] == "tracking"


def test_a_detector_that_hangs_in_a_simulated_run_times_out_once_and_tracking_carries_on(hung, short_timeout) -> None:
    """Simulated runs wait for the detection of tick k at tick k + latency_ticks; a hang there is cut at the time-out,
    counted, and the worker is given nothing more until its call returns (here at tick 20), when it is used again."""

    def make(s: ScriptedDetector) -> Hanging:
        hung.append(Hanging(s, at_call=2))  # call 1 is the first lock's, call 2 the first confirmation (tick 3)
        return hung[-1]

    r = run(frames(), settings=with_timeout(short_timeout, CONFIRM), detector=make,
            on_tick=lambda k, ctx: hung[0].gate.set() if k == 20 else None)
    assert_alive(r)
    assert r.report["counters"]["detector_timeouts"] == 1 and r.report["counters"]["detector_errors"] == 0
    assert r.wall_s < short_timeout + 10.0
    assert all(ln["target_status"] == "tracking" and ln["mode"] == "approaching" for ln in r.lines)
    assert hung[0].returned > 2, "once the stuck call returned the detector confirmed the lock again"


def test_live_a_hung_detector_worker_is_noticed_past_its_timeout_counted_and_tracking_carries_on(
        hung, short_timeout) -> None:
    def make(s: ScriptedDetector) -> Hanging:
        hung.append(Hanging(s, at_call=2))
        return hung[-1]

    n = 45
    r = run(frames(n), settings=with_timeout(short_timeout, CONFIRM), detector=make, clock=SleepClock(0.01))
    assert_alive(r, n)
    assert r.ctx.background_detector is not None and r.ctx.background_detector.latency_ticks is None, "a live run"
    assert r.report["counters"]["detector_timeouts"] == 1
    assert all(ln["target_status"] == "tracking" for ln in r.lines)
    assert hung[0].calls == 2 and r.wall_s < 10.0, "the stuck call was never waited on, nor another one made"


def test_live_a_detector_that_hangs_on_acquisition_costs_one_timeout_not_the_loop(hung, short_timeout) -> None:
    """A live run acquires on the worker too, waiting at most the time-out: the robot waits (stopped) while the
    detector is stuck, and locks once the stuck call has returned."""

    def make(s: ScriptedDetector) -> Hanging:
        hung.append(Hanging(s, at_call=1))
        return hung[-1]

    r = run(frames(), settings=with_timeout(short_timeout), detector=make, clock=SleepClock(0.01),
            on_tick=lambda k, ctx: hung[0].gate.set() if k == 15 else None)
    assert_alive(r)
    assert r.report["counters"]["detector_timeouts"] == 1
    assert all(ln["mode"] == "detecting" and ln["cmd"] == [0.0, 0.0, 0.0] for ln in r.lines[:15])
    assert r.wall_s < 10.0, "the ticks went on while the call hung (it was released from tick 15's end only)"
    assert r.lines[-1]["target_status"] == "tracking"


# ----------------------------------------------------------------------------------------------------- tracker
GARBAGE: dict[str, Any] = {
    "NaN box": (True, (math.nan, 200.0, 40.0, 80.0)),
    "infinite box": (True, (300.0, 200.0, math.inf, 80.0)),
    "negative size": (True, (300.0, 200.0, -40.0, 80.0)),
    "zero size": (True, (300.0, 200.0, 0.0, 0.0)),
    "box off the image": (True, (5000.0, 200.0, 40.0, 80.0)),
    "wrong type: box is a string": (True, "300,200,40,80"),
    "wrong type: None instead of (ok, box)": None,
    "wrong type: a bare box": (300.0, 200.0, 40.0, 80.0),
    "update raises": RuntimeError("cv::TrackerKCF: assertion failed"),
}


@pytest.mark.parametrize("garbage", GARBAGE)
def test_a_tracker_that_returns_garbage_is_rejected_counted_and_the_detector_takes_over(garbage: str) -> None:
    wrong = range(10, 13)

    class Broken(ScriptedTracker):
        def update(self, frame):
            answer = GARBAGE[garbage]
            if self.source.bundle.tick in wrong:
                if isinstance(answer, Exception):
                    raise answer
                return answer
            return super().update(frame)

    r = run(frames(), tracker_=lambda s: Broken(s))
    assert_alive(r)
    c = r.report["counters"]
    assert c["tracker_rejects"] == len(wrong) and c["reinitialisations"] >= len(wrong), c
    for ln in r.lines:  # the box the robot steers by is always a box in the image
        assert ln["target_box"] is not None and all(math.isfinite(v) for v in ln["target_box"])
    assert [r.line(k)["target_source"] for k in wrong] == ["reinit"] * len(wrong), "re-acquired in the same tick"
    assert all(ln["mode"] in ("approaching", "reacquiring") and ln["cmd"][0] > 0.3 for ln in r.lines)


# ------------------------------------------------------------------------------------------------------ camera
DRIVE = {"sink": "null", "max_linear_mps": 0.5, "max_angular_rps": 1.0, "max_accel_mps2": 1.0}


def _images_rig(folder: Path, n: int = 30, **camera) -> RigSource:
    """A rig of one real ``images`` camera (a folder of 160x120 PNGs of a textured scene, the same each frame)."""
    folder.mkdir(exist_ok=True)
    rng = np.random.default_rng(0)
    img = np.repeat(np.repeat(rng.integers(0, 256, (12, 16, 3), dtype=np.uint8), 10, 0), 10, 1)
    for k in range(n):
        cv2.imwrite(str(folder / f"{k:04d}.png"), img)
    return RigSource(rig_from_dict({"name": "r", "rate_hz": 10, "drive": DRIVE, "cameras": [
        {"name": "left", "kind": "images", "source": str(folder), "hfov_deg": 60, **camera}]}))


class FixedPerson:
    """Detects a person left of the image centre in every frame (the robot turns to it)."""

    names = ("person",)

    def detect(self, img):
        return [Detection((30.0, 30.0, 30.0, 60.0), 0.9, 0, "person")]


class StillTracker:
    name = "still"

    def init(self, frame, box) -> None:
        self.box = tuple(box)

    reinit = init

    def update(self, frame):
        return True, self.box


def _run_rig(src: RigSource) -> tuple[dict[str, Any], list[dict[str, Any]], Sink]:
    lines: list[dict[str, Any]] = []
    sink = Sink()
    try:
        report = run_robots(src, sink, mission_config({}), detector_factory=lambda r: FixedPerson(),
                            tracker_factory=lambda r: StillTracker, deadman=False,
                            on_tick=lambda ln, b: lines.extend(ln.values()))
    finally:
        src.close()
    return report, lines, sink


@pytest.mark.parametrize("error", [ReadFailed("camera 'left': frame could not be read"),
                                   OSError(5, "Input/output error")], ids=["ReadFailed", "driver error"])
def test_a_camera_whose_reads_start_failing_is_counted_the_robot_stopped_and_it_resumes(
        tmp_path, monkeypatch, error) -> None:
    failing = range(8, 18)  # ten reads in a row: 1 s at 10 Hz, under max_failures (12)
    read = ImagesSource.read

    def faulty(self):
        if self.index in failing:
            self.index += 1
            raise error
        return read(self)

    monkeypatch.setattr(ImagesSource, "read", faulty)
    src = _images_rig(tmp_path / "cam", max_failures=12)
    report, lines, sink = _run_rig(src)
    assert report["ended"] == "completed" and len(lines) == 30
    assert src.read_failures == {"left": len(failing)} and src.ended is None  # the source reports it
    assert report["counters"]["skipped_frames"] == len(failing)  # the loop counts it
    assert all(ln["mode"] == "tracking" and ln["cmd"][2] > 0.1 for ln in lines[:8])  # turning to the person
    assert all(stopped(ln) for ln in lines[8 + 6:18])  # 0.5 s at 10 Hz, then the watchdog stops it
    assert all(ln["mode"] == "tracking" for ln in lines[18:])


def test_a_camera_that_blocks_is_cut_off_by_its_read_deadline_the_robot_stopped_and_the_run_ended(
        tmp_path, monkeypatch) -> None:
    gate = threading.Event()
    read = ImagesSource.read

    def blocking(self):
        if self.index >= 8:
            gate.wait(30.0)  # the driver never returns
        return read(self)

    monkeypatch.setattr(ImagesSource, "read", blocking)
    src = _images_rig(tmp_path / "cam", read_timeout_s=0.05, max_failures=12)
    t0 = time.perf_counter()
    try:
        report, lines, sink = _run_rig(src)
    finally:
        gate.set()
    assert time.perf_counter() - t0 < 5.0, "each stuck read cost its deadline, not forever"
    assert report["ended"] == "completed"
    assert src.ended == "camera 'left': 12 failed reads in a row" and src.read_failures == {"left": 12}
    assert len(lines) == 8 + 11 and report["counters"]["skipped_frames"] == 11
    assert all(stopped(ln) for ln in lines[8 + 6:])
    assert sink.events[-1] == ("stop", None), "the end of the run stops the robot"


def test_frames_that_stop_coming_altogether_trip_the_deadman() -> None:
    """The camera delivers nothing at all for a while (the robot is absent from those ticks, which the tree cannot
    tick): the safety layer's deadman stops the robot on the wall clock, and the loop carries on after."""
    absent = range(10, 13)

    def stall(k: int) -> bool:
        if k in absent:
            time.sleep(0.5)
            return False
        return True

    bundles = frames()
    r = run(bundles, source=Frames(bundles, hook=stall), settings={"drive": {"deadman_s": 0.15}}, deadman=True)
    assert r.report["ended"] == "completed" and len(r.lines) == N - len(absent)
    assert r.report["safety"]["deadman_stops"] >= 1
    sends = [i for i, (kind, _) in enumerate(r.sink.events) if kind == "send"]
    during = r.sink.events[sends[absent[0] - 1] + 1:sends[absent[0]]]
    assert ("stop", None) in during, "stopped during the stall, before the next command"
    assert r.lines[-1]["mode"] == "approaching"


def test_a_camera_whose_frames_are_not_the_size_the_rig_says_is_refused_at_start_in_one_line(tmp_path) -> None:
    with pytest.raises(SourceError) as exc:
        _images_rig(tmp_path / "cam", n=2, width=320, height=240)
    assert "\n" not in str(exc.value) and "camera 'left'" in str(exc.value) and "160x120" in str(exc.value)


# ------------------------------------------------------------------------------------------------------- clock
def _times(record: list[tuple[float, float | None]]) -> Callable[[int, Any], None]:
    return lambda k, ctx: record.append((ctx.localiser.t, ctx.target_filter.t))


def _monotonic(record: list[tuple[float, float | None]]) -> bool:
    loc = [a for a, _ in record]
    tf = [b for _, b in record if b is not None]
    return all(math.isfinite(v) for v in loc + tf) and loc == sorted(loc) and tf == sorted(tf)


def test_a_clock_that_jumps_back_is_skipped_and_counted_and_the_robot_stopped_until_it_catches_up() -> None:
    """From tick 15 the frame stamps run 1 s behind (a camera or a bag restarting its clock): no filter is stepped
    backwards, the frames behind the last good one are skipped, and the robot stands still until the clock has
    caught up (the watchdog's age of the last good frame would be negative: it would never fire by itself)."""
    jump = 15
    bundles = [dataclasses.replace(b, t=b.t - 1.0) if b.tick >= jump else b for b in frames(N + 10)]
    record: list[tuple[float, float | None]] = []
    r = run(bundles, on_tick=_times(record))
    assert_alive(r, N + 10)
    behind = [b.tick for b in bundles if b.tick >= jump and b.t < bundles[jump - 1].t]
    assert r.report["counters"]["skipped_frames"] == len(behind) >= 14
    assert all(stopped(r.line(k)) for k in behind)
    assert _monotonic(record), "no negative dt into the localiser or the target filter"
    assert all(ln["mode"] == "approaching" for ln in r.lines[behind[-1] + 1:])


def test_one_frame_stamped_in_the_past_is_skipped_without_stopping_the_robot() -> None:
    record: list[tuple[float, float | None]] = []
    r = run(at(frames(), [15], lambda b: dataclasses.replace(b, t=b.t - 0.2)), on_tick=_times(record))
    assert_alive(r)
    assert r.report["counters"]["skipped_frames"] == 1
    assert all(ln["mode"] == "approaching" for ln in r.lines), "one late frame is a gap the watchdog tolerates"
    assert _monotonic(record)


@pytest.mark.parametrize("bad", [math.nan, math.inf], ids=["NaN", "inf"])
def test_a_frame_time_that_is_no_number_is_skipped_and_the_robot_stopped_for_it(bad: float) -> None:
    record: list[tuple[float, float | None]] = []
    r = run(at(frames(), [15, 16], lambda b: dataclasses.replace(b, t=bad)), on_tick=_times(record))
    assert_alive(r)
    assert r.report["counters"]["skipped_frames"] == 2
    assert stopped(r.line(15)) and stopped(r.line(16))
    assert _monotonic(record), "the time never reached a filter"
    assert all(ln["mode"] == "approaching" for ln in r.lines[17:])


def test_filters_given_an_earlier_time_take_no_negative_step() -> None:
    loc, tf = Localiser(START), TargetFilter()
    loc.predict(1.0, Odometry(1.5, 3.0, 0.0, 0.3, 0.0, 0.0), None)
    tf.update(1.0, (4.5, 3.0), np.eye(2) * 0.01)
    pose, cov, x = loc.pose, loc.cov, tf.state
    loc.predict(0.5, Odometry(1.5, 3.0, 0.0, 0.3, 0.0, 0.0), None)
    assert loc.t == 1.0 and np.array_equal(loc.pose, pose) and np.array_equal(loc.cov, cov)
    tf.update(0.5, (4.5, 3.0), np.eye(2) * 0.01)  # applied at the state's time
    assert tf.t == 1.0 and np.all(np.isfinite(tf.state)) and np.allclose(tf.state[:2], x[:2], atol=0.01)
    mean, _ = tf.predict(0.5)
    assert np.array_equal(mean, tf.state[:2])


# ---------------------------------------------------------------------------------------------------- odometry
def _creeping(b: FrameBundle) -> FrameBundle:
    """The wheels' dead reckoning of a robot creeping forward at 2 cm/s (its pose moves from reading to reading)."""
    t = min(b.t, 9 / RATE)  # frozen from tick 10: the reading of tick 9, again and again
    return dataclasses.replace(b, odometry=Odometry(START[0] + 0.02 * t, START[1], 0.0, 0.02, 0.0, 0.0))


ODOMETRY_FAULTS = {
    "frozen while moving": _creeping,
    "NaN": lambda b: dataclasses.replace(b, odometry=Odometry(math.nan, 3.0, 0.0, math.nan, 0.0, 0.0)),
}


@pytest.mark.parametrize("fault", ODOMETRY_FAULTS)
def test_odometry_that_freezes_while_moving_makes_the_pose_stale_and_the_watchdog_stops_the_robot(fault) -> None:
    """The same reading over and over, although it says the robot moves (a driver that froze: a moving robot's
    dead-reckoned pose changes with every reading), is no reading: past the localiser's odometry time-out the pose
    is stale and the robot stops, until odometry is back. A NaN reading likewise (it would poison the pose)."""
    bad = range(10, 24)
    bundles = frames()
    if fault.startswith("frozen"):
        bundles = at(bundles, range(10), _creeping)
    r = run(at(bundles, bad, ODOMETRY_FAULTS[fault]))
    assert_alive(r)
    stats = r.ctx.localiser.stats
    assert (stats.frozen_odometry if fault.startswith("frozen") else stats.bad_inputs) >= len(bad) - 1
    assert all(stopped(r.line(k)) for k in range(bad[0] + 9, bad[-1] + 1))
    assert all(ln["mode"] == "approaching" for ln in r.lines[bad[-1] + 1:]), "odometry is back: so is the robot"
    assert all(ln["robot_pose"] is not None and all(map(math.isfinite, ln["robot_pose"])) for ln in r.lines)
    assert r.report["counters"]["skipped_frames"] == 0


def test_odometry_frozen_at_standstill_while_commanded_to_move_keeps_every_estimate_finite() -> None:
    """The recorded robot stood still while the tree commanded it forward: odometry frozen at standstill, which no
    check can tell from standing still (the wheels of a robot pushing a wall read the same). The marker fixes hold
    the pose; nothing crashes, and the pose and the target's estimate stay finite and where they are."""
    r = run(frames())
    assert_alive(r)
    assert all(ln["cmd"][0] > 0.3 for ln in r.lines), "commanded to move throughout"
    assert r.ctx.localiser.stats.frozen_odometry == 0 and not r.ctx.localiser.stale(r.lines[-1]["t"])
    for ln in r.lines:
        assert np.allclose(ln["robot_pose"][:2], START[:2], atol=0.05)
        assert ln["target_est"] is not None and np.allclose(ln["target_est"], TARGET, atol=0.3)
