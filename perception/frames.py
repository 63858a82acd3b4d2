"""What one tick of sensing delivers to a robot: the FrameBundle every source (simulator, replay, cameras) yields.

Plain data with a lossless JSON form (floats survive ``json`` round trips exactly), so a
recorded fixture stream replays bit for bit. Images and depth travel beside the JSON.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

Box = tuple[float, float, float, float]  # x, y, w, h in pixels (top-left corner, size)


def box_pixels(box, width: int, height: int) -> tuple[int, int, int, int]:
    """The whole pixels ``[x0, x1) x [y0, y1)`` that ``box`` covers inside a ``width`` x ``height`` image (empty or
    negative spans where it lies outside)."""
    x, y, w, h = (float(v) for v in box)
    return (max(int(np.floor(x)), 0), max(int(np.floor(y)), 0),
            min(int(np.ceil(x + w)), width), min(int(np.ceil(y + h)), height))


@dataclass(frozen=True)
class Odometry:
    """Dead-reckoned pose from wheel encoders (Luo eq. 2) and the body velocity behind it."""

    x: float
    y: float
    theta: float
    vx: float  # body frame, m/s
    vy: float
    wz: float  # rad/s
    wheel_speeds: tuple[float, float, float] = (0.0, 0.0, 0.0)  # encoder rad/s, motor side


@dataclass(frozen=True)
class ImuSample:
    gyro_z: float  # rad/s
    accel_x: float  # body frame, m/s^2 (gravity removed)
    accel_y: float


@dataclass(frozen=True)
class MarkerPose:
    """External localiser fix (the Luo paper's ceiling camera and ARToolKit marker)."""

    x: float
    y: float
    theta: float


@dataclass(frozen=True)
class BoxTruth:
    actor: str  # "target" or a bystander's name
    kind: str  # "robot" | "human"
    box: Box | None  # bounding box of the visible pixels, None when nothing is visible
    full_box: Box | None  # box of the actor's silhouette ignoring occluders (clipped to the image)
    visible_fraction: float  # visible pixels / silhouette pixels inside the image
    truncated: bool = False  # silhouette touches the image border


@dataclass(frozen=True)
class ActorTruth:
    kind: str
    x: float
    y: float
    heading: float
    speed: float


@dataclass(frozen=True)
class Truth:
    robot_pose: tuple[float, float, float]
    actors: dict[str, ActorTruth]
    boxes: dict[str, list[BoxTruth]]  # camera name -> one entry per actor that the camera could see
    collisions: tuple[str, ...] = ()  # what the robot touched this tick ("wall", "obstacle:box0", "target", ...)

    @property
    def collision(self) -> bool:
        return bool(self.collisions)


@dataclass(frozen=True)
class CameraInfo:
    """Static calibration of one camera: enough to rebuild its model and to place it on the robot."""

    name: str  # "left", "right", "ir_left", "ir_right", "omni"
    model: str  # "pinhole" | "omni"
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    xi: float = 0.0  # omni only
    mount_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # optical centre in the body frame
    yaw_rad: float = 0.0  # optical axis heading in the body frame (omni: direction of image +x)
    modality: str = "rgb"  # "rgb" | "thermal"
    has_depth: bool = False
    # thermal cameras: the temperatures (degC) that grey levels 0 and 255 stand for (linear in between); None: unknown
    temp_range_c: tuple[float, float] | None = None


@dataclass(frozen=True)
class LaserInfo:
    """Static description of a 2-D laser range finder (ROS ``sensor_msgs/LaserScan`` fields plus its mount).

    Beam ``i`` points at ``angle_min + i * angle_increment`` (radians, counter-clockwise from the sensor's
    x axis, which is turned by ``yaw_rad`` from the body's x axis); the scan plane is level at ``mount_m[2]``.
    """

    name: str
    n_beams: int
    angle_min: float
    angle_increment: float
    range_min: float
    range_max: float
    rate_hz: float = 40.0
    range_noise_m: float = 0.0  # 1-sigma, as specified by the maker
    mount_m: tuple[float, float, float] = (0.0, 0.0, 0.0)  # scan centre in the body frame
    yaw_rad: float = 0.0

    @property
    def angles(self) -> np.ndarray:
        return self.angle_min + self.angle_increment * np.arange(self.n_beams)


@dataclass(frozen=True, eq=False)
class LaserScan:
    """One sweep: ranges in metres (float32, whole millimetres), NaN where the beam gave no return.

    A return beyond ``range_max`` is reported as NaN (no echo), one under ``range_min`` too.
    """

    t: float
    info: LaserInfo
    ranges: np.ndarray

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, LaserScan):
            return NotImplemented
        return (self.t == other.t and self.info == other.info
                and np.array_equal(self.ranges, other.ranges, equal_nan=True))

    def points(self) -> np.ndarray:
        """(N, 2) end points of the valid beams in the sensor frame."""
        a = self.info.angles
        ok = np.isfinite(self.ranges)
        r = self.ranges[ok].astype(np.float64)
        return np.stack([r * np.cos(a[ok]), r * np.sin(a[ok])], axis=1)


