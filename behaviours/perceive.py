"""Perception behaviours: check the frame, localise, keep or acquire the target (Luo et al. Algorithm 1),
project it into the world, and map obstacles from depth.

Algorithm 1 in tree form: while locked, KCF tracks and every frame is verified by pHash/Hamming
against the last accepted patch and by the IoU with the last box; the detector runs every N frames
to confirm the lock and to correct the box size (KCF never changes it). A failed verification, or
a tracker failure, drops the lock and the detector re-initialises the tracker in the same tick.
A tick without the target makes it coasting, then lost (``perception.target_state``, ``[mission.target]``).
"""

from __future__ import annotations

import math

import numpy as np
import py_trees

from behaviours.context import (
    BODIES,
    CLOCK,
    DETECTIONS,
    FRAME,
    FRAME_LAST_GOOD_T,
    FRAME_SKIPPED,
    FREE_SPACE,
    LOCALISATION_OK,
    MAP_GRID,
    MAP_OBJECTS,
    OBSTACLE_MEMORY,
    PER_FRAME,
    ROBOT_COV,
    ROBOT_POSE,
    STATIC_SPACE,
    TARGET_BOX,
    TARGET_DEPTH,
    TARGET_ESTIMATE,
    TARGET_EVER_SEEN,
    TARGET_LAST_KNOWN,
    TARGET_LAST_SEEN_T,
    TARGET_LAST_VELOCITY,
    TARGET_LOCKED,
    TARGET_RAY,
    TARGET_SOURCE,
    TARGET_STATUS,
    TARGET_VELOCITY,
    TARGET_WORLD,
    TRACKER,
    VERIFY,
    MissionBehaviour,
    Stopwatch,
)
from perception.cameras import body_to_world
from perception.detectors.background import DetectionTimedOut
from perception.mapping.grid import beam_ends
from perception.obstacles import free_space_from_depth
from perception.projection import box_depth, project_box
from perception.target_state import REACQUIRING, TRACKING, UNSEEN_STATES, estimate_is_fresh, unseen_state
from perception.trackers.base import checked_answer
from perception.verification import iou

Status = py_trees.common.Status


def _one_line(exc: BaseException) -> str:
    """An exception as one short line for a feedback message."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0][:160]}" if text else type(exc).__name__


def _finite_time(t: object) -> bool:
    try:
        return math.isfinite(t)  # type: ignore[arg-type]
    except TypeError:
        return False


def _image_ok(img: object, info) -> bool:
    """A uint8 grey (HxW, HxWx1) or BGR (HxWx3) image of the camera's size: what every consumer downstream takes."""
    return (isinstance(img, np.ndarray) and img.dtype == np.uint8 and img.shape[:2] == (info.height, info.width)
            and (img.ndim == 2 or (img.ndim == 3 and img.shape[2] in (1, 3))))


class CheckFrame(MissionBehaviour):
    """A frame without the camera image, of the wrong type, out of order or without a finite time, or whose depth
    image is not the camera's (HxW float metres), is skipped and counted: nothing downstream sees it, so no bad
    input can crash the tick or poison a filter (a NaN time would reach every one)."""

    READS = (FRAME, CLOCK)
    WRITES = (FRAME_LAST_GOOD_T, FRAME_SKIPPED)

    def update(self) -> Status:
        frame = self.get(FRAME)
        cam = self.ctx.config.camera
        img = None if frame is None else frame.images.get(cam)
        info = self.ctx.camera
        problem = None
        if frame is None:
            problem = "no frame"
        elif img is None:
            problem = f"frame has no '{cam}' image"
        elif not _image_ok(img, info):
            problem = f"'{cam}' image is not {info.width}x{info.height} uint8 grey or BGR"
        elif not _finite_time(frame.t):
            problem = f"frame time {frame.t!r} is not a finite number"
        elif frame.t < self.get(FRAME_LAST_GOOD_T, -math.inf):
            problem = f"frame time {frame.t} goes backwards"
        elif frame.depth is not None and not (isinstance(frame.depth, np.ndarray) and frame.depth.dtype.kind == "f"
                                              and frame.depth.shape == (info.height, info.width)):
            problem = f"depth is not a {info.width}x{info.height} float image (metres)"
        if problem:
            self.ctx.counters.skipped_frames += 1
            self.set(FRAME_SKIPPED, self.ctx.counters.skipped_frames)
            self.feedback_message = f"skipped: {problem}"
            return Status.FAILURE
        self.set(FRAME_LAST_GOOD_T, frame.t)
        self.feedback_message = f"t={frame.t:.2f}"
        return Status.SUCCESS


