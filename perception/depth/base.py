"""What a dense depth plugin returns: a z-depth map in metres (float32, NaN where it measured nothing).

Depth is per pixel of the *rectified* left image (for a pair that comes rectified, such as Middlebury's, that
is the left image itself), so that ``depth_m[v, u]`` and the rectified camera matrix place a point.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np


class DepthError(ValueError):
    """A depth plugin cannot start (bad config or calibration) or was given images it cannot use."""


@dataclass(frozen=True)
class DepthMap:
    depth_m: np.ndarray  # (H, W) float32 z-depth along the rectified left camera's axis; NaN where invalid
    disparity_px: np.ndarray  # (H, W) float32 rectified disparity x_left - x_right; NaN where invalid (or none: RGB-D)
    points_m: np.ndarray | None  # (H, W, 3) float32 rectified left camera frame (x right, y down, z forward)
    ms: float  # wall time of the call, milliseconds

    @property
    def valid_fraction(self) -> float:
        return float(np.count_nonzero(np.isfinite(self.depth_m))) / max(self.depth_m.size, 1)


class DepthSource(Protocol):
    """``compute(left, right)``: a stereo pair's two images (``inputs = "stereo"``), or an RGB-D camera's colour
    image and its raw depth image (``inputs = "rgbd"``)."""

    inputs: str

    def compute(self, left: np.ndarray, right: np.ndarray) -> DepthMap: ...
