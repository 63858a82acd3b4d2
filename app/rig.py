"""A rig file: one real robot's cameras, drive limits and mission settings, checked before anything runs.

::

    name = "webcam"          # the run's and the robot's name
    rate_hz = 15             # tick rate; also the time step of sources without their own clock
    [[cameras]]
    name = "left"            # the tracking camera by default (mission.camera)
    kind = "video"           # see app.sources.registry: video | images | stereo_sbs | stereo_pair | thermal_y16
    source = 0               # a file, a glob or folder (images), a device index or /dev/video* path;
    #                        # stereo_pair: two of them, [left, right]
    hfov_deg = 70            # pinhole, principal point at the centre; or calibration = "FILE" (calibrate's)
    # depth = "stereo_sgbm"  # stereo_sbs, stereo_pair: dense depth of the rectified left image (perception.depth),
    #                        # with calibration = a stereo file (Middlebury calib.txt, ZED .conf, calibrate's)
    # kind = "rgbd"          # source = [COLOUR, DEPTH]: the camera's own 16-bit depth (depth = "rgbd", implied),
    #                        # aligned to colour (hfov_deg or a one-camera calibration), or calibration = a
    #                        # stereo file (colour left, depth right) to register it; depth_options.depth_scale_m
    # [cameras.depth_options] # the plugin's own keys (num_disparities = 64, block_size = 5, wls = false, ...)
    [drive]
    sink = "null"            # null (commands computed, nothing moves) | ros2 (Twist on [ros2] cmd_vel_topic)
    max_linear_mps = 0.4
    max_angular_rps = 1.0
    max_accel_mps2 = 0.5
    [mission]                # as in a scenario (app.config); the target class from [mission.detector]
    [ros2]                   # optional: the robot's ROS 2 graph over zenoh (app/rig_ros2.py); with it the
    #                        # odometry is the robot's /odom, and kind = "ros2_image" cameras read topics

Relative paths (sources, calibration files) are relative to the rig file's folder. Every problem is
reported at once, one line naming the key, as :class:`RigError`.
"""

from __future__ import annotations

import dataclasses
import difflib
import inspect
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from app.config import ConfigError, MissionConfig, _merge, mission_config
from app.rig_ros2 import Ros2Spec, ros2_spec
from app.sources.base import is_device
from app.sources.images import image_files
from app.sources.registry import SOURCES, source_options
from perception.plugins import plugin_class

TOP_KEYS = ("name", "rate_hz", "cameras", "drive", "mission", "ros2")
CAMERA_KEYS = ("name", "kind", "source", "hfov_deg", "calibration", "mount_m", "yaw_deg", "width", "height",
               "read_timeout_s", "max_failures", "depth", "depth_options")
STEREO_KINDS = ("stereo_sbs", "stereo_pair")  # camera kinds that yield a left and a right image
PAIRED_KINDS = ("stereo_pair", "rgbd")  # camera kinds whose source is two captures
ROS2_KINDS = ("ros2_image",)  # camera kinds whose source is a ROS 2 topic (they need [ros2])
# what each camera kind gives a depth plugin (the plugin's ``inputs`` must match): a stereo pair to match,
# or an RGB-D camera's colour image and its own depth image
DEPTH_INPUTS = {"stereo_sbs": "stereo", "stereo_pair": "stereo", "rgbd": "rgbd"}
DRIVE_KEYS = ("sink", "max_linear_mps", "max_angular_rps", "max_accel_mps2")
SINKS = ("null", "ros2")  # ros2: geometry_msgs/msg/Twist over zenoh ([ros2], app/rig_ros2.py)
# A camera-only rig has no marker fixes, so its pose is its own commands integrated (the odometry frame);
# the localiser's watchdog would call that pose stale within seconds and stop the robot for good. The
# mission follows the target relative to the robot, which dead reckoning serves, so the rig waives it.
RIG_LOCALISATION_TIMEOUT_S = 1e9


class RigError(ConfigError):
    """A rig file that cannot run: ``problems`` are ``key: problem`` lines; ``source`` the file."""


@dataclass(frozen=True)
class CameraSpec:
    name: str
    kind: str
    source: str | int | tuple[str | int, str | int]  # stereo_pair: (left, right)
    hfov_deg: float | None = None
    calibration: str = ""  # resolved path, or ""
    mount_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    yaw_deg: float = 0.0
    width: int | None = None  # None: from the first frame (or the calibration)
    height: int | None = None
    read_timeout_s: float = 1.0  # a read that takes longer is a skipped frame
    max_failures: int = 10  # this many failed reads in a row end the run
    options: dict[str, Any] = field(default_factory=dict)  # the kind's own keys (app.sources)
    depth: str = ""  # a depth plugin (perception.depth.registry), or "": no depth
    depth_options: dict[str, Any] = field(default_factory=dict)  # its keys, over its defaults