class SkipFrame(MissionBehaviour):
    """After a skipped frame: clear what a frame says (``PER_FRAME``), so nothing acts on the last frame's box;
    the target coasts on the filter's prediction at this tick's time.

    A clock that jumped back past the watchdog's time-out (a camera or a bag restarting its stamps) leaves every
    frame skipped until it catches up, and the watchdog, which measures the age of the last good frame on that
    clock, would see a negative age and never fire: the pose is for a time this clock has not reached, so
    localisation is not OK (the watchdog stops the robot) until a good frame comes. So for a clock that is no
    number (NaN): every timeout on it would never expire."""

    READS = (CLOCK, FRAME_LAST_GOOD_T)
    WRITES = (*PER_FRAME, LOCALISATION_OK)

    def update(self) -> Status:
        for key in PER_FRAME:
            self.set(key, None)
        tf, now = self.ctx.target_filter, self.get(CLOCK)
        if now is not None and (not _finite_time(now) or self.get(FRAME_LAST_GOOD_T, -math.inf) - now
                                > self.ctx.config.watchdog.frame_timeout_s):
            self.set(LOCALISATION_OK, False)
            self.feedback_message = f"frame skipped: clock {now!r} is behind the pose's time or no number"
            return Status.SUCCESS
        if now is not None and tf.estimate() is not None and estimate_is_fresh(tf.time_since_update(now),
                                                                                self.ctx.config.target):
            self.set(TARGET_ESTIMATE, tf.predict(now))
            self.set(TARGET_VELOCITY, tf.predict_velocity(now))
        self.feedback_message = "frame skipped: the target coasts" if self.get(TARGET_ESTIMATE) is not None \
            else "frame skipped"
        return Status.SUCCESS


class Localise(MissionBehaviour):
    """Kalman-fused robot pose: odometry and IMU predict, the marker localiser corrects (gated)."""

    READS = (FRAME, CLOCK)
    WRITES = (ROBOT_POSE, ROBOT_COV, LOCALISATION_OK)

    def update(self) -> Status:
        frame = self.get(FRAME)
        loc = self.ctx.localiser
        with Stopwatch(self.ctx, "localise"):
            loc.predict(frame.t, frame.odometry, frame.imu)
            if frame.marker is not None:
                loc.update_marker(frame.t, frame.marker)
        self.set(ROBOT_POSE, np.array(loc.pose, dtype=float))
        self.set(ROBOT_COV, np.array(loc.cov, dtype=float))
        ok = not loc.stale(frame.t)
        self.set(LOCALISATION_OK, ok)
        x, y, th = loc.pose
        self.feedback_message = f"pose ({x:.2f}, {y:.2f}, {math.degrees(th):.0f} deg){'' if ok else ' STALE'}"
        return Status.SUCCESS


class IsLocked(MissionBehaviour):
    READS = (TARGET_LOCKED,)

    def update(self) -> Status:
        return Status.SUCCESS if self.get(TARGET_LOCKED, False) else Status.FAILURE


