"""No range, only a bearing: the world ray through the target's centre (the omnidirectional thermal camera).

The fleet triangulates it with another robot's ray (TMF eq. 4-5); a robot alone with a bearing has no
position estimate of its own.
"""

from __future__ import annotations

import numpy as np

from perception.frames import Box, CameraInfo, FrameBundle
from perception.ranging.base import RangeMeasurement
from perception.ranging.depth_image import centre_ray


class BearingOnly:
    def __init__(self, pixel_sigma_px: float = 2.0) -> None:
        self.pixel_sigma_px = float(pixel_sigma_px)

    def measure(self, frame: FrameBundle, box: Box, camera: CameraInfo, robot_pose: np.ndarray,
                robot_cov: np.ndarray | None, surface_offset_m: float) -> RangeMeasurement:
        return RangeMeasurement(None, None, centre_ray(box, camera, robot_pose))