@dataclass(frozen=True)
class DriveSpec:
    sink: str
    max_linear_mps: float
    max_angular_rps: float
    max_accel_mps2: float


@dataclass(frozen=True)
class Rig:
    name: str
    rate_hz: float
    cameras: tuple[CameraSpec, ...]
    drive: DriveSpec
    mission: MissionConfig
    path: str = ""
    ros2: Ros2Spec | None = None  # the ROS 2 graph, when the drive or a camera or the odometry is on it

    @property
    def ros2_odometry(self) -> bool:
        """The localiser's odometry comes from the robot's /odom, not from the commands."""
        return self.ros2 is not None and bool(self.ros2.odom_topic)

    @property
    def robot(self) -> str:
        return self.name


def _unknown(where: str, key: str, known: tuple[str, ...] | list[str]) -> str:
    close = difflib.get_close_matches(key, list(known), n=1)
    hint = f" (did you mean '{close[0]}'?)" if close else f" (known: {', '.join(known)})"
    return f"{where}{key}: unknown key{hint}"


def _number(raw: dict[str, Any], key: str, where: str, problems: list[str], *, positive: bool = True,
            integer: bool = False, required: bool = False, default: Any = None,
            signed: bool = False) -> Any:
    """A finite number (NaN, inf and booleans refused), > 0 if ``positive``, >= 0 unless ``signed``."""
    if key not in raw:
        if required:
            problems.append(f"{where}{key}: missing")
        return default
    v = raw[key]
    kind = "an integer" if integer else "a number"
    if isinstance(v, bool) or not isinstance(v, int if integer else int | float):
        problems.append(f"{where}{key}: expected {kind}, got {type(v).__name__} ({v!r})")
        return default
    if not math.isfinite(v):
        problems.append(f"{where}{key}: must be finite (got {v})")
        return default
    if not signed and (v <= 0 if positive else v < 0):
        problems.append(f"{where}{key}: must be {'> 0' if positive else 'at least 0'} (got {v})")
        return default
    return v


def _resolve(base: Path, p: str) -> str:
    q = Path(p).expanduser()
    return str(q if q.is_absolute() else base / q)


