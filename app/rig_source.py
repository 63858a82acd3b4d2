"""A rig's cameras as the mission's frame source (``app.robot_io.FrameSource``), and the odometry it lacks.

A camera-only rig has no wheel encoders and no marker: the robot runs in its odometry frame, its pose
being its own commands integrated (:class:`CommandOdometry`), which the drive side (:class:`OdometrySink`)
feeds and the frame source reads. That pose drifts with every wheel slip and every command the drive did
not execute as asked; the mission follows the target relative to the robot, which such a pose serves, but
a map or a last known position is only as good as that dead reckoning.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, Protocol

import cv2
import numpy as np

from app.rig import ROS2_KINDS, CameraSpec, Rig, image_names
from app.robot_io import STOP, Command, CommandSink, NullSink, RobotDescription, SourceInfo
from app.sources.base import CameraSource, ReadFailed, SourceError, TimedReader
from app.sources.registry import create_source
from perception.cameras import PinholeCamera
from perception.depth import DepthSource
from perception.frames import CameraInfo, FrameBundle, ImuSample, Odometry


class CommandOdometry:
    """Dead reckoning from the commands sent: each command is taken to act until the next one."""

    def __init__(self, start: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        self.x, self.y, self.theta = (float(v) for v in start)
        self.command: Command = STOP
        self.t: float | None = None

    def set_command(self, command: Command) -> None:
        self.command = tuple(float(v) for v in command)  # type: ignore[assignment]

    def advance(self, t: float) -> Odometry:
        """The pose at ``t``: the last command integrated since the previous call (midpoint heading)."""
        vx, vy, wz = self.command
        dt = 0.0 if self.t is None else max(0.0, t - self.t)
        mid = self.theta + 0.5 * wz * dt
        self.x += (vx * math.cos(mid) - vy * math.sin(mid)) * dt
        self.y += (vx * math.sin(mid) + vy * math.cos(mid)) * dt
        self.theta = math.atan2(math.sin(self.theta + wz * dt), math.cos(self.theta + wz * dt))
        self.t = t if self.t is None else max(self.t, t)
        return Odometry(self.x, self.y, self.theta, vx, vy, wz)

    def imu(self) -> ImuSample:
        """The yaw rate commanded (so the localiser's gyro and its odometry agree)."""
        return ImuSample(float(self.command[2]), 0.0, 0.0)


class OdometrySource(Protocol):
    """Where a rig's pose comes from: its commands integrated (:class:`CommandOdometry`), or the robot's own
    odometry (``app.ros2.bridge.Ros2Odometry``). ``advance(t)`` is None when no new reading came."""

    def advance(self, t: float) -> Odometry | None: ...

    def imu(self) -> ImuSample | None: ...


class OdometrySink:
    """The drive side of a camera-only rig: tells the odometry what was commanded, then the drive (null)."""

    def __init__(self, odometry: CommandOdometry, inner: CommandSink | None = None) -> None:
        self.odometry = odometry
        self.inner: CommandSink = inner or NullSink()

    def send(self, robot: str, command: Command) -> None:
        self.odometry.set_command(command)
        self.inner.send(robot, command)

    def stop(self, robot: str) -> None:
        self.odometry.set_command(STOP)
        self.inner.stop(robot)

    def close(self) -> None:
        self.inner.close()


class _Camera:
    """One opened rig camera: its plugin behind a read deadline, its failures counted."""

    def __init__(self, spec: CameraSpec, rate_hz: float, ros2: Any = None) -> None:
        self.spec = spec
        given = {"link": ros2} if spec.kind in ROS2_KINDS else {}
        self.plugin: CameraSource = create_source(spec.kind, camera=spec.name, source=spec.source, rate_hz=rate_hz,
                                                  **given, **spec.options)
        self.read = TimedReader(self.plugin.read, spec.read_timeout_s, f"camera {spec.name!r}")
        self.failures = 0  # all run long
        self.in_a_row = 0
        self.maps: tuple[np.ndarray, np.ndarray] | None = None
        self.depth: DepthSource | None = None  # built once, from the first frame's size (depth_camera)
        self.raw: tuple[np.ndarray, np.ndarray] | None = None  # this tick's unrectified pair, for the matcher

    def close(self) -> None:
        self.read.close()
        if not self.read.busy:  # a stuck read's thread still holds the capture: releasing it under that read
            self.plugin.close()  # can crash the driver, so it is left to the process's exit


def depth_camera(spec: CameraSpec, images: Mapping[str, np.ndarray], modality: str
                 ) -> tuple[dict[str, CameraInfo], DepthSource]:
    """A stereo camera with ``depth``: its plugin, built once on the stereo calibration (any format
    stereo_formats reads, a ZED file at the frames' resolution), and the CameraInfo of the *rectified* pair:
    the left one's intrinsics are those of the rectified left image the depth map is aligned with
    (``has_depth``), the right one sits a baseline to its right."""
    from perception.calibration import CalibrationError
    from perception.calibration.stereo_formats import load_stereo_calibration
    from perception.cameras import mount_rotation
    from perception.depth import DepthError, create_depth

    names = image_names(spec)
    h, w = images[names[0]].shape[:2]
    try:
        cal = load_stereo_calibration(spec.calibration, image_size=(w, h))
        plugin = create_depth(spec.depth, calibration=cal, **spec.depth_options)
    except (CalibrationError, DepthError) as exc:
        raise SourceError(f"camera {spec.name!r}: {exc}") from None
    for n in names:
        if images[n].shape[:2] != (cal.height, cal.width):
            raise SourceError(f"camera {spec.name!r}: frames are {images[n].shape[1]}x{images[n].shape[0]}, the "
                              f"calibration is for {cal.width}x{cal.height}")
    rect = plugin.rectification  # type: ignore[attr-defined]
    yaw = math.radians(spec.yaw_deg)
    p1, p2 = rect.P1, rect.P2
    left = PinholeCamera(w, h, float(p1[0, 0]), float(p1[1, 1]), float(p1[0, 2]), float(p1[1, 2]))
    right = PinholeCamera(w, h, float(p2[0, 0]), float(p2[1, 1]), float(p2[0, 2]), float(p2[1, 2]))
    c_right = rect.R1 @ (-cal.R.T @ cal.T.reshape(3))  # the right camera's centre in the rectified left frame
    mount_r = np.asarray(spec.mount_m, dtype=np.float64) + mount_rotation("pinhole", yaw) @ c_right
    return {names[0]: left.info(names[0], spec.mount_m, yaw, modality, has_depth=True),
            names[1]: right.info(names[1], tuple(mount_r), yaw, modality)}, plugin


def rgbd_camera(spec: CameraSpec, images: Mapping[str, np.ndarray], modality: str
                ) -> tuple[dict[str, CameraInfo], DepthSource, tuple[np.ndarray, np.ndarray] | None]:
    """An RGB-D camera: the colour image's CameraInfo (it carries the depth map), the ``rgbd`` plugin, and
    the colour camera's undistortion maps where it is distorted. With a stereo calibration (colour left,
    depth right) the plugin registers the depth into the colour image; otherwise the depth comes aligned."""
    from perception.calibration import CalibrationError
    from perception.calibration.calibration_file import load_calibration
    from perception.calibration.stereo_formats import load_stereo_calibration
    from perception.depth import DepthError, create_depth

    name = spec.name
    h, w = images[name].shape[:2]
    yaw = math.radians(spec.yaw_deg)
    maps = None
    registration = None
    try:
        if spec.hfov_deg is not None:
            camera = PinholeCamera.from_hfov(w, h, spec.hfov_deg)
        else:
            cal = load_calibration(spec.calibration)
            if len(cal.cameras) == 1:
                c = cal.camera()
                k, dist = c.K, np.asarray(c.dist, dtype=np.float64).reshape(-1)
            else:
                registration = load_stereo_calibration(spec.calibration, image_size=(w, h))
                k, dist = registration.K_left, registration.dist_left
            camera = PinholeCamera(w, h, float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]))
            if np.any(np.abs(dist) > 1e-9):
                maps = cv2.initUndistortRectifyMap(k, dist, None, k, (w, h), cv2.CV_32FC1)
        plugin = create_depth(spec.depth, registration=registration, **spec.depth_options)
    except (CalibrationError, DepthError, OSError) as exc:
        raise SourceError(f"camera {name!r}: {exc}") from None
    if (camera.width, camera.height) != (w, h) or (spec.width or w, spec.height or h) != (w, h):
        raise SourceError(f"camera {name!r}: frames are {w}x{h}, the calibration or the rig says otherwise")
    return {name: camera.info(name, spec.mount_m, yaw, modality, has_depth=True)}, plugin, maps


