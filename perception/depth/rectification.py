"""Rectification of a calibrated stereo pair, computed once per calibration and applied to every frame.

Two cases, both through ``cv2.stereoRectify`` (``alpha=-1``: the focal length is not rescaled):

- A pair that comes rectified (R = I, T along x, no distortion, one fy and cy: Middlebury's, a simulator's) is
  rectified with ``flags=0``: each camera keeps its own principal point, so the pair maps onto itself, its
  disparities stay those of its ground truth, and the principal points' offset (Middlebury's ``doffs``) is
  carried by ``Q`` (``Q[3, 3] = (cx_left - cx_right) / Tx``): depth must go through ``Q``, not ``f B / d``.
- Any other pair (a ZED, a rig after ``calibrate stereo``) with OpenCV's ``CALIB_ZERO_DISPARITY``: both
  rectified principal points on one column, so every point ahead has ``d = f B / Z >= 0`` and a matcher
  searching from disparity 0 sees to infinity. With ``flags=0`` a converging pair's far points would need
  negative disparities (the rectified principal points land wherever each image's centre does).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.calibration.stereo_formats import StereoCalibration


@dataclass(frozen=True)
class Rectification:
    size: tuple[int, int]  # (width, height)
    R1: np.ndarray
    R2: np.ndarray
    P1: np.ndarray  # 3x4 rectified left projection (its 3x3 part: the rectified camera matrix)
    P2: np.ndarray  # 3x4 rectified right projection, P2[0, 3] = f Tx
    Q: np.ndarray  # 4x4 disparity-to-depth (cv2.reprojectImageTo3D)
    maps_left: tuple[np.ndarray, np.ndarray]  # cv2.remap maps (fixed point, CV_16SC2)
    maps_right: tuple[np.ndarray, np.ndarray]

    @classmethod
    def from_calibration(cls, cal: StereoCalibration, zero_disparity: bool | None = None) -> Rectification:
        """Maps and Q for ``cal``; ``zero_disparity`` None chooses as the module says (False for a pair that
        comes rectified)."""
        size = cal.image_size
        if zero_disparity is None:
            zero_disparity = not comes_rectified(cal)
        flags = cv2.CALIB_ZERO_DISPARITY if zero_disparity else 0
        r1, r2, p1, p2, q, _, _ = cv2.stereoRectify(cal.K_left, cal.dist_left, cal.K_right, cal.dist_right, size,
                                                    cal.R, cal.T.reshape(3, 1), flags=flags, alpha=-1)
        maps_l = cv2.initUndistortRectifyMap(cal.K_left, cal.dist_left, r1, p1, size, cv2.CV_16SC2)
        maps_r = cv2.initUndistortRectifyMap(cal.K_right, cal.dist_right, r2, p2, size, cv2.CV_16SC2)
        return cls(size, r1, r2, p1, p2, q, maps_l, maps_r)

    @property
    def f_px(self) -> float:
        return float(self.P1[0, 0])

    @property
    def baseline_m(self) -> float:
        return float(abs(self.P2[0, 3] / self.P2[0, 0]))

    @property
    def doffs_px(self) -> float:
        """Rectified principal points' offset, ``cx_right - cx_left``: ``Z = f B / (d + doffs)``."""
        return float(self.P2[0, 2] - self.P1[0, 2])

    def rectify(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Both images remapped into the rectified pair (same size and channels as given)."""
        return (cv2.remap(left, *self.maps_left, cv2.INTER_LINEAR),
                cv2.remap(right, *self.maps_right, cv2.INTER_LINEAR))


def comes_rectified(cal: StereoCalibration, tol: float = 1e-9) -> bool:
    """True when rectifying ``cal`` changes nothing but may keep two principal points (Middlebury's ``doffs``)."""
    t = cal.T / max(float(np.linalg.norm(cal.T)), 1e-300)
    return bool(np.max(np.abs(cal.R - np.eye(3))) <= tol and abs(t[1]) <= tol and abs(t[2]) <= tol and t[0] < 0
                and not cal.dist_left.any() and not cal.dist_right.any()
                and abs(cal.K_left[1, 1] - cal.K_right[1, 1]) <= tol * cal.K_left[1, 1]
                and abs(cal.K_left[1, 2] - cal.K_right[1, 2]) <= tol * cal.K_left[1, 1]
                and abs(cal.K_left[0, 0] - cal.K_right[0, 0]) <= tol * cal.K_left[0, 0]
                and cal.K_left[0, 1] == 0.0 and cal.K_right[0, 1] == 0.0)
