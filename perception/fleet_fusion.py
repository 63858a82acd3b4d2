"""One fleet's view of one target: every robot's latest observation fused into a single estimate, and who goes.

Each robot shares its latest observation (a position with a covariance, a bearing ray, or both, and its own
pose). Every robot runs the same fusion over the same shared observations, its own included, so the robots
agree on the estimate and on the assignment without a leader:

* sources: each robot's position estimate, and the ground-plane intersection of every pair of bearing rays
  from two different robots (TMF eq. 4-5; the O-D ray with the stereo camera's ray), with a first-order
  covariance from the bearings' angular noise;
* fusion: :class:`perception.fusion.MapFuser` (MAP, TMF eq. 10-12, or covariance intersection), each source's
  variance ``blend`` x the one learnt online from its agreement with the fused result + ``(1 - blend)`` x its own
  covariance (``fleet.blend``, 0.5: the target filter's own covariances alone are overconfident);
* assignment: :class:`perception.assignment.Assigner` (Hungarian, gating, switching penalty; eq. 13 when there
  is one target).

Every input is screened again here (finite, within ``max_position_m``), own observation and ray intersections
included, and a non-finite result is no result: one absurd value must never reach the trace or the report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from perception.assignment import Assigner
from perception.fusion import FusedEstimate, MapFuser, SensorAccuracy, SensorEstimate
from perception.triangulation import Ray, triangulate


@dataclass(frozen=True, eq=False)
class Observation:
    """A robot's latest view of the target, as it shared it."""

    robot: str
    t: float
    sensor: str
    xy: np.ndarray | None = None  # (2,) world position, when the robot measures range
    cov: np.ndarray | None = None  # (2, 2)
    ray: Ray | None = None  # world bearing ray through the target
    pose: np.ndarray | None = None  # (3,) the robot's own [x, y, theta]
    claim: str | None = None  # the target this robot was assigned to last (shared, for the switching penalty)


@dataclass(frozen=True, eq=False)
class FleetEstimate:
    xy: np.ndarray
    cov: np.ndarray
    t: float
    sources: dict[str, float]  # source -> weight in the fusion
    rays: list[tuple[str, Ray]] = field(default_factory=list)  # the rays that were triangulated
    triangulated: dict[str, np.ndarray] = field(default_factory=dict)  # "a+b" -> ray intersection


def flat_ray(ray: Ray) -> Ray | None:
    """The ray projected onto the ground plane: the paper's distance is planar, and two cameras' rays through
    a person's centre meet different body points at different heights."""
    d = np.array([ray.direction[0], ray.direction[1], 0.0])
    if np.linalg.norm(d) < 1e-9:
        return None
    return Ray(np.array([ray.origin[0], ray.origin[1], 0.0]), d)


def _rotated(ray: Ray, angle: float) -> Ray:
    c, s = math.cos(angle), math.sin(angle)
    d = ray.direction
    return Ray(ray.origin, np.array([c * d[0] - s * d[1], s * d[0] + c * d[1], 0.0]))


def intersect_bearings(r1: Ray, r2: Ray, sigma_rad: float,
                       max_gap_m: float = 0.3) -> tuple[np.ndarray, np.ndarray] | None:
    """Ground-plane intersection of two bearings and its covariance for ``sigma_rad`` of azimuth noise on each.

    None when the rays are near-parallel, meet behind a camera or miss each other (see ``triangulate``).
    """
    f1, f2 = flat_ray(r1), flat_ray(r2)
    if f1 is None or f2 is None:
        return None
    tri = triangulate(f1, f2, max_gap_m=max_gap_m)
    if not tri.valid:
        return None
    xy = np.asarray(tri.point[:2], float)
    h = 1e-4
    cols = []
    for k in range(2):  # numerical Jacobian of the intersection in the two azimuths
        a, b = (_rotated(f1, h), f2) if k == 0 else (f1, _rotated(f2, h))
        t = triangulate(a, b, max_gap_m=max_gap_m + 1.0, min_angle_deg=0.0)
        if not t.valid:
            return None
        cols.append((np.asarray(t.point[:2], float) - xy) / h)
    j = np.stack(cols, axis=1)
    return xy, j @ j.T * sigma_rad**2 + np.eye(2) * 1e-6