class TrackStep(MissionBehaviour):
    """One KCF update; a tracker failure drops the lock. So does an answer that is no box inside the image (NaN,
    an empty or negative size, off the image, not a box at all) or an update that raises: it is counted
    (``tracker_rejects``), and the detector re-acquires in the same tick rather than the robot steering on it."""

    READS = (FRAME, TRACKER)
    WRITES = (TARGET_BOX, TARGET_SOURCE, TARGET_LOCKED)

    def update(self) -> Status:
        frame = self.get(FRAME)
        img = frame.images[self.ctx.config.camera]
        with Stopwatch(self.ctx, "track"):
            try:
                box, why = checked_answer(self.get(TRACKER).update(img), img.shape)
            except Exception as exc:  # a plugin's failure is one lost frame of tracking, not the end of the mission
                box, why = None, f"update raised {_one_line(exc)}"
        if box is None:
            self.ctx.counters.tracker_rejects += bool(why)
            self.set(TARGET_LOCKED, False)
            self.set(TARGET_BOX, None)
            self.feedback_message = f"tracker answer rejected: {why}" if why else "tracker lost the target"
            return Status.FAILURE
        self.set(TARGET_BOX, tuple(float(v) for v in box))
        self.set(TARGET_SOURCE, "tracker")
        self.feedback_message = f"box {tuple(round(v) for v in box)}"
        return Status.SUCCESS


class VerifyTrack(MissionBehaviour):
    """pHash/Hamming and IoU checks of Algorithm 1; fails (dropping the lock) when the track is wrong."""

    READS = (FRAME, TARGET_BOX)
    WRITES = (VERIFY, TARGET_LOCKED, TARGET_BOX)

    def __init__(self, name: str, ctx) -> None:
        super().__init__(name, ctx)
        self.looks_wrong = 0  # consecutive ticks whose box does not look like the target

    def update(self) -> Status:
        frame, box = self.get(FRAME), self.get(TARGET_BOX)
        img = frame.images[self.ctx.config.camera]
        cfg = self.ctx.config.tracking
        if self.ctx.verifier.frames_since_reset == 0:  # a new lock: odd looks before it do not count against it
            self.looks_wrong = 0
        with Stopwatch(self.ctx, "verify"):
            res = self.ctx.verifier.check(img, box)
            # Algorithm 1 compares with the last accepted patch only, so a slow slide onto the background passes
            # frame by frame; the look learnt at lock time catches it
            similarity = self.ctx.appearance.similarity(img, box)
        self.looks_wrong = self.looks_wrong + 1 if similarity < cfg.appearance_min else 0
        self.set(VERIFY, res)
        if res.checked and not res.ok:
            self.ctx.counters.verification_failures += 1
        if self.looks_wrong >= cfg.fail_limit:
            self.looks_wrong = 0
            self.set(TARGET_LOCKED, False)
            self.set(TARGET_BOX, None)
            self.feedback_message = f"track wrong: appearance {similarity:.2f} < {cfg.appearance_min}"
            return Status.FAILURE
        if res.track_wrong:
            self.set(TARGET_LOCKED, False)
            self.set(TARGET_BOX, None)
            self.feedback_message = f"track wrong: {res.reason}"
            return Status.FAILURE
        self.feedback_message = f"hamming {res.hamming}, iou {res.iou if res.iou is None else round(res.iou, 2)}"
        return Status.SUCCESS


def _class_detections(ctx, detections) -> list:
    return [d for d in detections if d.label == ctx.target_class]


def _box_ok(box) -> bool:
    try:
        x, y, w, h = (float(v) for v in box)
    except (TypeError, ValueError):
        return False
    return all(math.isfinite(v) for v in (x, y, w, h)) and w > 0 and h > 0


def _usable(ctx, found) -> list:
    """The detector's answer without what is not a detection with a box (not a list, a NaN or empty box): a
    garbage box must not reach the tracker, whose init refuses it. A garbage answer counts as a detector error."""
    try:
        out = [d for d in found if _box_ok(d.box)]
        bad = len(out) != len(found)
    except (TypeError, AttributeError):
        out, bad = [], True
    ctx.counters.detector_errors += bad
    return out