def camera_infos(spec: CameraSpec, images: Mapping[str, np.ndarray], modality: str, plugin: Any = None
                 ) -> tuple[dict[str, CameraInfo], tuple[np.ndarray, np.ndarray] | None]:
    """Each image's CameraInfo (hfov pinhole, the calibration file, or the camera's own CameraInfo topic for a
    ros2_image camera given neither) and, for a distorted single camera, the undistortion maps (the
    calibration's model is that of the undistorted image)."""
    names = image_names(spec)
    yaw = math.radians(spec.yaw_deg)
    for n in names:
        h, w = images[n].shape[:2]
        if (spec.width or w, spec.height or h) != (w, h):
            raise SourceError(f"camera {spec.name!r}: frames are {w}x{h}, the rig says {spec.width}x{spec.height}")
    if spec.hfov_deg is not None:
        out = {}
        for n in names:
            h, w = images[n].shape[:2]
            out[n] = PinholeCamera.from_hfov(w, h, spec.hfov_deg).info(n, spec.mount_m, yaw, modality)
        return out, None
    if not spec.calibration and hasattr(plugin, "intrinsics"):
        return _topic_intrinsics(spec, images, modality, plugin)
    from perception.calibration import CalibrationError
    from perception.calibration.calibration_file import load_calibration

    try:
        cal = load_calibration(spec.calibration)
        if len(names) == 2:
            left, right = cal.stereo_camera_infos(spec.mount_m, yaw, modality, names)  # type: ignore[arg-type]
            infos = {names[0]: left, names[1]: right}
            maps = None
        else:
            c = cal.camera()
            infos = {names[0]: c.camera_info(spec.mount_m, yaw, modality, names[0])}
            maps = c.undistort_maps() if c.model == "pinhole" and np.any(np.abs(c.dist) > 1e-9) else None
    except CalibrationError as exc:
        raise SourceError(f"camera {spec.name!r}: {exc}") from None
    for n, info in infos.items():
        h, w = images[n].shape[:2]
        if (info.width, info.height) != (w, h):
            raise SourceError(f"camera {spec.name!r}: frames are {w}x{h}, the calibration is for "
                              f"{info.width}x{info.height}")
    return infos, maps


