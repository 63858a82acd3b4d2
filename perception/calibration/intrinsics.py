"""Intrinsic calibration of a thermal pinhole camera from heated-checkerboard corners (Haider sec. 4.1, 4.3).

``cv2.calibrateCamera`` (Zhang's method: closed-form start, Levenberg-Marquardt on the
reprojection error, eq. 4.12) with the thesis's lens model: focal lengths, principal point, no
skew, and Brown's k1, k2, p1, p2 (k3 fixed at 0; the thesis estimates "only two coefficients,
K1 and K2"). Reported: the mean reprojection error (mean pixel distance between detected and
reprojected corners, the thesis's MRE), the RMS that OpenCV returns, per-view errors, and the
standard deviations by leave-two-out as in the thesis's Tables 4.1 and 4.2 ("for twenty images
total 10 estimates are computed, every time ignoring two different images": disjoint pairs).

The spread of leave-two-out estimates understates the uncertainty of the estimate from all
views (each leaves out only 2 of N); the grouped-jackknife standard error
``sqrt((g - 1) / g * sum (theta_i - mean)^2)`` over the g pairs corrects for that and is reported
beside it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from perception.calibration import CalibrationError
from perception.calibration.board import Board

PARAM_NAMES = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2")
MIN_VIEWS = 5
MIN_NORMAL_SPREAD_DEG = 5.0  # board normals must differ by at least this much between some two views
CALIB_FLAGS = cv2.CALIB_FIX_K3
CRITERIA = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)


@dataclass
class IntrinsicsResult:
    K: np.ndarray  # (3, 3)
    dist: np.ndarray  # (4,) k1, k2, p1, p2
    image_size: tuple[int, int]  # width, height
    reprojection_px: float  # mean distance over all corners
    rms_px: float
    per_view_px: list[float]
    rvecs: list[np.ndarray]
    tvecs: list[np.ndarray]
    names: list[str]
    std: dict[str, float] = field(default_factory=dict)  # leave-two-out spread (the thesis's sigma)
    stderr: dict[str, float] = field(default_factory=dict)  # grouped jackknife standard error

    def params(self) -> dict[str, float]:
        return param_dict(self.K, self.dist)


def param_dict(K: np.ndarray, dist: np.ndarray) -> dict[str, float]:
    d = np.ravel(dist)
    return dict(zip(PARAM_NAMES, (float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]),
                                  float(d[0]), float(d[1]), float(d[2]), float(d[3])), strict=True))


def reprojection_errors(object_points: np.ndarray, image_points: list[np.ndarray], K: np.ndarray, dist: np.ndarray,
                        rvecs: list[np.ndarray], tvecs: list[np.ndarray]) -> list[np.ndarray]:
    """Per view, the pixel distance of every corner from its reprojection."""
    out = []
    for pts, r, t in zip(image_points, rvecs, tvecs, strict=True):
        proj, _ = cv2.projectPoints(object_points, r, t, K, dist)
        out.append(np.linalg.norm(proj.reshape(-1, 2) - pts.reshape(-1, 2), axis=1))
    return out


def check_view_count(found: int, total: int, needed: int, missing: list[str], what: str) -> None:
    if found >= needed:
        return
    where = f"; no board found in: {', '.join(missing)}" if missing else ""
    raise CalibrationError(f"{what}: found the board in {found} of {total} views; at least {needed} are needed{where}")


def normal_spread_deg(rvecs: list[np.ndarray]) -> float:
    """Largest angle between the board normals of any two views."""
    normals = np.array([cv2.Rodrigues(np.asarray(r, dtype=np.float64))[0][:, 2] for r in rvecs])
    cos = np.clip(normals @ normals.T, -1.0, 1.0)
    return float(np.degrees(np.arccos(cos.min())))


def check_pose_spread(rvecs: list[np.ndarray], what: str) -> None:
    spread = normal_spread_deg(rvecs)
    if spread < MIN_NORMAL_SPREAD_DEG:
        raise CalibrationError(
            f"{what}: degenerate poses: the board normals of all {len(rvecs)} views lie within {spread:.1f} degrees "
            f"of each other (parallel boards do not fix the focal length); tilt the board by 10-40 degrees in "
            f"different directions")


def _calibrate(obj: np.ndarray, pts: list[np.ndarray], size: tuple[int, int], K0: np.ndarray | None = None,
               d0: np.ndarray | None = None):
    flags = CALIB_FLAGS | (cv2.CALIB_USE_INTRINSIC_GUESS if K0 is not None else 0)
    K = None if K0 is None else K0.copy()
    d = None if d0 is None else np.concatenate([np.ravel(d0)[:4], [0.0]])
    try:
        rms, K, d, rv, tv = cv2.calibrateCamera([obj.astype(np.float32)] * len(pts),
                                                [p.reshape(-1, 1, 2).astype(np.float32) for p in pts],
                                                size, K, d, flags=flags, criteria=CRITERIA)
    except cv2.error as exc:
        raise CalibrationError(f"cv2.calibrateCamera failed: {exc.err}") from exc
    return float(rms), K, np.ravel(d)[:4].copy(), list(rv), list(tv)


def leave_two_out(obj: np.ndarray, pts: list[np.ndarray], size: tuple[int, int], K: np.ndarray, dist: np.ndarray
                  ) -> tuple[dict[str, float], dict[str, float]]:
    """Thesis-style spread and grouped-jackknife standard error over disjoint pairs of left-out views."""
    n = len(pts)
    groups = [(i, i + 1) for i in range(0, n - 1, 2)]
    if len(groups) < 2 or n - 2 < MIN_VIEWS - 1:
        return {}, {}
    est = []
    for a, b in groups:
        keep = [p for k, p in enumerate(pts) if k not in (a, b)]
        _, Ki, di, _, _ = _calibrate(obj, keep, size, K, dist)
        est.append(list(param_dict(Ki, di).values()))
    e = np.array(est)
    g = len(groups)
    std = e.std(axis=0, ddof=1)
    se = np.sqrt((g - 1) / g * ((e - e.mean(axis=0)) ** 2).sum(axis=0))
    return dict(zip(PARAM_NAMES, map(float, std), strict=True)), dict(zip(PARAM_NAMES, map(float, se), strict=True))


def calibrate_intrinsics(image_points: list[np.ndarray], board: Board, image_size: tuple[int, int],
                         names: list[str], spread: bool = True, what: str = "intrinsics") -> IntrinsicsResult:
    """Calibrate from the corners of the views where the board was found (``names`` label them)."""
    check_view_count(len(image_points), len(image_points), MIN_VIEWS, [], what)
    obj = board.object_points()
    rms, K, dist, rv, tv = _calibrate(obj, image_points, image_size)
    check_pose_spread(rv, what)
    errs = reprojection_errors(obj, image_points, K, dist, rv, tv)
    std, se = leave_two_out(obj, image_points, image_size, K, dist) if spread else ({}, {})
    return IntrinsicsResult(K, dist, image_size, float(np.concatenate(errs).mean()), rms,
                            [float(e.mean()) for e in errs], rv, tv, list(names), std, se)