def _camera(raw: Any, i: int, base: Path, problems: list[str]) -> CameraSpec | None:
    where = f"cameras[{i}]."
    if not isinstance(raw, dict):
        problems.append(f"cameras[{i}]: expected a [[cameras]] table, got {type(raw).__name__}")
        return None
    own: list[str] = []
    name = raw.get("name")
    if not isinstance(name, str) or not name:
        own.append(f"{where}name: {'missing' if name is None else 'expected a non-empty string'}")
    where = f"cameras.{name}." if isinstance(name, str) and name else where
    kind = raw.get("kind")
    options: dict[str, Any] = {}
    if kind is None:
        own.append(f"{where}kind: missing (known: {', '.join(SOURCES)})")
    elif kind not in SOURCES:
        close = difflib.get_close_matches(str(kind), list(SOURCES), n=1)
        hint = f"did you mean '{close[0]}'?" if close else f"known: {', '.join(SOURCES)}"
        own.append(f"{where}kind: unknown camera kind {kind!r} ({hint})")
    else:
        options = source_options(kind)
    for key in raw:
        if key not in CAMERA_KEYS and key not in options:
            own.append(_unknown(where, key, list(CAMERA_KEYS) + list(options)))
    own_opts = _options(raw, options, where, own)
    source = raw.get("source")
    if source is None:
        own.append(f"{where}source: missing")
    elif kind in PAIRED_KINDS:
        which = "[colour, depth]" if kind == "rgbd" else "[left, right]"
        if not isinstance(source, list) or len(source) != 2:
            own.append(f"{where}source: a {kind} camera takes two sources, {which}, got {source!r}")
        else:
            source = tuple(_source(s, kind, base, f"{where}source[{k}]", own) for k, s in enumerate(source))
    elif kind in ROS2_KINDS:
        from app.rig_ros2 import TOPIC

        if not isinstance(source, str) or not TOPIC.match(source):
            own.append(f"{where}source: a {kind} camera's source is a ROS 2 topic like '/camera/image_raw', "
                       f"got {source!r}")
    else:
        source = _source(source, kind, base, f"{where}source", own)
    hfov = _number(raw, "hfov_deg", where, own)
    if hfov is not None and not hfov < 180:
        own.append(f"{where}hfov_deg: must be below 180 (got {hfov})")
        hfov = None
    cal = raw.get("calibration", "")
    if not isinstance(cal, str):
        own.append(f"{where}calibration: expected a file name, got {type(cal).__name__}")
        cal = ""
    if kind == "rgbd" and "depth" not in raw:
        raw = {**raw, "depth": "rgbd"}  # an RGB-D camera's depth is its own
    depth, depth_opts = _depth(raw, kind, where, own)
    stereo_depth = "depth" in raw and kind != "rgbd"  # a matcher, which needs the pair's stereo calibration
    if "hfov_deg" in raw and cal:
        own.append(f"{where}: give hfov_deg or calibration, not both")
    elif stereo_depth and not cal:  # named once: an unknown or misplaced depth is its own line
        if depth:
            own.append(f"{where}calibration: missing (depth = {depth!r} needs a stereo calibration file)")
    elif "hfov_deg" not in raw and not cal and kind not in ROS2_KINDS:  # ros2_image: else its CameraInfo
        own.append(f"{where}hfov_deg: missing (or give calibration = FILE)")
    if cal:
        cal = _resolve(base, cal)
        size = (raw["width"], raw["height"]) if "width" in raw and "height" in raw else None
        if stereo_depth:  # a stereo file in any format stereo_formats reads, which the plugin (if known) takes
            own.extend(f"{where}{p}" for p in _depth_problems(cal, depth, depth_opts, size))
        elif kind == "rgbd":
            own.extend(f"{where}{p}" for p in _rgbd_problems(cal, depth, depth_opts, size))
        else:
            own.extend(f"{where}calibration: {p}" for p in _calibration_problems(cal, kind))
    elif kind == "rgbd" and depth:
        own.extend(f"{where}{p}" for p in _plugin_problems(depth, depth_opts))
    mount = raw.get("mount_m", [0.0, 0.0, 0.0])
    if not (isinstance(mount, list) and len(mount) == 3
            and all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in mount)):
        own.append(f"{where}mount_m: expected [x, y, z], three finite numbers in metres, got {mount!r}")
        mount = [0.0, 0.0, 0.0]
    yaw = _number(raw, "yaw_deg", where, own, signed=True, default=0.0)
    width = _number(raw, "width", where, own, integer=True)
    height = _number(raw, "height", where, own, integer=True)
    timeout = _number(raw, "read_timeout_s", where, own, default=1.0)
    failures = _number(raw, "max_failures", where, own, integer=True, default=10)
    problems.extend(own)
    if own:
        return None
    return CameraSpec(name, kind, source, hfov, cal, tuple(float(v) for v in mount), float(yaw), width, height,
                      float(timeout), int(failures), own_opts, depth, depth_opts)


def _source(source: Any, kind: Any, base: Path, key: str, problems: list[str]) -> Any:
    """One capture: a device as it is, a path resolved and checked to be there (a file, or images)."""
    if isinstance(source, bool) or not isinstance(source, str | int) or (isinstance(source, int) and source < 0):
        problems.append(f"{key}: expected a path, a glob or a device index, got {source!r}")
        return source
    if is_device(source) or "://" in str(source):
        return source
    source = _resolve(base, source)
    stills = kind in ("images", "rgbd", *STEREO_KINDS)  # kinds that take a folder or glob of images
    exists = bool(image_files(source)) if stills else Path(source).is_file()
    if not exists and not (stills and kind != "images" and Path(source).is_file()):
        problems.append(f"{key}: nothing at {source}")
    return source


