"""ROS 2 messages without ROS: CDR, type hashes and plain values, through ``rosbags`` (the ``ros2`` extra).

Why rosbags: it carries the message definitions of each distro and a checked CDR codec, so nothing here
hand-writes CDR (a hand-written codec is where nested types and alignment go wrong).

* :func:`typestore` (``"humble"`` or ``"jazzy"``), :func:`encode` (CDR with its 4-byte encapsulation header,
  e.g. ``00 01 00 00`` little-endian), :func:`decode` (the rosbags message object).
* :func:`type_hash`: REP-2016 ``RIHS01_<sha256>`` on Jazzy; the constant ``TypeHashNotSupported`` on Humble
  (what rmw_zenoh puts in its keys there; rosbags would compute a hash for Humble too, which no Humble
  node uses). :func:`dds_type_name`: ``geometry_msgs/msg/Twist`` -> ``geometry_msgs::msg::dds_::Twist_``.
* Every failure to decode raises one :class:`DecodeError` whose ``reason`` is ``"undecodable"`` (bad CDR),
  ``"non_finite"`` (a NaN or inf anywhere: a driver that sends NaN odometry is broken, and a NaN that reaches
  the localiser or a command poisons everything downstream) or ``"invalid"`` (decodes, but makes no sense:
  image data shorter than its rows, an unknown encoding). :func:`encode` refuses non-finite values the same
  way (:class:`EncodeError`), so a NaN command never reaches a robot.
* Builders (``make_*``) for the messages target-tracker sends or a test driver sends it, and converters to
  plain values (:func:`to_value`, :func:`decode_value`): :class:`Odom`, :class:`Velocity`, :class:`Pose2D`,
  :class:`ImuReading`, :class:`ImageFrame` (numpy BGR, grey or 16-bit), :class:`CameraIntrinsics`, ``str``.

Frames and units are ROS's: metres, radians, seconds; ``Odometry``'s twist is in the child (body) frame.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Any

import cv2
import numpy as np
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.store import Typestore

DISTROS: dict[str, Stores] = {"humble": Stores.ROS2_HUMBLE, "jazzy": Stores.ROS2_JAZZY}
TYPE_HASH_NOT_SUPPORTED = "TypeHashNotSupported"

TWIST = "geometry_msgs/msg/Twist"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
ODOMETRY = "nav_msgs/msg/Odometry"
IMU = "sensor_msgs/msg/Imu"
IMAGE = "sensor_msgs/msg/Image"
COMPRESSED_IMAGE = "sensor_msgs/msg/CompressedImage"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
STRING = "std_msgs/msg/String"


class DecodeError(ValueError):
    """Bytes that are not a usable message of the expected type; ``reason`` names why, for drop counts."""

    def __init__(self, message: str, reason: str = "undecodable") -> None:
        super().__init__(message)
        self.reason = reason


class EncodeError(ValueError):
    """A message that must not go on the wire (unknown type, wrong fields, a non-finite value)."""


# -- typestore, names, hashes


def check_distro(distro: str) -> str:
    if distro not in DISTROS:
        raise ValueError(f"unknown ROS 2 distro {distro!r}; expected one of {sorted(DISTROS)}")
    return distro


@cache
def typestore(distro: str = "jazzy") -> Typestore:
    """The rosbags typestore of ``distro`` (cached: building one parses every message definition)."""
    return get_typestore(DISTROS[check_distro(distro)])


def _check_type(msg_type: str, distro: str) -> None:
    if msg_type not in typestore(distro).types:
        raise ValueError(f"unknown message type {msg_type!r} for {distro} (expected e.g. {TWIST!r})")


def type_hash(msg_type: str, distro: str = "jazzy") -> str:
    """The type hash rmw_zenoh puts in keys and liveliness tokens for ``msg_type`` on ``distro``."""
    _check_type(msg_type, distro)
    if distro == "humble":
        return TYPE_HASH_NOT_SUPPORTED
    return typestore(distro).hash_rihs01(msg_type)


def dds_type_name(msg_type: str) -> str:
    """``pkg/msg/Type`` -> ``pkg::msg::dds_::Type_``, the name DDS and rmw_zenoh give the type."""
    parts = msg_type.split("/")
    if len(parts) != 3 or not all(parts) or parts[1] not in ("msg", "srv", "action"):
        raise ValueError(f"message type {msg_type!r} is not of the form 'pkg/msg/Type'")
    return f"{parts[0]}::{parts[1]}::dds_::{parts[2]}_"


# -- CDR


def _first_non_finite(obj: Any, path: str) -> str | None:
    """The path of the first NaN or inf in a rosbags message (None if all finite)."""
    if isinstance(obj, float):
        return None if math.isfinite(obj) else path
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind == "f":
            return None if bool(np.isfinite(obj).all()) else path
        if obj.dtype.kind != "O":
            return None
    if isinstance(obj, (list, tuple, np.ndarray)):
        for i, item in enumerate(obj):
            if (bad := _first_non_finite(item, f"{path}[{i}]")) is not None:
                return bad
        return None
    for name in getattr(obj, "__dataclass_fields__", ()):
        if name != "__msgtype__" and (bad := _first_non_finite(getattr(obj, name), f"{path}.{name}")) is not None:
            return bad
    return None


def encode(msg_type: str, msg: Any, distro: str = "jazzy") -> bytes:
    """CDR (little-endian, with its 4-byte encapsulation header) of a rosbags message of ``msg_type``."""
    _check_type(msg_type, distro)
    if getattr(msg, "__msgtype__", None) != msg_type:
        raise EncodeError(f"expected a {msg_type} message, got {type(msg).__name__}")
    if (bad := _first_non_finite(msg, "msg")) is not None:
        raise EncodeError(f"{msg_type}: {bad} is not finite")
    try:
        return bytes(typestore(distro).serialize_cdr(msg, msg_type))
    except Exception as exc:  # rosbags raises struct/attribute/serde errors for wrong field types
        raise EncodeError(f"{msg_type} does not serialise: {exc}") from None


def decode(msg_type: str, data: bytes | memoryview, distro: str = "jazzy", finite: bool = True) -> Any:
    """The rosbags message in ``data`` (CDR with header); :class:`DecodeError` if it is not one.

    ``finite=False`` keeps NaN and inf (for types where they mean something, e.g. a laser's out of range).
    """
    _check_type(msg_type, distro)
    try:
        msg = typestore(distro).deserialize_cdr(bytes(data), msg_type)
    except Exception as exc:  # SerdeError, struct.error, UnicodeDecodeError...: one error, no deep traceback
        raise DecodeError(f"{msg_type}: undecodable CDR ({len(data)} bytes): {exc}") from None
    if finite and (bad := _first_non_finite(msg, "msg")) is not None:
        raise DecodeError(f"{msg_type}: {bad} is not finite", "non_finite")
    return msg


# -- small helpers for building messages


def _t(distro: str, name: str) -> Any:
    return typestore(distro).types[name]


def stamp_of(seconds: float, distro: str = "jazzy") -> Any:
    """``builtin_interfaces/msg/Time`` for a time in seconds."""
    sec = math.floor(seconds)
    nanosec = min(round((seconds - sec) * 1e9), 999_999_999)
    return _t(distro, "builtin_interfaces/msg/Time")(sec=int(sec), nanosec=int(nanosec))


def _header(stamp: float, frame_id: str, distro: str) -> Any:
    return _t(distro, "std_msgs/msg/Header")(stamp=stamp_of(stamp, distro), frame_id=frame_id)


def _seconds(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def _vec3(v: Sequence[float], distro: str) -> Any:
    x, y, z = (float(c) for c in v)
    return _t(distro, "geometry_msgs/msg/Vector3")(x=x, y=y, z=z)


def _quat_yaw(yaw: float, distro: str) -> Any:
    return _t(distro, "geometry_msgs/msg/Quaternion")(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def _yaw(q: Any) -> float:
    norm = math.sqrt(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w)
    if abs(norm - 1.0) > 0.05:
        raise DecodeError(f"orientation quaternion has norm {norm:.3f}, not 1", "invalid")
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def _pose(x: float, y: float, yaw: float, z: float, distro: str) -> Any:
    point = _t(distro, "geometry_msgs/msg/Point")(x=float(x), y=float(y), z=float(z))
    return _t(distro, "geometry_msgs/msg/Pose")(position=point, orientation=_quat_yaw(float(yaw), distro))


def _cov(values: Sequence[float] | None, n: int) -> np.ndarray:
    return np.zeros(n) if values is None else np.asarray(values, dtype=np.float64).reshape(n)


# -- builders


def make_twist(vx: float, wz: float, vy: float = 0.0, distro: str = "jazzy") -> Any:
    """A planar velocity command (m/s forward and left, rad/s counter-clockwise)."""
    return _t(distro, TWIST)(linear=_vec3((vx, vy, 0.0), distro), angular=_vec3((0.0, 0.0, wz), distro))


def make_pose_stamped(x: float, y: float, yaw: float, frame_id: str, stamp: float, z: float = 0.0,
                      distro: str = "jazzy") -> Any:
    """A pose in ``frame_id`` (e.g. the target in ``odom``, for Nav2's Following Server)."""
    return _t(distro, POSE_STAMPED)(header=_header(stamp, frame_id, distro), pose=_pose(x, y, yaw, z, distro))


def make_odometry(x: float, y: float, yaw: float, vx: float, wz: float, stamp: float, vy: float = 0.0,
                  frame_id: str = "odom", child_frame_id: str = "base_link",
                  pose_cov: Sequence[float] | None = None, twist_cov: Sequence[float] | None = None,
                  distro: str = "jazzy") -> Any:
    """``nav_msgs/msg/Odometry`` as a base driver sends it (velocities in the body frame)."""
    pwc = _t(distro, "geometry_msgs/msg/PoseWithCovariance")(pose=_pose(x, y, yaw, 0.0, distro),
                                                             covariance=_cov(pose_cov, 36))
    twc = _t(distro, "geometry_msgs/msg/TwistWithCovariance")(twist=make_twist(vx, wz, vy, distro),
                                                              covariance=_cov(twist_cov, 36))
    return _t(distro, ODOMETRY)(header=_header(stamp, frame_id, distro), child_frame_id=child_frame_id,
                                pose=pwc, twist=twc)


def make_imu(angular_velocity: Sequence[float], linear_acceleration: Sequence[float], stamp: float,
             yaw: float | None = None, frame_id: str = "imu_link", distro: str = "jazzy") -> Any:
    """``sensor_msgs/msg/Imu``; ``yaw=None`` marks the orientation unknown (covariance[0] = -1, ROS's rule)."""
    orientation_cov = np.zeros(9)
    if yaw is None:
        orientation_cov[0] = -1.0
    q = _quat_yaw(0.0 if yaw is None else float(yaw), distro)
    return _t(distro, IMU)(header=_header(stamp, frame_id, distro), orientation=q,
                           orientation_covariance=orientation_cov,
                           angular_velocity=_vec3(angular_velocity, distro), angular_velocity_covariance=np.zeros(9),
                           linear_acceleration=_vec3(linear_acceleration, distro),
                           linear_acceleration_covariance=np.zeros(9))


def make_string(text: str, distro: str = "jazzy") -> Any:
    return _t(distro, STRING)(data=str(text))


# image encodings: name -> (dtype, channels, cv2 conversion to BGR or None)
_ENCODINGS: dict[str, tuple[str, int, int | None]] = {
    "bgr8": ("u1", 3, None), "8UC3": ("u1", 3, None), "rgb8": ("u1", 3, cv2.COLOR_RGB2BGR),
    "bgra8": ("u1", 4, cv2.COLOR_BGRA2BGR), "rgba8": ("u1", 4, cv2.COLOR_RGBA2BGR),
    "mono8": ("u1", 1, None), "8UC1": ("u1", 1, None), "mono16": ("u2", 1, None), "16UC1": ("u2", 1, None),
    "yuv422": ("u1", 2, cv2.COLOR_YUV2BGR_UYVY), "uyvy": ("u1", 2, cv2.COLOR_YUV2BGR_UYVY),
    "yuv422_yuy2": ("u1", 2, cv2.COLOR_YUV2BGR_YUYV), "yuyv": ("u1", 2, cv2.COLOR_YUV2BGR_YUYV),
}
IMAGE_ENCODINGS = tuple(_ENCODINGS)


def make_image(array: np.ndarray, encoding: str, stamp: float, frame_id: str = "camera", step: int | None = None,
               distro: str = "jazzy") -> Any:
    """``sensor_msgs/msg/Image`` holding ``array`` as is (its layout must already be ``encoding``'s);
    ``step`` > the row size pads each row, as some drivers do."""
    if encoding not in _ENCODINGS:
        raise EncodeError(f"unsupported image encoding {encoding!r}; expected one of {list(_ENCODINGS)}")
    dtype, channels, _ = _ENCODINGS[encoding]
    a = np.ascontiguousarray(array, dtype=np.dtype("<" + dtype))
    if a.ndim == 2 and channels == 1:
        a = a[:, :, None]
    if a.ndim != 3 or a.shape[2] != channels:
        raise EncodeError(f"{encoding} wants (h, w, {channels}) {dtype}, got shape {array.shape}")
    height, width = a.shape[:2]
    row = a.reshape(height, -1).view(np.uint8)
    step = row.shape[1] if step is None else int(step)
    if step < row.shape[1]:
        raise EncodeError(f"step {step} is shorter than a row ({row.shape[1]} bytes)")
    data = np.zeros((height, step), np.uint8)
    data[:, : row.shape[1]] = row
    return _t(distro, IMAGE)(header=_header(stamp, frame_id, distro), height=height, width=width,
                             encoding=encoding, is_bigendian=0, step=step, data=data.reshape(-1))


def make_compressed_image(image: np.ndarray, stamp: float, fmt: str = "jpeg", frame_id: str = "camera",
                          distro: str = "jazzy") -> Any:
    """``sensor_msgs/msg/CompressedImage`` of a BGR, grey or 16-bit image (``fmt`` ``"jpeg"`` or ``"png"``)."""
    ok, buf = cv2.imencode(".jpg" if fmt == "jpeg" else f".{fmt}", image)
    if not ok:
        raise EncodeError(f"cv2 could not encode a {image.shape} {image.dtype} image as {fmt}")
    return _t(distro, COMPRESSED_IMAGE)(header=_header(stamp, frame_id, distro), format=fmt,
                                        data=buf.reshape(-1).astype(np.uint8))


def make_camera_info(width: int, height: int, K: np.ndarray | Sequence[float], D: Sequence[float] = (),
                     distortion_model: str = "plumb_bob", stamp: float = 0.0, frame_id: str = "camera",
                     distro: str = "jazzy") -> Any:
    """``sensor_msgs/msg/CameraInfo`` of an unrectified camera (R identity, P = [K | 0])."""
    k = np.asarray(K, dtype=np.float64).reshape(9)
    p = np.hstack([k.reshape(3, 3), np.zeros((3, 1))]).reshape(12)
    roi = _t(distro, "sensor_msgs/msg/RegionOfInterest")(x_offset=0, y_offset=0, height=0, width=0,
                                                         do_rectify=False)
    return _t(distro, CAMERA_INFO)(header=_header(stamp, frame_id, distro), height=int(height), width=int(width),
                                   distortion_model=distortion_model, d=np.asarray(D, dtype=np.float64),
                                   k=k, r=np.eye(3).reshape(9), p=p, binning_x=0, binning_y=0, roi=roi)


# -- plain values


@dataclass(frozen=True)
class Velocity:
    """A planar velocity (``Twist``): m/s forward and left, rad/s about z."""

    vx: float
    vy: float
    wz: float


@dataclass(frozen=True)
class Pose2D:
    """A ``PoseStamped`` on the ground plane (yaw from the quaternion)."""

    x: float
    y: float
    z: float
    yaw: float
    frame_id: str
    stamp: float


@dataclass(frozen=True)
class Odom:
    """``Odometry`` as the localiser needs it: pose in ``frame_id``, velocity in the body frame."""

    x: float
    y: float
    yaw: float
    vx: float
    vy: float
    wz: float
    stamp: float
    frame_id: str = "odom"
    child_frame_id: str = "base_link"


@dataclass(frozen=True)
class ImuReading:
    """``Imu``; ``orientation`` (x, y, z, w) is None when the driver marks it unknown."""

    angular_velocity: tuple[float, float, float]
    linear_acceleration: tuple[float, float, float]
    orientation: tuple[float, float, float, float] | None
    stamp: float
    frame_id: str

    @property
    def yaw(self) -> float | None:
        if self.orientation is None:
            return None
        x, y, z, w = self.orientation
        return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@dataclass(frozen=True)
class ImageFrame:
    """A camera frame: ``image`` is (h, w, 3) uint8 BGR, (h, w) uint8 grey or (h, w) uint16."""

    image: np.ndarray
    encoding: str
    stamp: float
    frame_id: str


@dataclass(frozen=True)
class CameraIntrinsics:
    """``CameraInfo``: ``K`` 3x3, ``D`` the distortion coefficients of ``distortion_model``."""

    width: int
    height: int
    K: np.ndarray
    D: np.ndarray
    distortion_model: str
    frame_id: str
    stamp: float


def _vel(t: Any) -> Velocity:
    return Velocity(vx=t.linear.x, vy=t.linear.y, wz=t.angular.z)


def _odom(m: Any) -> Odom:
    p, v = m.pose.pose, m.twist.twist
    return Odom(x=p.position.x, y=p.position.y, yaw=_yaw(p.orientation), vx=v.linear.x, vy=v.linear.y,
                wz=v.angular.z, stamp=_seconds(m.header), frame_id=m.header.frame_id,
                child_frame_id=m.child_frame_id)


def _pose2d(m: Any) -> Pose2D:
    p = m.pose
    return Pose2D(x=p.position.x, y=p.position.y, z=p.position.z, yaw=_yaw(p.orientation),
                  frame_id=m.header.frame_id, stamp=_seconds(m.header))


def _imu(m: Any) -> ImuReading:
    q = m.orientation
    known = len(m.orientation_covariance) == 0 or m.orientation_covariance[0] != -1.0
    if known:
        _yaw(q)  # rejects a zero or non-unit quaternion
    return ImuReading(angular_velocity=(m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z),
                      linear_acceleration=(m.linear_acceleration.x, m.linear_acceleration.y,
                                           m.linear_acceleration.z),
                      orientation=(q.x, q.y, q.z, q.w) if known else None, stamp=_seconds(m.header),
                      frame_id=m.header.frame_id)


def image_array(m: Any) -> np.ndarray:
    """The numpy image of a ``sensor_msgs/msg/Image`` (BGR, grey or uint16; a copy, never a view)."""
    if m.encoding not in _ENCODINGS:
        raise DecodeError(f"unsupported image encoding {m.encoding!r}; expected one of {list(_ENCODINGS)}",
                          "invalid")
    dtype, channels, to_bgr = _ENCODINGS[m.encoding]
    item = np.dtype(dtype).itemsize
    h, w, step = int(m.height), int(m.width), int(m.step)
    row_bytes = w * channels * item
    data = np.asarray(m.data, dtype=np.uint8).reshape(-1)
    if h <= 0 or w <= 0 or step < row_bytes or data.size < step * h or (channels == 2 and w % 2):
        raise DecodeError(f"{m.encoding} image {w}x{h}, step {step}: {data.size} bytes do not fit", "invalid")
    rows = data[: step * h].reshape(h, step)[:, :row_bytes]
    order = ">" if m.is_bigendian and item > 1 else "<"
    img = np.ascontiguousarray(rows).view(np.dtype(order + dtype)).reshape(h, w, channels)
    if to_bgr is not None:
        return cv2.cvtColor(img, to_bgr)
    img = img.astype(np.dtype(dtype), copy=True)
    return img[:, :, 0] if channels == 1 else img


def compressed_array(m: Any) -> np.ndarray:
    """The numpy image of a ``sensor_msgs/msg/CompressedImage`` (jpeg/png; ``compressedDepth`` 16-bit png)."""
    data = np.asarray(m.data, dtype=np.uint8).reshape(-1)
    if "compresseddepth" in m.format.lower():
        if "16uc1" not in m.format.lower():
            raise DecodeError(f"unsupported compressed depth format {m.format!r} (only 16UC1)", "invalid")
        data = data[12:]  # compressed_depth_image_transport's 12-byte config header precedes the png
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if img is None:
        raise DecodeError(f"compressed image ({m.format!r}, {data.size} bytes) does not decode", "invalid")
    if img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return img


def _camera_info(m: Any) -> CameraIntrinsics:
    k = np.asarray(m.k, dtype=np.float64)
    if k.size != 9 or m.width <= 0 or m.height <= 0:
        raise DecodeError(f"CameraInfo {m.width}x{m.height} with {k.size} K values", "invalid")
    return CameraIntrinsics(width=int(m.width), height=int(m.height), K=k.reshape(3, 3).copy(),
                            D=np.asarray(m.d, dtype=np.float64).copy(), distortion_model=m.distortion_model,
                            frame_id=m.header.frame_id, stamp=_seconds(m.header))


CONVERTERS: dict[str, Callable[[Any], Any]] = {
    TWIST: _vel,
    POSE_STAMPED: _pose2d,
    ODOMETRY: _odom,
    IMU: _imu,
    IMAGE: lambda m: ImageFrame(image_array(m), m.encoding, _seconds(m.header), m.header.frame_id),
    COMPRESSED_IMAGE: lambda m: ImageFrame(compressed_array(m), m.format, _seconds(m.header), m.header.frame_id),
    CAMERA_INFO: _camera_info,
    STRING: lambda m: m.data,
}


def to_value(msg_type: str, msg: Any) -> Any:
    """The plain value of a decoded message (see :data:`CONVERTERS`); the message itself for other types."""
    convert = CONVERTERS.get(msg_type)
    if convert is None:
        return msg
    try:
        return convert(msg)
    except DecodeError:
        raise
    except Exception as exc:  # a field of the wrong shape that CDR allowed
        raise DecodeError(f"{msg_type}: {exc}", "invalid") from None


def decode_value(msg_type: str, data: bytes | memoryview, distro: str = "jazzy") -> Any:
    """:func:`decode` then :func:`to_value`: bytes to an :class:`Odom`, :class:`ImageFrame`..."""
    return to_value(msg_type, decode(msg_type, data, distro))