def _predicted_pixel_ok(ctx, bb_get, box) -> bool:
    """Does a box lie where the target can be (in the world, through depth)? While the target filter's prediction
    is fresh (``target.coast_s``), near that prediction; after, within a walk of ``tracking.reach_speed_mps`` from
    where it was last measured: a prediction run on for seconds says nothing of a target that turned back, and
    would veto the right detection for as long."""
    frame, pose = bb_get(FRAME), bb_get(ROBOT_POSE)
    tf = ctx.target_filter
    if tf.estimate() is None or frame.depth is None:
        return True
    sample = box_depth(frame.depth, box)
    if sample is None:
        return True  # nothing to contradict it
    est = project_box(box, sample, ctx.camera, pose, surface_offset_m=ctx.target_radius_m)
    cfg = ctx.config.tracking
    if estimate_is_fresh(tf.time_since_update(frame.t), ctx.config.target):
        mean, cov = tf.predict(frame.t)
        gate = cfg.gate_m + 2.0 * math.sqrt(max(np.trace(np.asarray(cov)), 0.0))
        return float(np.hypot(*(np.asarray(est.xy) - np.asarray(mean)))) <= gate
    last = bb_get(TARGET_LAST_KNOWN)
    if last is None:
        return True
    reach = cfg.gate_m + cfg.reach_speed_mps * max(0.0, frame.t - float(last[1]))
    return float(np.hypot(*(np.asarray(est.xy) - np.asarray(last[0])))) <= reach


class ConfirmLock(MissionBehaviour):
    """Every N frames the detector confirms the lock: it fixes the box size (KCF keeps it fixed) and
    replaces a drifting track only with a detection that looks like the target and lies where it
    should be, never with a bystander.

    With a background detector (``ctx.background_detector``) the detection runs beside the loop: the frame of
    tick k goes to the worker with the box the tracker had on it, and its detections are judged against that
    box and that frame when they come back (``detector.latency_ticks`` later), so that no tick waits for the
    network. A size correction then keeps the tracker's motion since; a re-initialisation takes the detection's
    box as it is (the track it replaces was wrong, its motion with it), a few pixels behind at walking pace.

    A detection that fails (raises) or, on the worker, runs past its time-out is counted (``detector_errors``,
    ``detector_timeouts``) and the track is kept: the tracker and its verification go on without the confirmation,
    and a stuck worker is handed nothing more until its call returns.
    """

    READS = (FRAME, TARGET_BOX, ROBOT_POSE, TRACKER, TARGET_LAST_KNOWN)
    WRITES = (TARGET_BOX, TARGET_SOURCE, DETECTIONS, BODIES)

    def update(self) -> Status:
        cfg = self.ctx.config.tracking
        frame, box = self.get(FRAME), self.get(TARGET_BOX)
        self.set(DETECTIONS, None)
        self.set(BODIES, None)
        img = frame.images[self.ctx.config.camera]
        due = frame.tick % cfg.confirm_every == 0
        background = self.ctx.background_detector
        if background is None:
            if not due:
                return Status.SUCCESS
            with Stopwatch(self.ctx, "detect"):
                try:
                    found = self.ctx.detector.detect(img)
                except Exception as exc:
                    return self._failed(exc)
                finally:
                    self.ctx.counters.detector_runs += 1
            return self._confirm(found, img, box, img, box)
        failed = None
        with Stopwatch(self.ctx, "detect_wait"):
            try:
                done = background.collect(frame.tick)
            except Exception as exc:
                done, failed = None, exc
        self.feedback_message = "confirming in the background" if background.busy else ""
        if failed is not None:
            self._failed(failed)
        stale = done is not None and frame.tick - done.tick > max(cfg.confirm_every, 2 * (background.latency_ticks
                                                                                          or 1))
        if done is not None and not stale:
            self._confirm(done.detections, img, box, *done.context)
        if due and not background.busy and background.submit(img, frame.tick, (img, box)):  # refused while stuck
            self.ctx.counters.detector_runs += 1
        return Status.SUCCESS

    def _failed(self, exc: Exception) -> Status:
        """A detection that raised or timed out: counted, and the track kept."""
        if isinstance(exc, DetectionTimedOut):
            self.ctx.counters.detector_timeouts += 1
        else:
            self.ctx.counters.detector_errors += 1
        self.feedback_message = f"confirm failed ({_one_line(exc)}): keeping the track"
        return Status.SUCCESS

    def _confirm(self, found, img, box, img_then, box_then) -> Status:
        """Judge the detections of the frame ``img_then`` (the tracker's box on it: ``box_then``) and act on the
        current frame ``img`` (box ``box``)."""
        cfg = self.ctx.config.tracking
        found = _usable(self.ctx, found)
        dets = _class_detections(self.ctx, found)
        self.set(DETECTIONS, dets)
        self.set(BODIES, found)
        if not dets:
            self.feedback_message = "confirm: no detection (keeping the track)"
            return Status.SUCCESS
        best = max(dets, key=lambda d: iou(d.box, box_then))
        overlap = iou(best.box, box_then)
        if overlap >= 0.5:
            w, h = box_then[2], box_then[3]
            if abs(best.box[2] - w) > cfg.resize_ratio * w or abs(best.box[3] - h) > cfg.resize_ratio * h:
                bx, by, bw, bh = best.box  # moved on with the track since its frame
                moved = (bx + box[0] - box_then[0], by + box[1] - box_then[1], bw, bh)
                self._reinit(img, moved, "box size corrected from the detection", source="detector")
            self.feedback_message = f"confirmed (iou {overlap:.2f})"
            self.ctx.appearance.learn(img_then, best.box)
            return Status.SUCCESS
        candidates = [d for d in dets if self.ctx.appearance.matches(img_then, d.box)
                      and _predicted_pixel_ok(self.ctx, self.get, d.box)]
        if candidates and not self.ctx.appearance.matches(img_then, box_then):
            pick = max(candidates, key=lambda d: self.ctx.appearance.similarity(img_then, d.box))
            self._reinit(img, pick.box, "track disagreed with a matching detection")
            return Status.SUCCESS
        self.feedback_message = "confirm: detections disagree but none is the target (keeping the track)"
        return Status.SUCCESS

    def _reinit(self, img, box, why: str, source: str = "reinit") -> None:
        self.get(TRACKER).reinit(img, box)
        self.ctx.verifier.reset(img, box)
        self.ctx.counters.reinitialisations += source == "reinit"
        self.set(TARGET_BOX, tuple(float(v) for v in box))
        self.set(TARGET_SOURCE, source)
        self.feedback_message = f"re-initialised: {why}"