def _topic_intrinsics(spec: CameraSpec, images: Mapping[str, np.ndarray], modality: str, plugin: Any
                      ) -> tuple[dict[str, CameraInfo], tuple[np.ndarray, np.ndarray] | None]:
    """A ros2_image camera's intrinsics from its CameraInfo topic (plumb_bob distortion undistorted here)."""
    got = plugin.intrinsics()
    h, w = images[spec.name].shape[:2]
    if got is None:
        raise SourceError(f"camera {spec.name!r}: no CameraInfo on {plugin.info_topic!r} (give hfov_deg or "
                          "calibration, or publish it)")
    if (got.width, got.height) != (w, h):
        raise SourceError(f"camera {spec.name!r}: frames are {w}x{h}, its CameraInfo says {got.width}x{got.height}")
    k = np.asarray(got.K, dtype=np.float64).reshape(3, 3)
    if not (np.all(np.isfinite(k)) and k[0, 0] > 0 and k[1, 1] > 0):
        raise SourceError(f"camera {spec.name!r}: its CameraInfo has no usable K ({k.reshape(-1).tolist()})")
    dist = np.asarray(got.D, dtype=np.float64).reshape(-1)
    maps = None
    if dist.size and np.any(np.abs(dist) > 1e-9):
        if got.distortion_model not in ("plumb_bob", "rational_polynomial"):
            raise SourceError(f"camera {spec.name!r}: distortion model {got.distortion_model!r} is not one OpenCV's "
                              "pinhole undistortion takes (plumb_bob, rational_polynomial)")
        maps = cv2.initUndistortRectifyMap(k, dist, None, k, (w, h), cv2.CV_32FC1)
    cam = PinholeCamera(w, h, float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]))
    return {spec.name: cam.info(spec.name, spec.mount_m, math.radians(spec.yaw_deg), modality)}, maps