def _depth(raw: dict[str, Any], kind: Any, where: str, problems: list[str]) -> tuple[str, dict[str, Any]]:
    """``depth`` and ``depth_options``, checked against the plugin registry (the calibration is checked apart)."""
    from perception.depth.registry import DEPTH_SOURCES, depth_options

    depth = raw.get("depth", "")
    opts = raw.get("depth_options", {})
    if "depth_options" in raw and "depth" not in raw:
        problems.append(f"{where}depth_options: given without depth = PLUGIN")
        return "", {}
    if "depth" not in raw:
        return "", {}
    if not isinstance(depth, str) or depth not in DEPTH_SOURCES:
        close = difflib.get_close_matches(str(depth), list(DEPTH_SOURCES), n=1)
        hint = f"did you mean '{close[0]}'?" if close else f"known: {', '.join(DEPTH_SOURCES)}"
        problems.append(f"{where}depth: unknown depth plugin {depth!r} ({hint})")
        return "", {}
    needs = getattr(plugin_class(DEPTH_SOURCES, depth, "depth source", ValueError), "inputs", "stereo")
    if kind in SOURCES and DEPTH_INPUTS.get(kind) != needs:
        fits = [k for k, v in DEPTH_INPUTS.items() if v == needs]
        what = "a stereo pair" if needs == "stereo" else "an RGB-D camera"
        problems.append(f"{where}depth: {depth!r} takes {what} and kind = {kind!r} is not one (it needs kind = "
                        f"{' or '.join(repr(k) for k in fits)})")
        return "", {}
    if not isinstance(opts, dict):
        problems.append(f"{where}depth_options: expected a table, got {type(opts).__name__}")
        return "", {}
    known = {k: v for k, v in depth_options(depth).items() if k not in ("calibration", "registration")}
    before = len(problems)
    for key in opts:
        if key not in known:
            problems.append(_unknown(f"{where}depth_options.", key, list(known)))
    out: dict[str, Any] = {}
    for key, v in opts.items():
        if key not in known:
            continue
        d = known[key]
        if isinstance(d, bool):
            ok = isinstance(v, bool)
        elif isinstance(d, int):
            ok = isinstance(v, int) and not isinstance(v, bool)
        elif isinstance(d, float):
            ok = isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
        else:
            ok = isinstance(v, type(d))
        if ok:
            out[key] = float(v) if isinstance(d, float) and not isinstance(d, bool) else v
        else:
            problems.append(f"{where}depth_options.{key}: expected {type(d).__name__} like {d!r}, got {v!r}")
    return (depth, out) if len(problems) == before else ("", {})


def _depth_problems(path: str, depth: str, options: dict[str, Any], size: Any = None) -> list[str]:
    """A depth camera's calibration must be a stereo one (any format stereo_formats reads) its plugin takes."""
    from perception.calibration import CalibrationError
    from perception.calibration.stereo_formats import load_stereo_calibration

    try:
        cal = load_stereo_calibration(path, image_size=size)
    except (CalibrationError, OSError) as exc:
        return [f"calibration: not a stereo calibration ({exc})"]
    return _plugin_problems(depth, options, calibration=cal)


def _plugin_problems(depth: str, options: dict[str, Any], **given: Any) -> list[str]:
    """What the depth plugin itself refuses in its options (ranges, combinations)."""
    from perception.depth import DepthError, create_depth

    if not depth:  # an unknown plugin or bad options: already named
        return []
    try:
        create_depth(depth, **given, **options)
    except DepthError as exc:
        return [f"depth_options: {exc}"]
    return []


def _rgbd_problems(path: str, depth: str, options: dict[str, Any], size: Any = None) -> list[str]:
    """An RGB-D camera's calibration: one camera's (the colour; depth comes aligned to it), or a stereo file
    with colour as left and depth as right (its depth is registered into the colour image)."""
    from perception.calibration import CalibrationError
    from perception.calibration.stereo_formats import load_stereo_calibration

    single = _calibration_problems(path, "rgbd")
    if not single:
        return _plugin_problems(depth, options)
    try:
        cal = load_stereo_calibration(path, image_size=size)
    except (CalibrationError, OSError) as exc:
        return [f"calibration: neither one camera's calibration ({single[0]}) nor a stereo one ({exc})"]
    return _plugin_problems(depth, options, registration=cal)


def _options(raw: dict[str, Any], options: dict[str, Any], where: str, problems: list[str]) -> dict[str, Any]:
    """The kind's own keys, typed by their defaults (tuples: lists of that many values)."""
    out: dict[str, Any] = {}
    for key, default in options.items():
        if key not in raw:
            continue
        v = raw[key]
        if isinstance(default, bool):
            ok = isinstance(v, bool)
        elif isinstance(default, int | float) and default is not inspect.Parameter.empty:
            ok = _number(raw, key, where, problems) is not None
            if not ok:
                continue
        elif isinstance(default, tuple):
            ok = isinstance(v, list) and all(not isinstance(x, bool) and (
                isinstance(x, str) or (isinstance(x, int | float) and math.isfinite(x))) for x in v)
            v = tuple(v) if ok else v
        else:
            ok = True
        if not ok:
            problems.append(f"{where}{key}: expected {type(default).__name__} like {default!r}, got {v!r}")
        else:
            out[key] = v
    return out


