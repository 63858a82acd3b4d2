"""The estimate message robots share, versioned, with strict validation on the way in.

Wire format: compact UTF-8 JSON, e.g.
``{"version":1,"robot":"r1","t":12.5,"sensor":"thermal","target":"target","mean":[1.0,2.0],"cov":[[1,0],[0,1]]}``.
:func:`decode` never trusts the bytes: every failure is a :class:`MessageError` whose ``reason`` is one of
:data:`REASONS`, so transports can count rejections by reason and never crash their receive loop.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

VERSION = 1
DEFAULT_MAX_AGE_S = 2.0
DEFAULT_MAX_FUTURE_S = 0.5
DEFAULT_MAX_BYTES = 4096
MAX_ID_CHARS = 64

REASONS = ("oversized", "encoding", "json", "schema", "version", "non_finite", "covariance", "future", "stale")

_FIELDS = ("version", "robot", "t", "sensor", "target", "mean", "cov")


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


def _check_cov(cov: tuple[tuple[float, float], tuple[float, float]]) -> None:
    (a, b), (c, d) = cov
    scale = max(abs(a), abs(b), abs(c), abs(d), 1e-300)
    if abs(b - c) > 1e-9 * scale:
        raise MessageError("covariance", "covariance is not symmetric")
    # 2x2 symmetric positive definite: a > 0 and det > 0 (Sylvester's criterion).
    if not (a > 0.0 and a * d - b * c > 0.0):
        raise MessageError("covariance", "covariance is not positive definite")


@dataclass(frozen=True)
class EstimateMessage:
    """One robot's estimate of one target: ``mean`` [x, y] (m) and 2x2 ``cov`` (m^2) at time ``t`` (s)."""

    robot: str
    t: float
    sensor: str
    mean: tuple[float, float]
    cov: tuple[tuple[float, float], tuple[float, float]]
    target: str = "target"
    version: int = field(default=VERSION)

    def __post_init__(self) -> None:
        # Coerce lists/arrays to tuples of floats so messages compare and hash by value.
        mean = tuple(float(v) for v in self.mean)
        cov = tuple(tuple(float(v) for v in row) for row in self.cov)
        if len(mean) != 2 or len(cov) != 2 or any(len(row) != 2 for row in cov):
            raise MessageError("schema", "mean must be [x, y] and cov 2x2")
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "cov", cov)
        object.__setattr__(self, "t", float(self.t))

    def to_dict(self) -> dict[str, Any]:
        return {"version": self.version, "robot": self.robot, "t": self.t, "sensor": self.sensor,
                "target": self.target, "mean": list(self.mean), "cov": [list(r) for r in self.cov]}

    def encode(self) -> bytes:
        """Compact UTF-8 JSON. Refuses non-finite numbers (``allow_nan=False``) rather than sending them."""
        return json.dumps(self.to_dict(), separators=(",", ":"), allow_nan=False).encode("utf-8")

    def to_estimate(self):
        """As a :class:`perception.fusion.SensorEstimate` (``source`` is the robot id, ``kind`` the sensor)."""
        from perception.fusion import SensorEstimate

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
           max_future_s: float = DEFAULT_MAX_FUTURE_S, max_bytes: int = DEFAULT_MAX_BYTES) -> EstimateMessage:
    """Parse and validate one message received at ``now``; :class:`MessageError` with a reason otherwise.

    Checks run cheapest first: size, UTF-8, JSON, fields and types, version, finiteness, covariance SPD,
    then time (future-dated beyond ``max_future_s``, older than ``max_age_s``).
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
    if version != VERSION:
        raise MessageError("version", f"unknown version {version}; this build speaks {VERSION}")
    obj.setdefault("target", "target")
    missing = [k for k in _FIELDS if k not in obj]
    if missing:
        raise MessageError("schema", f"missing field(s) {', '.join(missing)}")
    extra = sorted(set(obj) - set(_FIELDS))
    if extra:
        raise MessageError("schema", f"unknown field(s) {', '.join(extra)}")
    robot = _ident(obj["robot"], "robot")
    sensor = _ident(obj["sensor"], "sensor")
    target = _ident(obj["target"], "target")
    mean_raw, cov_raw = obj["mean"], obj["cov"]
    if not isinstance(mean_raw, list) or len(mean_raw) != 2:
        raise MessageError("schema", "mean must be a list [x, y]")
    if (not isinstance(cov_raw, list) or len(cov_raw) != 2
            or any(not isinstance(r, list) or len(r) != 2 for r in cov_raw)):
        raise MessageError("schema", "cov must be a 2x2 list of lists")
    t = _number(obj["t"], "t")
    mean = (_number(mean_raw[0], "mean[0]"), _number(mean_raw[1], "mean[1]"))
    cov = tuple(tuple(_number(v, f"cov[{i}][{j}]") for j, v in enumerate(r)) for i, r in enumerate(cov_raw))
    _check_cov(cov)
    if t > now + max_future_s:
        raise MessageError("future", f"t={t:.3f} is {t - now:.3f} s ahead of now={now:.3f}")
    if t < now - max_age_s:
        raise MessageError("stale", f"t={t:.3f} is {now - t:.3f} s old (max {max_age_s} s)")
    return EstimateMessage(robot=robot, t=t, sensor=sensor, mean=mean, cov=cov, target=target, version=version)