class RigSource:
    """The rig's cameras, read once a tick, as one robot's FrameBundle.

    Opening is done here, so a camera that cannot be opened fails at start-up naming itself. A read that
    fails (``ReadFailed``, or any error of the plugin's once running) or passes its deadline leaves that camera's
    image out of the tick (the tree skips the frame and counts it; its watchdog stops the robot while frames stay
    away); ``max_failures`` in a row end the run.
    """

    def __init__(self, rig: Rig, odometry: OdometrySource | None = None,
                 start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0), ros2: Any = None) -> None:
        self.rig = rig
        self.odometry: OdometrySource = odometry or CommandOdometry()
        self.ros2 = ros2  # the rig's Ros2Link, for ros2_image cameras
        self.cameras: list[_Camera] = []
        self.ended: str | None = None  # why the source gave up (failed reads)
        self.finished = False  # a camera's file came to its end
        first: dict[str, np.ndarray] = {}
        infos: dict[str, CameraInfo] = {}
        t0: float | None = None
        try:
            for spec in rig.cameras:
                cam = _Camera(spec, rig.rate_hz, ros2)
                self.cameras.append(cam)
                got = self._first(cam)
                t0 = got[0] if t0 is None else t0
                if spec.kind == "rgbd":
                    found, cam.depth, cam.maps = rgbd_camera(spec, got[1], cam.plugin.modality)
                elif spec.depth:
                    found, cam.depth = depth_camera(spec, got[1], cam.plugin.modality)
                else:
                    found, cam.maps = camera_infos(spec, got[1], cam.plugin.modality, cam.plugin)
                span = getattr(cam.plugin, "temp_range_c", None)  # thermal: what grey 0 and 255 stand for
                if span is not None:
                    found = {n: dataclasses.replace(i, temp_range_c=span) for n, i in found.items()}
                infos.update(found)
                first.update(self._undistort(cam, got[1]))
        except BaseException:
            self.close()
            raise
        # the depth map is the tracking camera's: a depth camera whose left image the mission tracks
        self._depth_cam = next((c for c in self.cameras if c.depth is not None
                                and image_names(c.spec)[0] == rig.mission.camera), None)
        self._pending: tuple[float, dict[str, np.ndarray]] | None = (t0 or 0.0, first)
        self.tick = 0
        self.last_t = t0 or 0.0
        robot = RobotDescription(cameras=infos, start_pose=start_pose)
        self.info = SourceInfo(name=rig.name, robots={rig.robot: robot}, n_ticks=None,
                               target_class=rig.mission.detector.target_class or "person", has_truth=False,
                               source=rig.path)

    @staticmethod
    def _first(cam: _Camera) -> tuple[float | None, dict[str, np.ndarray]]:
        """The first frame, which gives the image sizes: a camera that gives none cannot run."""
        for _ in range(max(1, cam.spec.max_failures)):
            try:
                got = cam.read()
            except ReadFailed:
                cam.failures += 1
                continue
            if got is not None:
                return got
            break
        raise SourceError(f"camera {cam.spec.name!r}: no frame from {cam.spec.source!r}")

    @staticmethod
    def _undistort(cam: _Camera, images: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Undistorted images, or for a depth camera the rectified pair (the depth map's geometry), the raw
        pair kept aside for the matcher (which rectifies its own grey copies); an RGB-D camera's colour image
        alone, its depth image kept aside for its plugin (which gives it the colour image's raw geometry, so
        the map is undistorted as the colour image is, nearest-neighbour)."""
        if cam.spec.kind == "rgbd":
            colour, raw_depth = images[cam.spec.name], images[f"{cam.spec.name}_depth"]
            cam.raw = (colour, raw_depth)
            if cam.maps is not None:
                colour = cv2.remap(colour, *cam.maps, cv2.INTER_LINEAR)
            return {cam.spec.name: colour}
        if cam.depth is not None:
            names = image_names(cam.spec)
            cam.raw = (images[names[0]], images[names[1]])
            left, right = cam.depth.rectification.rectify(*cam.raw)  # type: ignore[attr-defined]
            return {names[0]: left, names[1]: right}
        if cam.maps is None:
            return images
        return {n: cv2.remap(img, *cam.maps, cv2.INTER_LINEAR) for n, img in images.items()}

    @property
    def read_failures(self) -> dict[str, int]:
        return {c.spec.name: c.failures for c in self.cameras}

    def read(self) -> dict[str, FrameBundle] | None:
        if self.ended or self.finished:
            return None
        if self._pending is not None:
            t, images = self._pending
            self._pending = None
        else:
            t, images = None, {}
            for cam in self.cameras:
                try:
                    got = cam.read()
                except Exception as exc:  # ReadFailed, or a driver's own error: that frame did not come
                    cam.failures += 1
                    cam.in_a_row += 1
                    if cam.in_a_row >= cam.spec.max_failures:
                        last = "" if isinstance(exc, ReadFailed) else f" (last: {type(exc).__name__}: {exc})"
                        self.ended = f"camera {cam.spec.name!r}: {cam.in_a_row} failed reads in a row{last}"
                        return None
                    continue
                if got is None:
                    self.finished = True
                    return None
                cam.in_a_row = 0
                t = got[0] if t is None else t
                images.update(self._undistort(cam, got[1]))
            t = self.last_t + 1.0 / self.rig.rate_hz if t is None else t
        self.last_t = max(self.last_t, t)
        odo = self.odometry.advance(t)
        robot = self.rig.robot
        depth = None
        dc = self._depth_cam
        if dc is not None and dc.raw is not None and image_names(dc.spec)[0] in images:
            depth = dc.depth.compute(*dc.raw).depth_m  # type: ignore[union-attr]
            if dc.spec.kind == "rgbd" and dc.maps is not None:
                depth = cv2.remap(depth, *dc.maps, cv2.INTER_NEAREST, borderValue=float("nan"))
        bundle = FrameBundle(t=float(t), tick=self.tick, robot=robot, images=images, depth=depth, odometry=odo,
                             imu=self.odometry.imu(), marker=None)
        self.tick += 1
        return {robot: bundle}

    def close(self) -> None:
        for cam in self.cameras:
            cam.close()


def open_rig(rig: Rig, inner: CommandSink | None = None, ros2: Any = None) -> tuple[RigSource, CommandSink]:
    """The rig's frame source and its drive side (``inner``: the drive, null by default). Without odometry
    they share one command odometry; with the robot's own (``ros2``, a Ros2Link, and ``[ros2] odom_topic``)
    the first reading, waited for ``odom_wait_s``, is the start pose and the drive is ``inner`` itself."""
    if ros2 is not None and rig.ros2_odometry:
        from app.ros2.bridge import Ros2Odometry

        odo = Ros2Odometry(ros2)
        spec = rig.ros2
        assert spec is not None
        start = odo.wait_start(spec.odom_wait_s)
        if start is None:
            raise SourceError(f"ros2: no odometry on {spec.odom_topic!r} within {spec.odom_wait_s:g} s (is the robot's "
                              f"driver publishing it, and is the router at {spec.endpoint} the robot's?)")
        return RigSource(rig, odo, start, ros2), inner or NullSink()
    odometry = CommandOdometry()
    return RigSource(rig, odometry, ros2=ros2), OdometrySink(odometry, inner)