class Acquire(MissionBehaviour):
    """Detect, choose the target among the detections, and (re-)initialise the tracker on it.

    A detection that raises, or times out, is counted and this tick has no detection (no target: it coasts, or
    waits). A live run (``latency_ticks`` None) detects on the background worker and waits at most its time-out, so
    a hung detector cannot hang the tick; once it is stuck nothing more is asked of it until its call returns.
    """

    READS = (FRAME, CLOCK, ROBOT_POSE, TARGET_EVER_SEEN, TARGET_STATUS, TARGET_LAST_KNOWN)
    WRITES = (TARGET_BOX, TARGET_SOURCE, TARGET_LOCKED, DETECTIONS, BODIES, TARGET_EVER_SEEN, TARGET_STATUS,
              TARGET_LAST_SEEN_T, TRACKER)

    def _detect(self, img) -> list:
        background = self.ctx.background_detector
        if background is None:
            return self.ctx.detector.detect(img)
        if background.latency_ticks is None:
            return background.detect_now(img)
        background.drain()  # the lock it was confirming is gone; one call at a time
        return self.ctx.detector.detect(img)

    def update(self) -> Status:
        frame = self.get(FRAME)
        img = frame.images[self.ctx.config.camera]
        background = self.ctx.background_detector
        self.set(DETECTIONS, None)  # until it has run: not the last tick's
        self.set(BODIES, None)
        if background is not None and background.stuck:
            self.feedback_message = "detector stuck (past its time-out): no detection"
            return Status.FAILURE
        with Stopwatch(self.ctx, "detect"):
            try:
                found = _usable(self.ctx, self._detect(img))
            except DetectionTimedOut as exc:
                self.ctx.counters.detector_timeouts += 1
                self.feedback_message = f"detection timed out: {exc}"
                return Status.FAILURE
            except Exception as exc:  # a plugin's failure is one frame without a detection, not the end
                self.ctx.counters.detector_errors += 1
                self.feedback_message = f"detector failed: {_one_line(exc)}"
                return Status.FAILURE
            finally:
                self.ctx.counters.detector_runs += 1
        dets = _class_detections(self.ctx, found)
        self.set(DETECTIONS, dets)
        self.set(BODIES, found)
        ever = self.get(TARGET_EVER_SEEN, False)
        if ever:
            dets = [d for d in dets if self.ctx.appearance.matches(img, d.box)
                    and _predicted_pixel_ok(self.ctx, self.get, d.box)]
        if not dets:
            self.feedback_message = "no detection of the target"
            return Status.FAILURE
        if ever:
            pick = max(dets, key=lambda d: self.ctx.appearance.similarity(img, d.box) + 0.2 * d.score)
        else:  # first lock: the most confident detection, nearest the image centre on ties
            cx = self.ctx.camera.cx
            pick = max(dets, key=lambda d: d.score - 0.1 * abs(d.box[0] + d.box[2] / 2 - cx) / cx)
        tracker = self.get(TRACKER)
        if tracker is None:
            tracker = self.ctx.tracker_factory()
            tracker.init(img, pick.box)
            self.set(TRACKER, tracker)
        else:
            tracker.reinit(img, pick.box)
        self.ctx.verifier.reset(img, pick.box)
        if not ever:
            self.ctx.appearance.learn(img, pick.box)
        else:
            self.ctx.counters.reacquisitions += self.get(TARGET_STATUS) in UNSEEN_STATES
            self.ctx.counters.reinitialisations += 1
        self.set(TARGET_EVER_SEEN, True)
        self.set(TARGET_LOCKED, True)
        self.set(TARGET_BOX, tuple(float(v) for v in pick.box))
        self.set(TARGET_SOURCE, "detector" if not ever else "reinit")
        self.set(TARGET_STATUS, REACQUIRING if ever else TRACKING)
        self.set(TARGET_LAST_SEEN_T, self.get(CLOCK))
        self.feedback_message = f"locked on {pick.label} {pick.score:.2f}"
        return Status.SUCCESS


