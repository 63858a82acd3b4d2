"""Stereo calibration of the thermal pair from heated-board views (TMF paper sec. V, Matlab's stereo toolbox there).

Each camera is first calibrated alone (:mod:`perception.calibration.intrinsics`), then
``cv2.stereoCalibrate`` refines both cameras' intrinsics and the pair's extrinsics jointly
(``X_right = R X_left + T``). The mean reprojection error is measured with one board pose per
view shared by both cameras (fitted to both images' corners), as the joint model predicts them.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.optimize import least_squares

from perception.calibration import CalibrationError
from perception.calibration.board import Board
from perception.calibration.intrinsics import CRITERIA, IntrinsicsResult, calibrate_intrinsics, check_pose_spread


@dataclass
class StereoResult:
    left: IntrinsicsResult  # each camera calibrated alone (K, dist replaced below by the joint estimate)
    right: IntrinsicsResult
    K1: np.ndarray
    d1: np.ndarray
    K2: np.ndarray
    d2: np.ndarray
    R: np.ndarray
    T: np.ndarray
    E: np.ndarray
    F: np.ndarray
    rms_px: float
    reprojection_px: float
    per_view_px: list[float]
    names: list[str]

    @property
    def baseline_m(self) -> float:
        return float(np.linalg.norm(self.T))


def _joint_pose_errors(obj: np.ndarray, pl: np.ndarray, pr: np.ndarray, K1, d1, K2, d2, R, T) -> np.ndarray:
    """Corner distances (2N,) for the one board pose that best fits both images."""
    ok, rvec, tvec = cv2.solvePnP(obj, pl.reshape(-1, 1, 2), K1, d1)
    if not ok:
        raise CalibrationError("stereo: could not recover a board pose for reprojection")

    def resid(x: np.ndarray) -> np.ndarray:
        rv, tv = x[:3], x[3:]
        a, _ = cv2.projectPoints(obj, rv, tv, K1, d1)
        Rb = cv2.Rodrigues(rv)[0]
        rv2 = cv2.Rodrigues(R @ Rb)[0]
        b, _ = cv2.projectPoints(obj, rv2, R @ tv + T.ravel(), K2, d2)
        return np.concatenate([(a.reshape(-1, 2) - pl).ravel(), (b.reshape(-1, 2) - pr).ravel()])

    x = least_squares(resid, np.concatenate([rvec.ravel(), tvec.ravel()]), method="lm").x
    r = resid(x).reshape(-1, 2)
    return np.linalg.norm(r, axis=1)


def calibrate_stereo(left_points: list[np.ndarray], right_points: list[np.ndarray], board: Board,
                     image_size: tuple[int, int], names: list[str], spread: bool = False) -> StereoResult:
    """Calibrate the pair from views where both images show the board (corners in the same order)."""
    if len(left_points) != len(right_points):
        raise CalibrationError("stereo: left and right corner lists differ in length")
    left = calibrate_intrinsics(left_points, board, image_size, names, spread=spread, what="stereo (left)")
    right = calibrate_intrinsics(right_points, board, image_size, names, spread=spread, what="stereo (right)")
    obj = board.object_points()
    flags = cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K3
    d1 = np.concatenate([left.dist, [0.0]])
    d2 = np.concatenate([right.dist, [0.0]])
    try:
        rms, K1, d1, K2, d2, R, T, E, F = cv2.stereoCalibrate(
            [obj.astype(np.float32)] * len(left_points),
            [p.reshape(-1, 1, 2).astype(np.float32) for p in left_points],
            [p.reshape(-1, 1, 2).astype(np.float32) for p in right_points],
            left.K.copy(), d1, right.K.copy(), d2, image_size, flags=flags, criteria=CRITERIA)
    except cv2.error as exc:
        raise CalibrationError(f"stereo: cv2.stereoCalibrate failed: {exc.err}") from exc
    check_pose_spread(left.rvecs, "stereo")
    d1, d2 = np.ravel(d1)[:4].copy(), np.ravel(d2)[:4].copy()
    errs = [_joint_pose_errors(obj, pl.reshape(-1, 2), pr.reshape(-1, 2), K1, d1, K2, d2, R, T)
            for pl, pr in zip(left_points, right_points, strict=True)]
    return StereoResult(left, right, K1, d1, K2, d2, R, T.reshape(3), E, F, float(rms),
                        float(np.concatenate(errs).mean()), [float(e.mean()) for e in errs], list(names))
