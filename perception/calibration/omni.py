"""Calibration of the omnidirectional thermal camera (Mei's unified model) from heated-board views.

``cv2.omnidir.calibrate`` (the TMF paper used Mei's omnidirectional calibration toolbox, the same
model): K (skew fixed at 0), xi, and distortion k1, k2, p1, p2. Its initialisation drops views
it cannot start from; those are reported. cv2.omnidir wants contiguous float64 arrays of shape
(1, N, 3) and (1, N, 2) and xi as a (1, 1) array (see API-NOTES).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.calibration import CalibrationError
from perception.calibration.board import Board
from perception.calibration.intrinsics import check_pose_spread, check_view_count

MIN_VIEWS = 6
CRITERIA = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 300, 1e-10)
NO_DISTORTION = (cv2.omnidir.CALIB_FIX_K1 | cv2.omnidir.CALIB_FIX_K2 | cv2.omnidir.CALIB_FIX_P1
                 | cv2.omnidir.CALIB_FIX_P2)


@dataclass
class OmniResult:
    K: np.ndarray
    xi: float
    dist: np.ndarray  # (4,)
    image_size: tuple[int, int]
    rms_px: float
    reprojection_px: float
    per_view_px: list[float]
    names: list[str]  # the views the calibration used
    dropped: list[str]  # views cv2.omnidir's initialisation could not use
    rvecs: list[np.ndarray]
    tvecs: list[np.ndarray]


def omni_project(object_points: np.ndarray, rvec: np.ndarray, tvec: np.ndarray, K: np.ndarray, xi: float,
                 dist: np.ndarray) -> np.ndarray:
    obj = np.ascontiguousarray(object_points, dtype=np.float64).reshape(1, -1, 3)
    uv, _ = cv2.omnidir.projectPoints(obj, np.asarray(rvec, np.float64).reshape(3, 1),
                                      np.asarray(tvec, np.float64).reshape(3, 1), K, float(xi),
                                      np.asarray(dist, np.float64).reshape(1, 4))
    return uv.reshape(-1, 2)


def calibrate_omni(image_points: list[np.ndarray], board: Board, image_size: tuple[int, int], names: list[str],
                   distortion: bool = False) -> OmniResult:
    """``distortion=False`` (the default) fits K and xi only: the model the project's OmniCamera and the
    simulator use. With distortion the Mei model's k1, k2, p1, p2 are fitted too; xi, the focal length and k1
    are then strongly correlated (on 25 simulated views xi came out 1.06 against 0.95, with the same
    reprojection error), so compare such fits by their projections, not their parameters."""
    check_view_count(len(image_points), len(image_points), MIN_VIEWS, [], "omni")
    obj = board.object_points()
    objs = [np.ascontiguousarray(obj.reshape(1, -1, 3), dtype=np.float64) for _ in image_points]
    imgs = [np.ascontiguousarray(np.asarray(p, np.float64).reshape(1, -1, 2)) for p in image_points]
    try:
        rms, K, xi, D, rvecs, tvecs, idx = cv2.omnidir.calibrate(
            objs, imgs, image_size, None, None, None,
            cv2.omnidir.CALIB_FIX_SKEW | (0 if distortion else NO_DISTORTION), CRITERIA)
    except cv2.error as exc:
        raise CalibrationError(f"omni: cv2.omnidir.calibrate failed: {exc.err}") from exc
    used = [int(i) for i in np.ravel(idx)] if idx is not None else []
    dropped = [n for k, n in enumerate(names) if k not in used]
    check_view_count(len(used), len(image_points), MIN_VIEWS, [], "omni (views cv2.omnidir could initialise from)")
    rvecs, tvecs = list(rvecs), list(tvecs)
    check_pose_spread(rvecs, "omni")
    xi_f = float(np.ravel(xi)[0])
    dist = np.ravel(D)[:4].astype(np.float64)
    errs = [np.linalg.norm(omni_project(obj, r, t, K, xi_f, dist) - np.asarray(image_points[k]).reshape(-1, 2), axis=1)
            for k, r, t in zip(used, rvecs, tvecs, strict=True)]
    return OmniResult(K, xi_f, dist, image_size, float(rms), float(np.concatenate(errs).mean()),
                      [float(e.mean()) for e in errs], [names[k] for k in used], dropped, rvecs, tvecs)
