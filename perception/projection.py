"""From a detection box and the stereo depth image to a world-frame target position with covariance.

Luo et al. eq. 3-5 with the erratum of ``shared/seeds/README.md``: the camera frame of eq. 4 has x
forward (the depth ``d``), y left and z up, so ``x = d``, ``y = -x_p d / f_x``, ``z = -y_p d / f_y`` with
``x_p = u - cx`` and ``y_p = v - cy`` in pixels. This is the OpenCV optical frame of
:mod:`perception.cameras` (x right, y down, z forward) relabelled, and ``d`` is z-depth (distance to
the camera plane), which is what the stereo depth image holds. Eq. 5 then turns the camera point by
the mount yaw, adds the mount position, and places the body on the robot pose.

Pixel coordinates follow :mod:`perception.cameras`: pixel centres at integers, so a box
``(x, y, w, h)`` covering columns ``x .. x + w - 1`` has its centre at ``x + (w - 1) / 2``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from perception.frames import Box, CameraInfo

MAD_TO_STD = 1.4826  # std of a normal distribution per unit of median absolute deviation
MIN_DEPTH_STD_M = 0.005  # floor on the reported spread: mm quantisation and a perfectly flat patch give ~0


@dataclass(frozen=True)
class DepthSample:
    depth_m: float  # median z-depth over the valid pixels of the inner box
    std_m: float  # robust per-pixel spread (1.4826 MAD, floored at MIN_DEPTH_STD_M)
    n_valid: int
    valid_fraction: float  # valid pixels / pixels in the inner box


def _inner_slices(box: Box, inner: float, shape: tuple[int, int]) -> tuple[slice, slice] | None:
    x, y, w, h = (float(v) for v in box)
    if not (w > 0 and h > 0) or not all(math.isfinite(v) for v in (x, y, w, h)):
        return None
    iw, ih = max(1.0, w * inner), max(1.0, h * inner)
    cx, cy = x + w / 2.0, y + h / 2.0  # edges: the box spans [x, x + w) in pixel-index space
    c0, c1 = int(round(cx - iw / 2.0)), int(round(cx + iw / 2.0))
    r0, r1 = int(round(cy - ih / 2.0)), int(round(cy + ih / 2.0))
    c1, r1 = max(c1, c0 + 1), max(r1, r0 + 1)
    rows, cols = shape
    c0, c1 = max(0, c0), min(cols, c1)
    r0, r1 = max(0, r0), min(rows, r1)
    if c1 <= c0 or r1 <= r0:
        return None
    return slice(r0, r1), slice(c0, c1)


def box_depth(depth: np.ndarray | None, box: Box, inner: float = 0.5, min_valid: int = 15, min_m: float = 0.1,
              max_m: float = 20.0) -> DepthSample | None:
    """Median z-depth of the nearest surface among the valid pixels in the central ``inner`` part of ``box``.

    Only the box's inner part is read (a slice, no full-frame work): its border holds background
    and the depth edges where stereo fails. NaN, inf, zero and depths outside ``[min_m, max_m]``
    are rejected. Returns None when fewer than ``min_valid`` pixels remain or the box misses the image.
    """
    if depth is None:
        return None
    sl = _inner_slices(box, inner, depth.shape[:2])
    if sl is None:
        return None
    patch = depth[sl]
    vals = patch[np.isfinite(patch)]
    vals = vals[(vals > 0.0) & (vals >= min_m) & (vals <= max_m)].astype(np.float64)
    n = int(vals.size)
    if n < max(1, min_valid):
        return None
    vals = _front_cluster(vals, min_valid)
    med = float(np.median(vals))
    mad = float(np.median(np.abs(vals - med)))
    return DepthSample(med, max(MAD_TO_STD * mad, MIN_DEPTH_STD_M), n, n / patch.size)


def _front_cluster(vals: np.ndarray, min_valid: int) -> np.ndarray:
    """The depths of the nearest surface in the box: a box around a robot or a person also holds the
    wall far behind it (between a robot's mast and the top of its box, between a person's legs), which
    would drag a plain median back. Seed on the nearest 30 %, keep what lies within a few spreads of it."""
    k = min(len(vals), max(min_valid, int(0.3 * len(vals))))
    near = np.partition(vals, k - 1)[:k] if k < len(vals) else vals
    seed = float(np.median(near))
    window = max(0.25, 6.0 * MAD_TO_STD * float(np.median(np.abs(near - seed))))
    cluster = vals[np.abs(vals - seed) <= window]
    if len(cluster) < min_valid:
        return vals
    # second pass, symmetric about the cluster's own median, so the seed's pull to the near side goes
    centre = float(np.median(cluster))
    spread = MAD_TO_STD * float(np.median(np.abs(cluster - centre)))
    final = vals[np.abs(vals - centre) <= max(0.2, 4.0 * spread)]
    return final if len(final) >= min_valid else cluster


def _require_pinhole(info: CameraInfo) -> None:
    if info.model != "pinhole":
        raise ValueError(f"camera {info.name!r} is {info.model!r}: eq. 3-4 need a pinhole camera with depth")


def pixel_to_camera(u: float, v: float, d: float, info: CameraInfo) -> np.ndarray:
    """Eq. 3-4: pixel ``(u, v)`` at z-depth ``d`` to the camera frame (x forward, y left, z up)."""
    _require_pinhole(info)
    xp, yp = u - info.cx, v - info.cy
    return np.array([d, -xp * d / info.fx, -yp * d / info.fy], dtype=np.float64)


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def camera_to_body(p_cam: np.ndarray, info: CameraInfo) -> np.ndarray:
    """Eq. 5 inner part: ``R_bc p + r_camera,b`` with ``R_bc`` the mount yaw (identity for a forward camera)."""
    return _rz(info.yaw_rad) @ np.asarray(p_cam, dtype=np.float64).reshape(3) + np.asarray(info.mount_m, float)


def body_to_world_point(p_body: np.ndarray, pose) -> np.ndarray:
    """Eq. 5 outer part: ``R_Ib p + r_m,I`` for a planar robot pose ``[x, y, theta]``."""
    x, y, th = (float(v) for v in pose)
    return _rz(th) @ np.asarray(p_body, dtype=np.float64).reshape(3) + np.array([x, y, 0.0])


def box_centre(box: Box) -> tuple[float, float]:
    """Centre pixel of a box in the pixel-centres-at-integers convention."""
    x, y, w, h = (float(v) for v in box)
    return x + (w - 1.0) / 2.0, y + (h - 1.0) / 2.0


def _offset(p_cam: np.ndarray, r: float) -> tuple[np.ndarray, np.ndarray]:
    """Push ``p_cam`` away from the camera by ``r`` horizontally, along the ray's bearing; value and Jacobian.

    The target is an upright body of radius ``r``: the depth sees its near surface, the truth is its axis,
    which lies ``r`` further in the horizontal plane (the camera is level, so horizontal is the x-y plane).
    """
    if r == 0.0:
        return p_cam.copy(), np.eye(3)
    ph = p_cam[:2]
    rho = float(np.hypot(ph[0], ph[1]))
    if rho < 1e-12:
        return p_cam.copy(), np.eye(3)
    n = ph / rho
    out = p_cam.copy()
    out[:2] = ph * (1.0 + r / rho)
    jac = np.eye(3)
    jac[:2, :2] += (r / rho) * (np.eye(2) - np.outer(n, n))
    return out, jac


def projection_jacobian(u: float, v: float, d: float, info: CameraInfo, pose, surface_offset_m: float = 0.0
                        ) -> tuple[np.ndarray, np.ndarray]:
    """World point (3,) of pixel ``(u, v)`` at depth ``d`` and its Jacobian (3, 6) over ``[u, v, d, x, y, theta]``."""
    p_cam = pixel_to_camera(u, v, d, info)
    j_cam = np.array([
        [0.0, 0.0, 1.0],
        [-d / info.fx, 0.0, -(u - info.cx) / info.fx],
        [0.0, -d / info.fy, -(v - info.cy) / info.fy],
    ])  # columns: u, v, d
    p_off, j_off = _offset(p_cam, float(surface_offset_m))
    p_body = camera_to_body(p_off, info)
    x, y, th = (float(q) for q in pose)
    r_wb = _rz(th)
    p_world = r_wb @ p_body + np.array([x, y, 0.0])
    jac = np.zeros((3, 6))
    jac[:, :3] = r_wb @ _rz(info.yaw_rad) @ j_off @ j_cam
    jac[0, 3] = 1.0
    jac[1, 4] = 1.0
    jac[0, 5] = -(p_world[1] - y)
    jac[1, 5] = p_world[0] - x
    return p_world, jac


@dataclass(frozen=True)
class WorldEstimate:
    xy: np.ndarray  # (2,) world frame, metres
    cov: np.ndarray  # (2, 2)
    z_m: float  # height of the measured point above the floor
    range_m: float  # horizontal distance from the robot centre (body origin) to the point
    bearing_rad: float  # direction of the point in the body frame (0 ahead, positive to the left)


def project_box(box: Box, depth_sample: DepthSample, info: CameraInfo, robot_pose, robot_cov: np.ndarray | None = None,
                pixel_sigma_px: float = 2.0, surface_offset_m: float = 0.0) -> WorldEstimate:
    """Box centre and its depth through eq. 3-5 to the world, with a first-order covariance.

    Input uncertainty: the box centre (``pixel_sigma_px`` in u and v: detector and tracker jitter),
    the depth (``depth_sample.std_m``: the stereo spread, which grows with z^2) and, if given, the
    robot pose covariance (3x3 over x, y, theta) from the localiser; all taken as independent.
    """
    u, v = box_centre(box)
    p_world, jac = projection_jacobian(u, v, depth_sample.depth_m, info, robot_pose, surface_offset_m)
    sp2 = float(pixel_sigma_px) ** 2
    j_m = jac[:2, :3]
    cov = j_m @ np.diag([sp2, sp2, float(depth_sample.std_m) ** 2]) @ j_m.T
    if robot_cov is not None:
        j_p = jac[:2, 3:]
        cov = cov + j_p @ np.asarray(robot_cov, dtype=np.float64).reshape(3, 3) @ j_p.T
    cov = 0.5 * (cov + cov.T)
    x, y, th = (float(q) for q in robot_pose)
    dx, dy = p_world[0] - x, p_world[1] - y
    c, s = math.cos(th), math.sin(th)
    bx, by = c * dx + s * dy, -s * dx + c * dy
    return WorldEstimate(p_world[:2].copy(), cov, float(p_world[2]), float(math.hypot(bx, by)),
                         float(math.atan2(by, bx)))