class NoTarget(MissionBehaviour):
    """Neither tracker nor detector has the target this tick: waiting, coasting or lost
    (``perception.target_state``)."""

    READS = (CLOCK, TARGET_EVER_SEEN, TARGET_LAST_SEEN_T)
    WRITES = (TARGET_BOX, TARGET_SOURCE, TARGET_STATUS)

    def update(self) -> Status:
        self.set(TARGET_BOX, None)
        self.set(TARGET_SOURCE, None)
        ever = self.get(TARGET_EVER_SEEN, False)
        unseen_s = self.get(CLOCK, 0.0) - self.get(TARGET_LAST_SEEN_T, -math.inf)
        status = unseen_state(ever, unseen_s, self.ctx.config.target)
        self.set(TARGET_STATUS, status)
        self.feedback_message = "waiting for a first detection" if not ever else \
            f"target {status} (unseen for {unseen_s:.2f} s)"
        return Status.SUCCESS


class MarkTracking(MissionBehaviour):
    READS = (CLOCK,)
    WRITES = (TARGET_STATUS, TARGET_LAST_SEEN_T)

    def update(self) -> Status:
        self.set(TARGET_STATUS, TRACKING)
        self.set(TARGET_LAST_SEEN_T, self.get(CLOCK))
        return Status.SUCCESS