def _calibration_problems(path: str, kind: Any) -> list[str]:
    from perception.calibration import CalibrationError
    from perception.calibration.calibration_file import load_calibration

    try:
        cal = load_calibration(path)
        if kind in STEREO_KINDS and cal.stereo is None:
            return [f"{path} is not a stereo calibration (a {kind} camera needs left and right)"]
        if kind not in STEREO_KINDS and len(cal.cameras) != 1:
            return [f"{path} has cameras {sorted(cal.cameras)}; a {kind} camera needs one"]
    except (CalibrationError, OSError) as exc:
        return [str(exc)]
    return []


def _drive(raw: Any, problems: list[str]) -> DriveSpec | None:
    if raw is None:
        problems.append("drive: missing ([drive] with sink, max_linear_mps, max_angular_rps, max_accel_mps2)")
        return None
    if not isinstance(raw, dict):
        problems.append(f"drive: expected a table, got {type(raw).__name__}")
        return None
    own: list[str] = []
    for key in raw:
        if key not in DRIVE_KEYS:
            own.append(_unknown("drive.", key, DRIVE_KEYS))
    sink = raw.get("sink", "null")
    if sink not in SINKS:
        own.append(f"drive.sink: unknown sink {sink!r} (known: {', '.join(SINKS)})")
    limits = [_number(raw, k, "drive.", own, required=True) for k in DRIVE_KEYS[1:]]
    problems.extend(own)
    return None if own else DriveSpec(sink, *(float(v) for v in limits))


def _mission(raw: Any, rig_name: str, rate_hz: float | None, cameras: list[CameraSpec], drive: DriveSpec | None,
             source: str, problems: list[str]) -> MissionConfig | None:
    """The scenario-style [mission] over the rig's defaults: the first camera tracks, the rig's rate, a person
    as the target, no localisation watchdog (see RIG_LOCALISATION_TIMEOUT_S)."""
    if raw is not None and not isinstance(raw, dict):
        problems.append(f"mission: expected a table, got {type(raw).__name__}")
        return None
    problems.extend(f"mission.{k}: must be finite (got {v})" for k, v in _non_finite(raw or {}))
    defaults: dict[str, Any] = {"watchdog": {"localisation_timeout_s": RIG_LOCALISATION_TIMEOUT_S},
                                "detector": {"target_class": "person"}}
    if rate_hz is not None:
        defaults["rate_hz"] = rate_hz
    if cameras:
        defaults["camera"] = image_names(cameras[0])[0]
    merged = _merge(defaults, raw or {})
    if isinstance(merged.get("detector"), dict):
        merged["detector"] = {**real_detector(merged, cameras), **merged["detector"]}
    if drive is not None:  # the rig's [drive] limits are what app.safety enforces (mission.drive)
        merged = _merge(merged, {"drive": {k: getattr(drive, k) for k in DRIVE_KEYS[1:]}})
    try:
        cfg = mission_config(merged, source)
    except ConfigError as exc:
        problems.extend(f"mission.{p}" for p in exc.problems)
        return None
    names = [n for c in cameras for n in image_names(c)]
    if cameras and cfg.camera not in names:
        problems.append(f"mission.camera: the rig has no camera {cfg.camera!r} (has: {', '.join(names)})")
    if drive is None:
        return cfg
    f, r, a = cfg.follow, cfg.recovery, cfg.avoid
    # the tree's own speeds within the drive's limits, so what it asks for is what the robot can do
    return dataclasses.replace(
        cfg, follow=dataclasses.replace(f, max_speed_mps=min(f.max_speed_mps, drive.max_linear_mps),
                                        max_yaw_rate_rps=min(f.max_yaw_rate_rps, drive.max_angular_rps)),
        recovery=dataclasses.replace(r, search_yaw_rate_rps=min(r.search_yaw_rate_rps, drive.max_angular_rps),
                                     lost_yaw_rps=min(r.lost_yaw_rps, drive.max_angular_rps)),
        avoid=dataclasses.replace(a, back_off_speed_mps=min(a.back_off_speed_mps, drive.max_linear_mps)))


