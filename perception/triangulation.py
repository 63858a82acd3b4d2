"""Rays from pixels and their intersection (TMF, Benli et al., eq. 1, 2, 4, 5 as corrected in the seeds README).

A pixel of either camera model is lifted to a unit ray in its optical frame (``lift``), turned into
the robot body frame (``mount_rotation``) and then into the world (``body_to_world``). Two such rays,
typically the O-D camera's ray on one robot and a perspective stereo camera's ray on another, are
intersected by the closest points of two rays; the gap between those closest points is the quality
measure of the estimate.

Parabolic mirror (eq. 1). The paper's mirror ``z_m = (x_m^2 + y_m^2)/(2b) - b/2`` is a paraboloid with
its focus at the origin and its vertex at ``(0, 0, -b/2)``; the ray leaves the focus towards the mirror
point ``(x_m, y_m, z_m)``. It is Mei's unified model with ``xi = 1``: with the Mei normalised
coordinates ``m = ((u - cx)/fx, (v - cy)/fy)``, the mirror point is ``x_m = b m_x``, ``y_m = b m_y``
(the Mei focal length is ``b`` times the orthographic camera's pixels per mirror unit), and the paper's
mirror ``z`` axis points back towards the camera, i.e. Mei's ``z`` is ``-z_m``:
``parabolic_mirror_ray(b m_x, b m_y, b) == diag(1, 1, -1) @ OmniCamera(xi=1).lift(u, v)`` for any ``b > 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from perception.cameras import body_to_world, camera_from_info, mount_rotation
from perception.frames import CameraInfo


def _vec3(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 3-vector, got {x!r}")
    return a


@dataclass(frozen=True)
class Ray:
    """A half-line ``origin + s * direction`` (s >= 0) with a unit ``direction``; world frame unless stated."""

    origin: np.ndarray
    direction: np.ndarray

    def __post_init__(self) -> None:
        o = _vec3(self.origin, "origin")
        d = _vec3(self.direction, "direction")
        n = float(np.linalg.norm(d))
        if n < 1e-12:
            raise ValueError("ray direction must be non-zero")
        object.__setattr__(self, "origin", o)
        object.__setattr__(self, "direction", d / n)

    def at(self, s: float) -> np.ndarray:
        return self.origin + float(s) * self.direction


def pixel_ray(u: float, v: float, info: CameraInfo, robot_pose) -> Ray:
    """World ray through pixel (u, v) of the camera ``info`` on a robot at planar pose [x, y, theta].

    Works for pinhole and omni (Mei) cameras, including omni rays more than 90 degrees off the mirror axis.
    """
    with np.errstate(invalid="ignore"):  # a pixel outside a hyperbolic mirror's image lifts to NaN
        d_opt = camera_from_info(info).lift(np.array([[float(u), float(v)]]))[0]
    if not np.all(np.isfinite(d_opt)):
        raise ValueError(f"pixel ({u}, {v}) does not lift to a ray for camera {info.name!r}")
    r_wb, t_wb = body_to_world(robot_pose)
    r_bo = mount_rotation(info.model, info.yaw_rad)
    origin = r_wb @ np.asarray(info.mount_m, dtype=np.float64) + t_wb
    return Ray(origin, r_wb @ (r_bo @ d_opt))


def parabolic_mirror_ray(x_m: float, y_m: float, b: float) -> np.ndarray:
    """Unit direction from the mirror focus to the mirror point of TMF eq. 1 (parabolic mirror, parameter b).

    ``z_m = (x_m^2 + y_m^2)/(2b) - b/2``; see the module docstring for the match with the Mei lift (xi = 1).
    """
    b = float(b)
    if not (b > 0.0 and math.isfinite(b)):
        raise ValueError(f"mirror parameter b must be positive, got {b}")
    z_m = (x_m * x_m + y_m * y_m) / (2.0 * b) - b / 2.0
    p = np.array([x_m, y_m, z_m], dtype=np.float64)
    return p / np.linalg.norm(p)


def relative_pose(pose_a, pose_b) -> tuple[np.ndarray, np.ndarray]:
    """Robot b's body frame expressed in robot a's body frame (TMF eq. 2's R_s, t_s).

    A point ``p_b`` in b's frame is ``R @ p_b + t`` in a's frame.
    """
    r_a, t_a = body_to_world(pose_a)
    r_b, t_b = body_to_world(pose_b)
    return r_a.T @ r_b, r_a.T @ (t_b - t_a)


def transform_ray(ray: Ray, r: np.ndarray, t: np.ndarray) -> Ray:
    """Move a ray by the rigid transform ``p -> R p + t`` (the origin moves, the direction only turns).

    TMF eq. 2 adds ``t_s`` to the direction itself; a direction is not translated, its origin is.
    """
    r = np.asarray(r, dtype=np.float64)
    if r.shape != (3, 3):
        raise ValueError("R must be 3x3")
    return Ray(r @ ray.origin + _vec3(t, "t"), r @ ray.direction)


@dataclass(frozen=True)
class Triangulation:
    """Closest-point intersection of two rays.

    ``point`` is the midpoint of the closest points when ``valid``, else None. ``u``, ``v`` are the ray
    parameters (metres along each unit direction) and ``gap_m`` the distance between the closest points;
    they are NaN for near-parallel rays. ``reason`` is "ok", "parallel", "behind_camera" or "gap".
    """

    point: np.ndarray | None
    gap_m: float
    u: float
    v: float
    valid: bool
    reason: str


def triangulate(r1: Ray, r2: Ray, max_gap_m: float = 0.3, min_angle_deg: float = 2.0) -> Triangulation:
    """Intersect two rays by their closest points (TMF eq. 4-5, corrected).

    Invalid when the rays are within ``min_angle_deg`` of parallel (or antiparallel), when the closest
    point lies behind either camera (u < 0 or v < 0), or when the gap exceeds ``max_gap_m``.
    """
    if max_gap_m < 0 or not 0 <= min_angle_deg < 90:
        raise ValueError("max_gap_m must be >= 0 and min_angle_deg in [0, 90)")
    d1, d2 = r1.direction, r2.direction
    w = r1.origin - r2.origin
    a = float(d1 @ d1)
    b = float(d1 @ d2)
    c = float(d2 @ d2)
    d = float(d1 @ w)
    e = float(d2 @ w)
    den = a * c - b * b  # |d1 x d2|^2
    angle = math.degrees(math.atan2(float(np.linalg.norm(np.cross(d1, d2))), abs(b)))
    nan = float("nan")
    if den <= 1e-15 or angle < min_angle_deg:
        return Triangulation(None, nan, nan, nan, False, "parallel")
    u = (b * e - c * d) / den
    v = (a * e - b * d) / den
    p1, p2 = r1.at(u), r2.at(v)
    gap = float(np.linalg.norm(p1 - p2))
    if u < 0.0 or v < 0.0:
        return Triangulation(None, gap, u, v, False, "behind_camera")
    if gap > max_gap_m:
        return Triangulation(None, gap, u, v, False, "gap")
    return Triangulation((p1 + p2) / 2.0, gap, u, v, True, "ok")
