"""The estimate message robots share, versioned, with strict validation on the way in.

Wire format: compact UTF-8 JSON, e.g.
``{"version":2,"robot":"r1","t":12.5,"sensor":"thermal","target":"target","mean":[1.0,2.0],"cov":[[1,0],[0,1]],
"pose":[0.5,0.2,1.57]}``.

Version 2 adds two optional fields to version 1's: ``ray`` (a bearing: ``{"origin": [x, y, z], "direction":
[dx, dy, dz]}`` in the world frame, from a camera that measures no range, e.g. the omnidirectional one) and
``pose`` (the sender's [x, y, theta], for assignment) and ``claim`` (the target the sender is assigned to,
so that every robot applies the assignment's switching penalty to the same previous assignment), and makes
``mean``/``cov`` optional (together): a message carries at least one of an estimate, a ray and a pose.
Version 1 messages are still accepted.
:func:`decode` never trusts the bytes: every failure is a :class:`MessageError` whose ``reason`` is one of
:data:`REASONS`, so transports can count rejections by reason and never crash their receive loop. Finite is not
enough: positions and covariances must also be plausible (:class:`Limits`), since one absurd but finite
estimate would otherwise take over every robot's fusion.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

VERSION = 2
SUPPORTED_VERSIONS = (1, 2)
DEFAULT_MAX_AGE_S = 2.0
DEFAULT_MAX_FUTURE_S = 0.5
DEFAULT_MAX_BYTES = 4096
MAX_ID_CHARS = 64
# Plausibility: a finite number can still be absurd (a mean of 1e300 m passed every other check and poisoned the
# fusion), so positions and uncertainties are bounded too; see :class:`Limits`.
DEFAULT_MAX_POSITION_M = 1000.0
DEFAULT_MIN_STD_M = 1e-3
DEFAULT_MAX_STD_M = 100.0
MAX_RAY_DIRECTION = 1e6  # a direction's norm; beyond it its products overflow in the triangulation

REASONS = ("oversized", "encoding", "json", "schema", "version", "non_finite", "covariance", "out_of_bounds",
           "cov_bounds", "future", "stale")

_REQUIRED = ("version", "robot", "t", "sensor", "target")
_FIELDS = (*_REQUIRED, "mean", "cov", "ray", "pose", "claim")


class MessageError(ValueError):
    """A message refused by :func:`decode`; ``reason`` is one of :data:`REASONS`."""

    def __init__(self, reason: str, detail: str = "") -> None:
        if reason not in REASONS:
            raise ValueError(f"unknown rejection reason {reason!r}")
        self.reason = reason
        self.detail = detail
        super().__init__(f"{reason}: {detail}" if detail else reason)


def _number(value: Any, name: str) -> float:
    # bool is an int in Python: refuse it explicitly.
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise MessageError("schema", f"{name} must be a number, got {type(value).__name__}")
    try:
        out = float(value)
    except OverflowError as exc:  # a huge JSON integer
        raise MessageError("non_finite", f"{name} overflows a float") from exc
    if not math.isfinite(out):
        raise MessageError("non_finite", f"{name} is not finite")
    return out


def _ident(value: Any, name: str) -> str:
    if not isinstance(value, str) or not value:
        raise MessageError("schema", f"{name} must be a non-empty string")
    if len(value) > MAX_ID_CHARS:
        raise MessageError("schema", f"{name} longer than {MAX_ID_CHARS} characters")
    if name == "robot" and any(c in value for c in "/*$?#"):
        raise MessageError("schema", f"robot id {value!r} contains a key-expression character")
    return value


@dataclass(frozen=True)
class Limits:
    """What a plausible message holds: every position (``mean``, ``pose`` x/y, ``ray`` origin) within
    ``max_position_m`` of the origin on each axis, and a covariance whose standard deviations (square roots of
    its eigenvalues) lie in [``min_std_m``, ``max_std_m``]. Why: finite but absurd values (1e300 m, a 1e-12 m
    claim of certainty) would otherwise dominate or overflow the fusion."""

    max_position_m: float = DEFAULT_MAX_POSITION_M
    min_std_m: float = DEFAULT_MIN_STD_M
    max_std_m: float = DEFAULT_MAX_STD_M

    def __post_init__(self) -> None:
        values = (self.max_position_m, self.min_std_m, self.max_std_m)
        if not all(isinstance(v, int | float) and math.isfinite(v) and v > 0 for v in values):
            raise ValueError(f"plausibility limits must be finite and > 0, got {values}")
        if self.min_std_m >= self.max_std_m:
            raise ValueError(f"min_std_m {self.min_std_m} must be below max_std_m {self.max_std_m}")


DEFAULT_LIMITS = Limits()


def _check_cov(cov: tuple[tuple[float, float], tuple[float, float]]) -> None:
    (a, b), (c, d) = cov
    scale = max(abs(a), abs(b), abs(c), abs(d), 1e-300)
    if abs(b - c) > 1e-9 * scale:
        raise MessageError("covariance", "covariance is not symmetric")
    # 2x2 symmetric positive definite: a > 0 and det > 0 (Sylvester's criterion).
    if not (a > 0.0 and a * d - b * c > 0.0):
        raise MessageError("covariance", "covariance is not positive definite")


def _position(values: tuple[float, ...], name: str, limits: Limits) -> None:
    bound = limits.max_position_m
    if any(abs(v) > bound for v in values):
        raise MessageError("out_of_bounds", f"{name} {list(values)} beyond +-{bound:g} m")


def check_plausible(msg: EstimateMessage, limits: Limits = DEFAULT_LIMITS) -> None:
    """:class:`MessageError` (``out_of_bounds`` or ``cov_bounds``) for a well-formed message whose numbers are
    implausible under ``limits``; also run by :func:`decode`. Expects a covariance already checked symmetric."""
    if msg.mean is not None:
        _position(msg.mean, "mean", limits)
        (a, b), (_, d) = msg.cov
        # eigenvalues of a symmetric 2x2, written so that nothing overflows (hypot, no squares)
        half = 0.5 * (a + d)
        r = math.hypot(0.5 * (a - d), b)
        lo, hi = half - r, half + r
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo < limits.min_std_m * limits.min_std_m \
                or hi > limits.max_std_m * limits.max_std_m:
            raise MessageError("cov_bounds", f"standard deviations {math.sqrt(max(lo, 0.0)):.3g}-"
                                             f"{math.sqrt(max(hi, 0.0)):.3g} m outside [{limits.min_std_m:g}, "
                                             f"{limits.max_std_m:g}] m")
    if msg.pose is not None:
        _position(msg.pose[:2], "pose", limits)
    if msg.ray is not None:
        _position(msg.ray[0], "ray.origin", limits)
        if math.hypot(*msg.ray[1]) > MAX_RAY_DIRECTION:
            raise MessageError("out_of_bounds", f"ray.direction longer than {MAX_RAY_DIRECTION:g}")


@dataclass(frozen=True)
class EstimateMessage:
    """One robot's view of one target at time ``t`` (s): an estimate ``mean`` [x, y] (m) with its 2x2 ``cov``
    (m^2), and/or a bearing ``ray`` (origin, direction) in the world frame; ``pose`` is the sender's own
    [x, y, theta]."""

    robot: str
    t: float
    sensor: str
    mean: tuple[float, float] | None = None
    cov: tuple[tuple[float, float], tuple[float, float]] | None = None
    target: str = "target"
    version: int = field(default=VERSION)
    ray: tuple[tuple[float, float, float], tuple[float, float, float]] | None = None
    pose: tuple[float, float, float] | None = None
    claim: str | None = None

    def __post_init__(self) -> None:
        # Coerce lists/arrays to tuples of floats so messages compare and hash by value.
        if (self.mean is None) != (self.cov is None):
            raise MessageError("schema", "mean and cov go together")
        if self.mean is not None:
            mean = tuple(float(v) for v in self.mean)
            cov = tuple(tuple(float(v) for v in row) for row in self.cov)
            if len(mean) != 2 or len(cov) != 2 or any(len(row) != 2 for row in cov):
                raise MessageError("schema", "mean must be [x, y] and cov 2x2")
            object.__setattr__(self, "mean", mean)
            object.__setattr__(self, "cov", cov)
        if self.ray is not None:
            ray = tuple(tuple(float(v) for v in part) for part in self.ray)
            if len(ray) != 2 or any(len(part) != 3 for part in ray):
                raise MessageError("schema", "ray must be (origin [x, y, z], direction [dx, dy, dz])")
            object.__setattr__(self, "ray", ray)
        if self.pose is not None:
            pose = tuple(float(v) for v in self.pose)
            if len(pose) != 3:
                raise MessageError("schema", "pose must be [x, y, theta]")
            object.__setattr__(self, "pose", pose)
        if self.mean is None and self.ray is None and self.pose is None:
            raise MessageError("schema", "a message carries at least one of mean/cov, ray and pose")
        object.__setattr__(self, "t", float(self.t))

    @property
    def has_estimate(self) -> bool:
        return self.mean is not None

    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"version": self.version, "robot": self.robot, "t": self.t, "sensor": self.sensor,
                               "target": self.target}
        if self.mean is not None:
            out["mean"], out["cov"] = list(self.mean), [list(r) for r in self.cov]
        if self.ray is not None:
            out["ray"] = {"origin": list(self.ray[0]), "direction": list(self.ray[1])}
        if self.pose is not None:
            out["pose"] = list(self.pose)
        if self.claim is not None:
            out["claim"] = self.claim
        return out

    def encode(self) -> bytes:
        """Compact UTF-8 JSON. Refuses non-finite numbers (``allow_nan=False``) rather than sending them."""
        return json.dumps(self.to_dict(), separators=(",", ":"), allow_nan=False).encode("utf-8")

    def to_estimate(self):
        """As a :class:`perception.fusion.SensorEstimate` (``source`` is the robot id, ``kind`` the sensor)."""
        from perception.fusion import SensorEstimate

        if self.mean is None:
            raise ValueError(f"message from {self.robot!r} carries no estimate")
        return SensorEstimate(source=self.robot, kind=self.sensor, xy=list(self.mean),
                              cov=[list(r) for r in self.cov], t=self.t)

    @classmethod
    def from_estimate(cls, est: Any, robot: str | None = None, target: str = "target") -> EstimateMessage:
        """From a ``SensorEstimate`` (``robot`` defaults to its ``source``)."""
        return cls(robot=robot or est.source, t=float(est.t), sensor=est.kind,
                   mean=tuple(float(v) for v in est.xy[:2]),
                   cov=tuple(tuple(float(v) for v in row[:2]) for row in est.cov[:2]), target=target)


def _reject_constant(name: str) -> float:
    # json.loads accepts NaN/Infinity by default; they are not JSON.
    raise MessageError("non_finite", f"{name} is not finite")


def decode(data: bytes, now: float, max_age_s: float = DEFAULT_MAX_AGE_S,
           max_future_s: float = DEFAULT_MAX_FUTURE_S, max_bytes: int = DEFAULT_MAX_BYTES,
           limits: Limits = DEFAULT_LIMITS) -> EstimateMessage:
    """Parse and validate one message received at ``now``; :class:`MessageError` with a reason otherwise.

    Checks run cheapest first: size, UTF-8, JSON, fields and types, version, finiteness, covariance SPD,
    then time (future-dated beyond ``max_future_s``, older than ``max_age_s``), then plausibility (``limits``).
    """
    if not isinstance(data, bytes | bytearray | memoryview):
        raise MessageError("schema", f"payload must be bytes, got {type(data).__name__}")
    if len(data) > max_bytes:
        raise MessageError("oversized", f"{len(data)} bytes > {max_bytes}")
    try:
        text = bytes(data).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise MessageError("encoding", "payload is not UTF-8") from exc
    try:
        obj = json.loads(text, parse_constant=_reject_constant)
    except MessageError:
        raise
    except (ValueError, RecursionError) as exc:
        raise MessageError("json", "payload is not JSON") from exc
    if not isinstance(obj, dict):
        raise MessageError("schema", "message must be a JSON object")
    if "version" not in obj:
        raise MessageError("schema", "missing field version")
    version = obj["version"]
    if isinstance(version, bool) or not isinstance(version, int):
        raise MessageError("schema", "version must be an integer")
    if version not in SUPPORTED_VERSIONS:
        raise MessageError("version", f"unknown version {version}; this build speaks {SUPPORTED_VERSIONS}")
    obj.setdefault("target", "target")
    missing = [k for k in _REQUIRED if k not in obj]
    if version == 1:
        missing += [k for k in ("mean", "cov") if k not in obj]
    if missing:
        raise MessageError("schema", f"missing field(s) {', '.join(missing)}")
    known = _FIELDS if version >= 2 else (*_REQUIRED, "mean", "cov")
    extra = sorted(set(obj) - set(known))
    if extra:
        raise MessageError("schema", f"unknown field(s) {', '.join(extra)}")
    robot = _ident(obj["robot"], "robot")
    sensor = _ident(obj["sensor"], "sensor")
    target = _ident(obj["target"], "target")
    if ("mean" in obj) != ("cov" in obj):
        raise MessageError("schema", "mean and cov go together")
    if not any(k in obj for k in ("mean", "ray", "pose")):
        raise MessageError("schema", "a message carries at least one of mean/cov, ray and pose")
    t = _number(obj["t"], "t")
    mean = cov = ray = pose = None
    if "mean" in obj:
        mean_raw, cov_raw = obj["mean"], obj["cov"]
        if not isinstance(mean_raw, list) or len(mean_raw) != 2:
            raise MessageError("schema", "mean must be a list [x, y]")
        if (not isinstance(cov_raw, list) or len(cov_raw) != 2
                or any(not isinstance(r, list) or len(r) != 2 for r in cov_raw)):
            raise MessageError("schema", "cov must be a 2x2 list of lists")
        mean = (_number(mean_raw[0], "mean[0]"), _number(mean_raw[1], "mean[1]"))
        cov = tuple(tuple(_number(v, f"cov[{i}][{j}]") for j, v in enumerate(r)) for i, r in enumerate(cov_raw))
        _check_cov(cov)
    if "ray" in obj:
        ray = _ray(obj["ray"])
    if "pose" in obj:
        pose_raw = obj["pose"]
        if not isinstance(pose_raw, list) or len(pose_raw) != 3:
            raise MessageError("schema", "pose must be a list [x, y, theta]")
        pose = tuple(_number(v, f"pose[{i}]") for i, v in enumerate(pose_raw))
    if t > now + max_future_s:
        raise MessageError("future", f"t={t:.3f} is {t - now:.3f} s ahead of now={now:.3f}")
    if t < now - max_age_s:
        raise MessageError("stale", f"t={t:.3f} is {now - t:.3f} s old (max {max_age_s} s)")
    claim = _ident(obj["claim"], "claim") if "claim" in obj else None
    msg = EstimateMessage(robot=robot, t=t, sensor=sensor, mean=mean, cov=cov, target=target, version=version,
                          ray=ray, pose=pose, claim=claim)
    check_plausible(msg, limits)
    return msg


def _ray(raw: Any) -> tuple[tuple[float, ...], tuple[float, ...]]:
    if not isinstance(raw, dict) or set(raw) != {"origin", "direction"}:
        raise MessageError("schema", "ray must be an object with origin and direction")
    parts = []
    for name in ("origin", "direction"):
        v = raw[name]
        if not isinstance(v, list) or len(v) != 3:
            raise MessageError("schema", f"ray.{name} must be a list of three numbers")
        parts.append(tuple(_number(x, f"ray.{name}[{i}]") for i, x in enumerate(v)))
    if math.hypot(*parts[1]) < 1e-9:
        raise MessageError("schema", "ray.direction must not be zero")
    return parts[0], parts[1]