@dataclass
class FrameBundle:
    t: float
    tick: int
    robot: str
    images: dict[str, np.ndarray]  # camera name -> BGR uint8 (rgb) or grey uint8 (thermal)
    depth: np.ndarray | None  # float32 metres aligned with "left", NaN where invalid
    odometry: Odometry
    imu: ImuSample
    marker: MarkerPose | None
    truth: Truth | None = None
    extras: dict[str, Any] = field(default_factory=dict)
    scans: dict[str, LaserScan] = field(default_factory=dict)  # laser name -> latest sweep (sensor kind "laser")

    def meta(self) -> dict[str, Any]:
        """The non-image part as JSON-ready data."""
        return {
            "t": self.t, "tick": self.tick, "robot": self.robot,
            "odometry": asdict(self.odometry), "imu": asdict(self.imu),
            "marker": None if self.marker is None else asdict(self.marker),
            "truth": None if self.truth is None else truth_to_dict(self.truth),
            "extras": self.extras,
        }

    @staticmethod
    def from_meta(meta: dict[str, Any], images: dict[str, np.ndarray], depth: np.ndarray | None,
                  scans: dict[str, LaserScan] | None = None) -> FrameBundle:
        o = meta["odometry"]
        return FrameBundle(
            t=meta["t"], tick=meta["tick"], robot=meta["robot"], images=images, depth=depth,
            odometry=Odometry(**{**o, "wheel_speeds": tuple(o["wheel_speeds"])}),
            imu=ImuSample(**meta["imu"]),
            marker=None if meta["marker"] is None else MarkerPose(**meta["marker"]),
            truth=None if meta["truth"] is None else truth_from_dict(meta["truth"]),
            extras=dict(meta.get("extras", {})),
            scans=dict(scans or {}),
        )


def truth_to_dict(t: Truth) -> dict[str, Any]:
    return {
        "robot_pose": list(t.robot_pose),
        "actors": {k: asdict(v) for k, v in t.actors.items()},
        "boxes": {cam: [asdict(b) for b in bs] for cam, bs in t.boxes.items()},
        "collisions": list(t.collisions),
    }


def _box(v: Any) -> Box | None:
    return None if v is None else tuple(v)  # type: ignore[return-value]


def truth_from_dict(d: dict[str, Any]) -> Truth:
    return Truth(
        robot_pose=tuple(d["robot_pose"]),  # type: ignore[arg-type]
        actors={k: ActorTruth(**v) for k, v in d["actors"].items()},
        boxes={cam: [BoxTruth(**{**b, "box": _box(b["box"]), "full_box": _box(b["full_box"])}) for b in bs]
               for cam, bs in d["boxes"].items()},
        collisions=tuple(d["collisions"]),
    )


def camera_info_to_dict(c: CameraInfo) -> dict[str, Any]:
    return asdict(c)


def camera_info_from_dict(d: dict[str, Any]) -> CameraInfo:
    rng = d.get("temp_range_c")
    return CameraInfo(**{**d, "mount_m": tuple(d["mount_m"]), **({"temp_range_c": tuple(rng)} if rng else {})})


def laser_info_to_dict(i: LaserInfo) -> dict[str, Any]:
    return asdict(i)


def laser_info_from_dict(d: dict[str, Any]) -> LaserInfo:
    return LaserInfo(**{**d, "mount_m": tuple(d["mount_m"])})


def quantise_depth_m(depth: np.ndarray) -> np.ndarray:
    """Round metres to whole millimetres (NaN kept), so a 16-bit PNG stores depth losslessly."""
    return depth_from_mm_u16(depth_to_mm_u16(depth))


def depth_to_mm_u16(depth: np.ndarray) -> np.ndarray:
    """Depth in metres to uint16 millimetres, 0 where invalid (NaN, non-positive or beyond 65.5 m)."""
    mm = np.rint(depth * np.float32(1000.0))
    mm[~((mm > 0) & (mm <= 65535))] = 0  # also catches NaN and inf
    return mm.astype(np.uint16)


def depth_from_mm_u16(mm: np.ndarray) -> np.ndarray:
    out = mm.astype(np.float32) / np.float32(1000.0)
    out[mm == 0] = np.nan
    return out