class FleetFusion:
    """Fuses the fleet's shared observations; one instance per robot, fed the same observations on every robot."""

    def __init__(self, mode: str = "map", max_age_s: float = 0.5, bearing_sigma_deg: float = 1.0,
                 max_gap_m: float = 0.3, gate_m: float = 12.0, switch_penalty_m: float = 0.5,
                 blend: float = 0.5, max_position_m: float = 1000.0) -> None:
        # blend: MapFuser's share of the learnt accuracy in each source's variance (0: its own covariance only)
        # max_position_m: estimates beyond it on either axis are left out (app.transport.messages.Limits)
        self.fuser = MapFuser(mode=mode, prior="average", blend=blend,
                              accuracy=SensorAccuracy(alpha=0.05, initial=0.01, floor=1e-6))
        self.assigner = Assigner(gate_m=gate_m, switch_penalty_m=switch_penalty_m)
        self.max_age_s = float(max_age_s)
        self.sigma_rad = math.radians(bearing_sigma_deg)
        self.max_gap_m = float(max_gap_m)
        self.max_position_m = float(max_position_m)

    def _plausible(self, xy: np.ndarray | None, cov: np.ndarray | None = None) -> bool:
        if xy is None:
            return False
        xy = np.asarray(xy, float)
        return bool(np.all(np.isfinite(xy)) and np.all(np.abs(xy) <= self.max_position_m)
                    and (cov is None or np.all(np.isfinite(cov))))

    def fuse(self, observations: list[Observation], now: float) -> FleetEstimate | None:
        fresh = sorted((o for o in observations if now - o.t <= self.max_age_s), key=lambda o: o.robot)
        estimates = [SensorEstimate(o.robot, o.sensor, o.xy, o.cov, o.t) for o in fresh
                     if o.cov is not None and self._plausible(o.xy, o.cov)]
        rays = [(o.robot, o.ray, o.t) for o in fresh if o.ray is not None]
        triangulated: dict[str, np.ndarray] = {}
        used: list[tuple[str, Ray]] = []
        for i in range(len(rays)):
            for j in range(i + 1, len(rays)):
                (ra, a, ta), (rb, b, tb) = rays[i], rays[j]
                hit = intersect_bearings(a, b, self.sigma_rad, self.max_gap_m)
                if hit is None or not self._plausible(*hit):
                    continue
                name = f"{ra}+{rb}"
                triangulated[name] = hit[0]
                estimates.append(SensorEstimate(name, "triangulation", hit[0], hit[1], max(ta, tb)))
                used += [(ra, a), (rb, b)]
        if not estimates:
            return None
        fused: FusedEstimate | None = self.fuser.fuse(estimates)
        if fused is None or not (np.all(np.isfinite(fused.xy)) and np.all(np.isfinite(fused.cov))):
            return None
        return FleetEstimate(np.asarray(fused.xy, float), np.asarray(fused.cov, float), float(fused.t),
                             dict(fused.weights), used, triangulated)

    def assign(self, robot_xy: dict[str, np.ndarray], target_xy: dict[str, np.ndarray],
               claims: dict[str, str] | None = None) -> dict[str, str]:
        """``{target: robot}``. The switching penalty applies against ``claims`` (robot -> target each robot
        says it holds, as shared): a previous assignment every robot knows alike, so that all of them reach
        the same answer (a robot's own memory of its last assignment would differ from robot to robot)."""
        by_robot = self.assigner.assign(robot_xy, target_xy, previous=claims or {})
        return {t: r for r, t in sorted(by_robot.items())}
