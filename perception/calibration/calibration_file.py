"""Calibration files: what ``target-tracker calibrate`` writes and the rest of the system loads.

OpenCV FileStorage YAML (``.yaml``/``.yml``) or JSON (``.json``), chosen by the file name, so a
C++ or Python OpenCV program reads them too (``cv::FileStorage``; matrices are
``!!opencv-matrix`` nodes, doubles written with 17 significant digits, so they round-trip
exactly)::

    format: target-tracker-calibration
    version: 1
    kind: intrinsics | stereo | omni | camera-laser
    created: ISO time; source: how the views were made (simulator seed, or an image folder)
    cameras:
       <name>:                 # "thermal", "left" and "right", "omni"
          model: pinhole | omni
          image_width, image_height
          camera_matrix: 3x3   # fx 0 cx / 0 fy cy / 0 0 1, pixel centres at integers
          distortion_coefficients: 1x4   # k1 k2 p1 p2 (OpenCV / Brown; for omni the Mei model's)
          xi                   # omni only (Mei's mirror parameter)
          reprojection_px, rms_px, views
    stereo:                    # kind stereo: X_right = R X_left + T (cv2.stereoCalibrate)
       R: 3x3, T: 3x1, E: 3x3, F: 3x3, baseline_m
    camera_to_laser:           # kind camera-laser: P_laser = phi P_camera + delta (Haider eq. 4.6)
       camera: <name>, phi: 3x3, delta: 3x1, point_plane_mm
    metrics: { ... }           # what the run measured (errors against the simulator's truth included)

Loading into the project's camera types: :meth:`CameraCalibration.camera` gives a
:class:`~perception.cameras.PinholeCamera` (the model of the *undistorted* image; undistort with
:meth:`CameraCalibration.undistort_maps` first) or an :class:`~perception.cameras.OmniCamera`
(which has no distortion terms: refused when the file's are not negligible, see
``MAX_OMNI_DISTORTION``), and :meth:`CameraCalibration.camera_info` a
:class:`~perception.frames.CameraInfo` placed on the robot.
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception.calibration import CalibrationError
from perception.cameras import OmniCamera, PinholeCamera, mount_rotation
from perception.frames import CameraInfo

FORMAT = "target-tracker-calibration"
VERSION = 1
KINDS = ("intrinsics", "stereo", "omni", "camera-laser")
MAX_OMNI_DISTORTION = 1e-3  # |k1|, |k2|, |p1|, |p2| an OmniCamera may silently drop


@dataclass
class CameraCalibration:
    name: str
    model: str  # "pinhole" | "omni"
    width: int
    height: int
    K: np.ndarray
    dist: np.ndarray  # (4,)
    xi: float = 0.0
    reprojection_px: float | None = None
    rms_px: float | None = None
    views: int = 0

    def camera(self, ignore_distortion: bool = False) -> PinholeCamera | OmniCamera:
        fx, fy, cx, cy = (float(v) for v in (self.K[0, 0], self.K[1, 1], self.K[0, 2], self.K[1, 2]))
        if self.model == "omni":
            if not ignore_distortion and np.max(np.abs(self.dist)) > MAX_OMNI_DISTORTION:
                raise CalibrationError(
                    f"camera {self.name!r}: OmniCamera has no distortion terms but the calibration has "
                    f"{np.round(self.dist, 5).tolist()}; calibrate without distortion or pass ignore_distortion=True")
            return OmniCamera(self.width, self.height, fx, fy, cx, cy, float(self.xi))
        return PinholeCamera(self.width, self.height, fx, fy, cx, cy)

    def camera_info(self, mount_m=(0.0, 0.0, 0.0), yaw_rad: float = 0.0, modality: str = "thermal",
                    name: str | None = None, ignore_distortion: bool = False) -> CameraInfo:
        return self.camera(ignore_distortion).info(name or self.name, mount_m, yaw_rad, modality)

    def undistort_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """``cv2.remap`` maps from the raw image to the undistorted one that :meth:`camera` describes."""
        if self.model != "pinhole":
            raise CalibrationError(f"camera {self.name!r}: undistort_maps is for pinhole cameras")
        return cv2.initUndistortRectifyMap(self.K, self.dist, None, self.K, (self.width, self.height), cv2.CV_32FC1)


@dataclass
class StereoExtrinsics:
    R: np.ndarray
    T: np.ndarray  # (3,)
    E: np.ndarray
    F: np.ndarray

    @property
    def baseline_m(self) -> float:
        return float(np.linalg.norm(self.T))

    def right_centre_in_left(self) -> np.ndarray:
        return -self.R.T @ self.T


@dataclass
class CameraLaserExtrinsics:
    camera: str
    phi: np.ndarray  # P_L = phi P_C + delta
    delta: np.ndarray
    point_plane_mm: float | None = None

    def laser_to_camera(self, points_laser: np.ndarray) -> np.ndarray:
        return (np.atleast_2d(points_laser) - self.delta) @ self.phi

    def camera_to_laser(self, points_camera: np.ndarray) -> np.ndarray:
        return np.atleast_2d(points_camera) @ self.phi.T + self.delta


@dataclass
class CalibrationFile:
    kind: str
    cameras: dict[str, CameraCalibration]
    stereo: StereoExtrinsics | None = None
    camera_to_laser: CameraLaserExtrinsics | None = None
    metrics: dict[str, float] = field(default_factory=dict)
    source: str = ""
    created: str = ""

    def camera(self, name: str | None = None) -> CameraCalibration:
        if name is None:
            if len(self.cameras) != 1:
                raise CalibrationError(f"calibration has cameras {sorted(self.cameras)}: name one")
            return next(iter(self.cameras.values()))
        if name not in self.cameras:
            raise CalibrationError(f"calibration has no camera {name!r}; it has {sorted(self.cameras)}")
        return self.cameras[name]

    def stereo_camera_infos(self, left_mount_m, yaw_rad: float = 0.0, modality: str = "thermal",
                            names: tuple[str, str] = ("ir_left", "ir_right")) -> tuple[CameraInfo, CameraInfo]:
        """Left and right CameraInfo on a robot: the right camera's mount from the calibrated baseline vector
        (CameraInfo keeps cameras level and parallel, so the pair's small relative rotation is not carried;
        rectify with R for that)."""
        if self.stereo is None:
            raise CalibrationError("not a stereo calibration")
        left, right = self.camera("left"), self.camera("right")
        c_r = self.stereo.right_centre_in_left()  # left optical frame
        mount_r = np.asarray(left_mount_m, dtype=np.float64) + mount_rotation("pinhole", yaw_rad) @ c_r
        return (left.camera_info(left_mount_m, yaw_rad, modality, names[0]),
                right.camera_info(tuple(mount_r), yaw_rad, modality, names[1]))


# -------------------------------------------------------------------------------------------- writing
def _write_value(fs: cv2.FileStorage, key: str, v: Any) -> None:
    if v is None:
        return
    if isinstance(v, np.ndarray):
        fs.write(key, np.ascontiguousarray(v, dtype=np.float64))
    elif isinstance(v, bool):
        fs.write(key, int(v))
    elif isinstance(v, int | float | str):
        fs.write(key, v)
    elif isinstance(v, dict):
        fs.startWriteStruct(key, cv2.FileNode_MAP)
        for k, x in v.items():
            _write_value(fs, str(k), x)
        fs.endWriteStruct()
    else:
        raise TypeError(f"cannot write {key}: {type(v).__name__}")


def _camera_dict(c: CameraCalibration) -> dict[str, Any]:
    d: dict[str, Any] = {"model": c.model, "image_width": int(c.width), "image_height": int(c.height),
                         "camera_matrix": np.asarray(c.K, np.float64),
                         "distortion_coefficients": np.asarray(c.dist, np.float64).reshape(1, 4)}
    if c.model == "omni":
        d["xi"] = float(c.xi)
    d.update({"reprojection_px": c.reprojection_px, "rms_px": c.rms_px, "views": int(c.views)})
    return d


def write_calibration(path: str | Path, cal: CalibrationFile) -> Path:
    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml", ".json"):
        raise CalibrationError(f"{path}: calibration files end in .yaml, .yml or .json")
    if cal.kind not in KINDS:
        raise CalibrationError(f"unknown calibration kind {cal.kind!r}")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CalibrationError(f"{path}: cannot write ({exc.strerror})") from exc
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    except cv2.error as exc:
        raise CalibrationError(f"{path}: cannot write ({exc.err})") from exc
    if not fs.isOpened():
        raise CalibrationError(f"{path}: cannot write")
    try:
        _write_value(fs, "format", FORMAT)
        _write_value(fs, "version", VERSION)
        _write_value(fs, "kind", cal.kind)
        _write_value(fs, "created", cal.created or _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"))
        _write_value(fs, "source", cal.source)
        _write_value(fs, "cameras", {n: _camera_dict(c) for n, c in cal.cameras.items()})
        if cal.stereo is not None:
            s = cal.stereo
            _write_value(fs, "stereo", {"R": s.R, "T": np.reshape(s.T, (3, 1)), "E": s.E, "F": s.F,
                                        "baseline_m": s.baseline_m})
        if cal.camera_to_laser is not None:
            e = cal.camera_to_laser
            _write_value(fs, "camera_to_laser", {"camera": e.camera, "phi": e.phi,
                                                 "delta": np.reshape(e.delta, (3, 1)),
                                                 "point_plane_mm": e.point_plane_mm})
        if cal.metrics:
            _write_value(fs, "metrics", {k: float(v) for k, v in cal.metrics.items() if v is not None})
    finally:
        fs.release()
    return path


# -------------------------------------------------------------------------------------------- reading
def _need(node: cv2.FileNode, key: str, path: Path) -> cv2.FileNode:
    n = node.getNode(key)
    if n.empty():
        raise CalibrationError(f"{path}: missing key {key!r}")
    return n


def _mat(node: cv2.FileNode, key: str, shape: tuple[int, ...], path: Path) -> np.ndarray:
    m = _need(node, key, path).mat()
    if m is None or m.size != int(np.prod(shape)):
        raise CalibrationError(f"{path}: {key} must be a {'x'.join(map(str, shape))} matrix")
    return np.asarray(m, np.float64).reshape(shape)


def _opt_real(node: cv2.FileNode, key: str) -> float | None:
    n = node.getNode(key)
    return None if n.empty() else float(n.real())


def load_calibration(path: str | Path) -> CalibrationFile:
    """Read a calibration file; a missing or malformed one raises CalibrationError naming the file and key."""
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"{path}: no such calibration file")
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except cv2.error as exc:
        raise CalibrationError(f"{path}: not an OpenCV YAML/JSON file ({exc.err})") from exc
    if not fs.isOpened():
        raise CalibrationError(f"{path}: cannot read")
    try:
        root = fs.root()
        fmt = _need(root, "format", path).string()
        if fmt != FORMAT:
            raise CalibrationError(f"{path}: format is {fmt!r}, expected {FORMAT!r}")
        version = int(_need(root, "version", path).real())
        if version > VERSION:
            raise CalibrationError(f"{path}: version {version} is newer than this program reads ({VERSION})")
        kind = _need(root, "kind", path).string()
        if kind not in KINDS:
            raise CalibrationError(f"{path}: kind {kind!r} is not one of {', '.join(KINDS)}")
        cams_node = _need(root, "cameras", path)
        cameras = {}
        camera_names = list(cams_node.keys())  # a FileNode is not iterable
        for name in camera_names:
            c = cams_node.getNode(name)
            model = _need(c, "model", path).string()
            if model not in ("pinhole", "omni"):
                raise CalibrationError(f"{path}: cameras.{name}.model must be pinhole or omni, not {model!r}")
            cameras[name] = CameraCalibration(
                name, model, int(_need(c, "image_width", path).real()), int(_need(c, "image_height", path).real()),
                _mat(c, "camera_matrix", (3, 3), path), _mat(c, "distortion_coefficients", (4,), path),
                float(c.getNode("xi").real()) if model == "omni" else 0.0,
                _opt_real(c, "reprojection_px"), _opt_real(c, "rms_px"), int(c.getNode("views").real() or 0))
        if not cameras:
            raise CalibrationError(f"{path}: no cameras")
        stereo = None
        if not root.getNode("stereo").empty():
            s = root.getNode("stereo")
            stereo = StereoExtrinsics(_mat(s, "R", (3, 3), path), _mat(s, "T", (3,), path), _mat(s, "E", (3, 3), path),
                                      _mat(s, "F", (3, 3), path))
        ext = None
        if not root.getNode("camera_to_laser").empty():
            e = root.getNode("camera_to_laser")
            ext = CameraLaserExtrinsics(_need(e, "camera", path).string(), _mat(e, "phi", (3, 3), path),
                                        _mat(e, "delta", (3,), path), _opt_real(e, "point_plane_mm"))
        metrics = {}
        m = root.getNode("metrics")
        if not m.empty():
            metric_names = list(m.keys())
            metrics = {k: float(m.getNode(k).real()) for k in metric_names}
        created = root.getNode("created").string() if not root.getNode("created").empty() else ""
        source = root.getNode("source").string() if not root.getNode("source").empty() else ""
    finally:
        fs.release()
    if kind == "stereo" and (stereo is None or not {"left", "right"} <= set(cameras)):
        raise CalibrationError(f"{path}: a stereo calibration needs cameras left and right and a stereo block")
    if kind == "camera-laser" and ext is None:
        raise CalibrationError(f"{path}: a camera-laser calibration needs a camera_to_laser block")
    return CalibrationFile(kind, cameras, stereo, ext, metrics, source, created)