# On real images the simulator's YOLO finds few people (person AP@0.5 0.07 on the real check set's held-out
# part) and calls them robots; BlazePose, trained on real photographs, finds them (0.995) with no false box on
# frames without people at its default threshold (README, "Detection on real images"). It has one class, so a
# rig whose target is a robot keeps the YOLO, and a thermal camera the thermal model.
REAL_PERSON_DETECTOR = {"plugin": "blazepose_onnx"}
REAL_THERMAL_DETECTOR = {"model": "models/thermal_detector.onnx"}
THERMAL_KINDS = ("thermal_y16",)


def real_detector(merged: dict[str, Any], cameras: list[CameraSpec]) -> dict[str, Any]:
    """The detector a rig gets when its [mission.detector] names neither a plugin nor a model."""
    det = merged.get("detector") or {}
    if not isinstance(det, dict) or "plugin" in det or "model" in det:
        return {}
    tracking = next((c for c in cameras if merged.get("camera") in image_names(c)), None)
    thermal = tracking is not None and (tracking.kind in THERMAL_KINDS or bool(tracking.options.get("grey")))
    if thermal:
        return dict(REAL_THERMAL_DETECTOR)
    return dict(REAL_PERSON_DETECTOR) if det.get("target_class", "person") == "person" else {}


def _non_finite(raw: dict[str, Any], prefix: str = "") -> list[tuple[str, float]]:
    """NaN and inf anywhere in a table (app.config's sign check lets NaN through)."""
    out: list[tuple[str, float]] = []
    for k, v in raw.items():
        if isinstance(v, dict):
            out.extend(_non_finite(v, f"{prefix}{k}."))
        elif isinstance(v, float) and not math.isfinite(v):
            out.append((f"{prefix}{k}", v))
    return out


def image_names(camera: CameraSpec) -> tuple[str, ...]:
    """The images a camera gives the mission: its name, or a stereo camera's two (an RGB-D camera's depth image
    is not one: it becomes the colour image's depth map)."""
    if camera.kind in STEREO_KINDS:
        names = camera.options.get("names") or (f"{camera.name}_left", f"{camera.name}_right")
        return tuple(names)
    return (camera.name,)


def rig_from_dict(raw: dict[str, Any], source: str = "rig", base: Path | None = None) -> Rig:
    """Check and build a rig from its parsed TOML; RigError with every problem otherwise."""
    problems: list[str] = []
    base = base or Path(".")
    for key in raw:
        if key not in TOP_KEYS:
            problems.append(_unknown("", key, TOP_KEYS))
    name = raw.get("name")
    if not isinstance(name, str) or not name:
        problems.append(f"name: {'missing' if name is None else 'expected a non-empty string'}")
        name = ""
    rate_hz = _number(raw, "rate_hz", "", problems, required=True)
    cams_raw = raw.get("cameras")
    cameras: list[CameraSpec] = []
    if not isinstance(cams_raw, list) or not cams_raw:
        problems.append("cameras: at least one [[cameras]] table is needed")
    else:
        for i, c in enumerate(cams_raw):
            spec = _camera(c, i, base, problems)
            if spec is not None:
                cameras.append(spec)
        seen: set[str] = set()
        for c in cameras:
            for n in image_names(c):
                if n in seen:
                    problems.append(f"cameras.{c.name}.name: {n!r} is used twice")
                seen.add(n)
    drive = _drive(raw.get("drive"), problems)
    on_ros2 = "ros2" in raw or (drive is not None and drive.sink == "ros2") or any(
        c.kind in ROS2_KINDS for c in cameras)
    ros2 = ros2_spec(raw.get("ros2"), problems) if on_ros2 else None
    mission = _mission(raw.get("mission"), name, rate_hz, cameras, drive, source, problems)
    if problems:
        raise RigError(problems, source)
    assert drive is not None and mission is not None and rate_hz is not None
    return Rig(name, float(rate_hz), tuple(cameras), drive, mission, source, ros2)


def load_rig(path: str | Path, mission_over: dict[str, Any] | None = None) -> Rig:
    """Read and check a rig file (see the module docstring); ``mission_over`` (a --config file's table) goes
    over its [mission]."""
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise RigError(["no such file"], str(p)) from None
    except tomllib.TOMLDecodeError as exc:
        raise RigError([f"not valid TOML: {exc}"], str(p)) from None
    if mission_over:
        raw["mission"] = _merge(raw.get("mission") or {}, mission_over)
    return rig_from_dict(raw, str(p), p.parent)


def rig_problems(path: str | Path) -> list[str]:
    """``rig validate``: the file's problems, [] when it is fine."""
    try:
        load_rig(path)
    except RigError as exc:
        return list(exc.problems)
    return []