class EstimateTarget(MissionBehaviour):
    """The ranging source on the box (depth image, thermal stereo, or a bearing only), Luo eq. 3-5 into the
    world, then the constant-velocity target filter."""

    READS = (FRAME, TARGET_BOX, ROBOT_POSE, ROBOT_COV)
    WRITES = (TARGET_WORLD, TARGET_ESTIMATE, TARGET_VELOCITY, TARGET_LAST_KNOWN, TARGET_LAST_VELOCITY, TARGET_DEPTH,
              TARGET_RAY)

    def update(self) -> Status:
        frame, box = self.get(FRAME), self.get(TARGET_BOX)
        tf = self.ctx.target_filter
        world = sample = ray = None
        with Stopwatch(self.ctx, "estimate"):
            if box is not None:
                m = self.ctx.ranging.measure(frame, box, self.ctx.camera, self.get(ROBOT_POSE), self.get(ROBOT_COV),
                                             self.ctx.target_radius_m)
                world, sample, ray = m.world, m.depth, m.ray
                if world is not None and tf.update(frame.t, world.xy, world.cov, origin=self.get(ROBOT_POSE)[:2]):
                    self.set(TARGET_LAST_KNOWN, (np.array(world.xy, dtype=float), frame.t))
                    self.set(TARGET_LAST_VELOCITY, tf.predict_velocity(frame.t))
        self.set(TARGET_WORLD, world)
        self.set(TARGET_DEPTH, sample)
        self.set(TARGET_RAY, ray)
        est = vel = None
        if tf.estimate() is not None and estimate_is_fresh(tf.time_since_update(frame.t), self.ctx.config.target):
            est, vel = tf.predict(frame.t), tf.predict_velocity(frame.t)
        self.set(TARGET_ESTIMATE, est)
        self.set(TARGET_VELOCITY, vel)
        if est is not None:
            self.feedback_message = f"target at ({est[0][0]:.2f}, {est[0][1]:.2f})"
        else:
            self.feedback_message = "bearing only" if ray is not None else "no estimate"
        return Status.SUCCESS


class MapObstacles(MissionBehaviour):
    """Free space by bearing from the depth image, with the floor and the target itself removed; what is
    static goes into the obstacle memory.

    The memory holds what the robot has passed and no longer sees, so it must hold only what stays put:
    the target and every detected person or robot are left out of it (they are obstacles only where the
    robot sees them now, in this tick's free space), and remembered cells that the depth image now sees
    through are forgotten (someone who walked away, a body no detector boxed).
    """

    READS = (FRAME, TARGET_BOX, ROBOT_POSE, TARGET_DEPTH, BODIES)
    WRITES = (FREE_SPACE, STATIC_SPACE, OBSTACLE_MEMORY)  # adds to the memory

    BODY_BOXES_S = 0.5  # a detector's boxes stand for the bodies this long after it ran (it runs every few frames)
    BODY_BOX_GROWTH = 0.25  # ... grown by this share each way, for the motion since

    def __init__(self, name: str, ctx) -> None:
        super().__init__(name, ctx)
        self.bodies: list[tuple[float, float, float, float]] = []
        self.bodies_t = -math.inf

    def body_boxes(self, t: float, target_box) -> list[tuple[float, float, float, float]]:
        """The boxes of every body in view (people and robots, whatever the target's class): this tick's
        detections, or the last run's (grown), and the target."""
        dets = self.get(BODIES)
        if dets is not None:
            self.bodies, self.bodies_t = [tuple(d.box) for d in dets], t
        boxes = []
        if t - self.bodies_t <= self.BODY_BOXES_S:
            g = self.BODY_BOX_GROWTH if dets is None else 0.0
            boxes = [(x - g * w, y - g * h, w * (1 + 2 * g), h * (1 + 2 * g)) for x, y, w, h in self.bodies]
        if target_box is not None:
            boxes.append(tuple(target_box))
        return boxes

    def update(self) -> Status:
        frame, box = self.get(FRAME), self.get(TARGET_BOX)
        bodies = self.body_boxes(frame.t, box)  # every tick, so the boxes stay fresh between maps
        if frame.depth is None:
            self.set(FREE_SPACE, None)
            self.set(STATIC_SPACE, None)
            return Status.SUCCESS
        if frame.tick % self.ctx.config.avoid.map_every and self.get(FREE_SPACE) is not None:
            return Status.SUCCESS  # obstacles move little in one frame: keep the last map
        with Stopwatch(self.ctx, "obstacles"):
            depth = frame.depth
            sample = self.get(TARGET_DEPTH)
            if box is not None and sample is not None:  # the target is no obstacle; what stands before it is
                depth = depth.copy()
                x0, y0 = max(int(box[0]), 0), max(int(box[1]), 0)
                region = depth[y0:int(box[1] + box[3]) + 1, x0:int(box[0] + box[2]) + 1]
                with np.errstate(invalid="ignore"):
                    region[region > sample.depth_m - 0.35] = np.nan
            cfg = self.ctx.obstacle_config
            free = free_space_from_depth(depth, self.ctx.camera, cfg)
            static = free_space_from_depth(depth, self.ctx.camera, cfg, exclude=bodies) if bodies else free
            memory = self.get(OBSTACLE_MEMORY)
            if memory is not None:
                pose = self.get(ROBOT_POSE)
                memory.forget_seen_through(free, pose)
                memory.add(frame.t, static.points_body, pose)
        self.set(FREE_SPACE, free)
        self.set(STATIC_SPACE, static)
        near = float(np.min(free.ranges_m)) if len(free.ranges_m) else math.inf
        self.feedback_message = f"nearest obstacle {near:.2f} m"
        return Status.SUCCESS


