"""An RGB-D camera's own depth image as the depth map of its colour image: scale, validity, registration.

RealSense, Azure Kinect, Orbbec and the recorded datasets (TUM RGB-D) give depth as 16-bit integers, 0 where
the sensor measured nothing, in a unit the camera states (RealSense's default and Kinect's: millimetres;
TUM's PNGs: 1/5000 m). Most SDKs can align depth to the colour image already (RealSense ``align_to``, Azure's
``transformed_depth``, Orbbec's D2C), and then the raw image needs only its scale. When the depth comes in the
depth camera's own image plane, a stereo calibration of the two (colour as ``left``, depth as ``right``)
registers it into the colour image with ``cv2.registerDepth`` (a z-buffered reprojection).
"""

from __future__ import annotations

import math
import time
from numbers import Real

import cv2
import numpy as np

from perception.calibration.stereo_formats import StereoCalibration
from perception.depth.base import DepthError, DepthMap
from perception.images import checked_image


class RgbdDepth:
    """The ``rgbd`` depth plugin: ``compute(colour, raw_depth)``, the second image the camera's own depth."""

    inputs = "rgbd"  # what a rig camera must give it (stereo plugins take "stereo")

    def __init__(self, registration: StereoCalibration | None = None, depth_scale_m: float = 0.001,
                 min_m: float = 0.0, max_m: float = 20.0, dilate: bool = True) -> None:
        def need(ok: bool, msg: str) -> None:
            if not ok:
                raise DepthError(f"rgbd: {msg}")

        for name, v in (("depth_scale_m", depth_scale_m), ("min_m", min_m), ("max_m", max_m)):
            need(isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(v) and v >= 0,
                 f"{name} must be a finite number >= 0, got {v!r}")
        need(depth_scale_m > 0, f"depth_scale_m must be > 0 (metres per depth unit), got {depth_scale_m}")
        need(max_m > min_m, f"max_m ({max_m}) must be above min_m ({min_m})")
        need(isinstance(dilate, bool), f"dilate must be true or false, got {dilate!r}")
        need(registration is None or isinstance(registration, StereoCalibration),
             f"registration must be a StereoCalibration, got {type(registration).__name__}")
        self.registration = registration
        self.scale = float(depth_scale_m)
        self.min_m, self.max_m = float(min_m), float(max_m)
        self.dilate = dilate
        if registration is not None:
            # the file's X_right = R X_left + T is X_depth = R X_colour + T; registerDepth wants depth -> colour
            r, t = registration.R, registration.T.reshape(3, 1)
            rt = np.eye(4)
            rt[:3, :3], rt[:3, 3:] = r.T, -r.T @ t
            self._rt = rt
        self.calibration = registration  # the rig reads the colour intrinsics from it

    def metres(self, raw: np.ndarray) -> np.ndarray:
        """The raw image in metres, float32: 16-bit units scaled, float images taken as metres already."""
        if raw.ndim == 3 and raw.shape[2] == 1:
            raw = raw[:, :, 0]
        if raw.ndim != 2:
            raise DepthError(f"rgbd: a depth image has one channel, this one has shape {raw.shape}")
        if raw.dtype == np.uint16:
            z = raw.astype(np.float32) * np.float32(self.scale)
            z[raw == 0] = np.nan  # the sensor's "nothing measured"
        elif raw.dtype in (np.float32, np.float64):
            z = raw.astype(np.float32)
        else:
            raise DepthError(f"rgbd: a depth image is uint16 (units of depth_scale_m) or float metres, this one is "
                             f"{raw.dtype} (an 8-bit depth image has lost its range: record 16-bit PNG)")
        with np.errstate(invalid="ignore"):
            z[~np.isfinite(z) | (z <= self.min_m) | (z > self.max_m)] = np.nan
        return z

    def register(self, depth_m: np.ndarray, size: tuple[int, int]) -> np.ndarray:
        """Depth from the depth camera's image plane into the colour image's (width, height), NaN where none."""
        cal = self.registration
        assert cal is not None
        src = np.nan_to_num(depth_m, nan=0.0).astype(np.float32)
        out = cv2.registerDepth(cal.K_right.astype(np.float64), cal.K_left.astype(np.float64),
                                cal.dist_left.astype(np.float64), self._rt, src, size, depthDilation=self.dilate)
        out = out.astype(np.float32)
        out[~(out > 0)] = np.nan
        return out

    def compute(self, left: np.ndarray, right: np.ndarray) -> DepthMap:
        """Depth per pixel of ``left`` (the colour image) from ``right`` (the camera's raw depth image)."""
        t0 = time.perf_counter()
        colour = checked_image(left, "rgbd: colour", DepthError)
        if not isinstance(right, np.ndarray) or right.size == 0:
            raise DepthError(f"rgbd: the depth image is not an image ({type(right).__name__})")
        z = self.metres(right)
        h, w = colour.shape[:2]
        if self.registration is not None:
            if (w, h) != self.registration.image_size:  # its size is the colour image's; K_right the depth's
                raise DepthError(f"rgbd: the colour image is {w}x{h} but the calibration "
                                 f"({self.registration.source or 'given'}) is for "
                                 f"{self.registration.width}x{self.registration.height}")
            z = self.register(z, (w, h))
        elif z.shape != (h, w):
            raise DepthError(f"rgbd: the depth image is {z.shape[1]}x{z.shape[0]}, the colour image {w}x{h}: an "
                             "unaligned depth needs calibration = a stereo file (colour left, depth right)")
        return DepthMap(z, np.full_like(z, np.nan), None, 1000.0 * (time.perf_counter() - t0))
