"""Dense depth from a calibrated stereo pair: rectify, semi-global matching, optional WLS, depth through ``Q``.

Per frame: ``cv2.remap`` with maps made once from the calibration (:mod:`perception.depth.rectification`),
``cv2.StereoSGBM`` on the grey rectified pair, optionally ``cv2.ximgproc``'s WLS filter (a right-to-left
matcher's disparities for its left-right check, the left image as its edge guide), then
``cv2.reprojectImageTo3D`` with the rectified ``Q``. Going through ``Q`` is what handles two principal
points that differ (Middlebury's ``doffs``): ``Z = f B / (d + doffs)``, where ``f B / d`` is 67-73 % off on
Middlebury's Motorcycle (tests/test_stereo_depth.py).

Depth is NaN where the matcher found no match (SGBM's ``minDisparity - 1`` marker, the left band no right pixel
can match, speckles) and where ``d + doffs <= 0`` (behind or at infinity).
"""

from __future__ import annotations

import math
import time
from numbers import Integral, Real

import cv2
import numpy as np

from perception.calibration.stereo_formats import StereoCalibration
from perception.depth.base import DepthError, DepthMap
from perception.depth.rectification import Rectification
from perception.images import checked_image

MODES: dict[str, int] = {
    "3way": cv2.STEREO_SGBM_MODE_SGBM_3WAY,  # 3 directions: the fastest; as accurate as 5 on Motorcycle
    "sgbm": cv2.STEREO_SGBM_MODE_SGBM,  # 5 directions
    "hh": cv2.STEREO_SGBM_MODE_HH,  # 8 directions, full-image cost volume: slow, memory hungry
    "hh4": cv2.STEREO_SGBM_MODE_HH4,
}


class StereoSgbmDepth:
    """The ``stereo_sgbm`` depth plugin. Defaults (3-way, 64 disparities, block 5, P1 = 8 b^2, P2 = 32 b^2)
    are OpenCV's usual grey-image settings; on Motorcycle they put 80 % of the pixels within 1 px of the truth.
    ``num_disparities`` must cover the nearest point: ``f B / Z_min - doffs - min_disparity``."""

    inputs = "stereo"  # what a rig camera must give it: a left and a right image

    def __init__(self, calibration: StereoCalibration, num_disparities: int = 64, block_size: int = 5,
                 min_disparity: int = 0, mode: str = "3way", uniqueness_ratio: int = 10,
                 speckle_window_size: int = 100, speckle_range: int = 2, disp12_max_diff: int = 1,
                 wls: bool = False, wls_lambda: float = 8000.0, wls_sigma_color: float = 1.5,
                 points: bool = False) -> None:
        if not isinstance(calibration, StereoCalibration):
            raise DepthError(f"stereo_sgbm: calibration must be a StereoCalibration, got {type(calibration).__name__}")

        def need(ok: bool, msg: str) -> None:
            if not ok:
                raise DepthError(f"stereo_sgbm: {msg}")

        def is_int(v: object) -> bool:
            return isinstance(v, Integral) and not isinstance(v, bool)

        for name, v in (("num_disparities", num_disparities), ("block_size", block_size),
                        ("min_disparity", min_disparity), ("uniqueness_ratio", uniqueness_ratio),
                        ("speckle_window_size", speckle_window_size), ("speckle_range", speckle_range),
                        ("disp12_max_diff", disp12_max_diff)):
            need(is_int(v), f"{name} must be an int, got {v!r}")
        need(num_disparities > 0 and num_disparities % 16 == 0,
             f"num_disparities must be a positive multiple of 16, got {num_disparities}")
        need(num_disparities + min_disparity < calibration.width,
             f"num_disparities + min_disparity ({num_disparities + min_disparity}) must be below the image width "
             f"({calibration.width})")
        need(1 <= block_size <= 51 and block_size % 2 == 1, f"block_size must be odd, 1 to 51, got {block_size}")
        need(mode in MODES, f"mode must be one of {', '.join(MODES)}, got {mode!r}")
        need(0 <= uniqueness_ratio <= 100, f"uniqueness_ratio must be 0 to 100, got {uniqueness_ratio}")
        need(speckle_window_size >= 0 and speckle_range >= 0, "speckle_window_size and speckle_range must be >= 0")
        need(isinstance(wls, bool) and isinstance(points, bool), "wls and points must be True or False")
        for name, v in (("wls_lambda", wls_lambda), ("wls_sigma_color", wls_sigma_color)):
            need(isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(v) and v > 0,
                 f"{name} must be a positive finite number, got {v!r}")
        self.calibration = calibration
        self.rectification = Rectification.from_calibration(calibration)  # once: maps and Q
        self.min_disparity = int(min_disparity)
        self.points = points
        b2 = block_size * block_size
        self._left = cv2.StereoSGBM_create(minDisparity=min_disparity, numDisparities=num_disparities,
                                           blockSize=block_size, P1=8 * b2, P2=32 * b2, disp12MaxDiff=disp12_max_diff,
                                           uniquenessRatio=uniqueness_ratio, speckleWindowSize=speckle_window_size,
                                           speckleRange=speckle_range, mode=MODES[mode])
        self._right = self._wls = None
        if wls:
            self._right = cv2.ximgproc.createRightMatcher(self._left)
            self._wls = cv2.ximgproc.createDisparityWLSFilter(self._left)
            self._wls.setLambda(float(wls_lambda))
            self._wls.setSigmaColor(float(wls_sigma_color))

    def _grey(self, image: object, who: str) -> np.ndarray:
        img = checked_image(image, f"stereo_sgbm: {who}", DepthError)
        w, h = self.calibration.image_size
        if img.shape[:2] != (h, w):
            raise DepthError(f"stereo_sgbm: {who} image is {img.shape[1]}x{img.shape[0]} but the calibration "
                             f"({self.calibration.source or 'given'}) is for {w}x{h}")
        return img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)

    def disparity(self, left_rect: np.ndarray, right_rect: np.ndarray) -> np.ndarray:
        """SGBM (and WLS) disparity of a rectified grey pair, float32 pixels, NaN where no match."""
        raw = self._left.compute(left_rect, right_rect)
        if self._wls is not None:
            raw_right = self._right.compute(right_rect, left_rect)
            raw = self._wls.filter(raw, left_rect, disparity_map_right=raw_right)
        disp = raw.astype(np.float32) * np.float32(1.0 / 16.0)
        disp[raw < 16 * self.min_disparity] = np.nan  # SGBM's (minDisparity - 1) * 16 "no match"
        return disp

    def compute(self, left: np.ndarray, right: np.ndarray) -> DepthMap:
        """Depth of one frame: grey or BGR uint8 images of the calibration's size, as the cameras give them."""
        t0 = time.perf_counter()
        gl, gr = self._grey(left, "left"), self._grey(right, "right")
        rl, rr = self.rectification.rectify(gl, gr)
        disp = self.disparity(rl, rr)
        xyz = cv2.reprojectImageTo3D(disp, self.rectification.Q, handleMissingValues=False)
        z = np.ascontiguousarray(xyz[:, :, 2])
        with np.errstate(invalid="ignore"):
            bad = ~np.isfinite(z) | (z <= 0)  # NaN disparities, and d + doffs <= 0 (Q's W <= 0)
        z[bad] = np.nan
        disp[bad] = np.nan
        pts = None
        if self.points:
            xyz[bad] = np.nan
            pts = xyz
        return DepthMap(z, disp, pts, 1000.0 * (time.perf_counter() - t0))