class UpdateMap(MissionBehaviour):
    """The occupancy grid from what the robot sees: each free-space sector of the depth image as a beam (a
    return where an obstacle is, free to the depth range where none is), and any laser scan; the target's
    last known position as an object in the map."""

    READS = (FRAME, STATIC_SPACE, ROBOT_POSE, TARGET_LAST_KNOWN)
    WRITES = (MAP_GRID, MAP_OBJECTS)  # updates both

    def __init__(self, name: str, ctx) -> None:
        super().__init__(name, ctx)
        self.last_free = None
        self.last_known_t = None

    def update(self) -> Status:
        grid = self.get(MAP_GRID)
        if grid is None:
            return Status.SUCCESS
        # without the detected bodies: people and robots walk on, and a wall left where one stood would turn
        # the way to the target's last known position into a dead end
        frame, pose, free = self.get(FRAME), self.get(ROBOT_POSE), self.get(STATIC_SPACE)
        with Stopwatch(self.ctx, "map"):
            if free is not None and free is not self.last_free:  # MapObstacles rebuilds it every map_every frames
                self.last_free = free
                # the obstacle points themselves as returns (a sector's range sits on its centre line, up to
                # range x half-width off), and sectors seen free to the depth range as beams without one
                open_ = ~free.unknown & np.isinf(free.ranges_m)
                ends, hit = beam_ends(pose[:2], pose[2] + free.bearings_rad[open_],
                                      np.full(int(open_.sum()), np.nan), free.max_range_m, free.max_range_m)
                pts = free.points_body if free.points_body is not None else np.zeros((0, 2))
                if len(pts) > 400:
                    pts = pts[:: len(pts) // 400 + 1]
                r_wb, t_wb = body_to_world(pose)
                world = pts @ r_wb[:2, :2].T + t_wb[:2]
                grid.update_scan(pose[:2], np.vstack([ends, world]),
                                 np.concatenate([hit, np.ones(len(world), bool)]))
            for scan in frame.scans.values():
                info = scan.info
                r_wb, t_wb = body_to_world(pose)
                origin = (r_wb @ np.asarray(info.mount_m, float) + t_wb)[:2]
                angles = pose[2] + info.yaw_rad + info.angle_min + info.angle_increment * np.arange(len(scan.ranges))
                ends, hit = beam_ends(origin, angles, scan.ranges, info.range_max, grid.config.max_free_range_m)
                grid.update_scan(origin, ends, hit)
        last = self.get(TARGET_LAST_KNOWN)
        objects = self.get(MAP_OBJECTS)
        if last is not None and objects is not None and last[1] != self.last_known_t:
            self.last_known_t = last[1]
            objects.set_last_known_target(last[0], last[1])
        self.feedback_message = f"{grid.scans} updates"
        return Status.SUCCESS
