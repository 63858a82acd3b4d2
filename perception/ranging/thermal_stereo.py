"""Range from a thermal stereo pair (TMF eq. 3): minimum-eigenvalue features matched left to right.

The tracking camera is the pair's left camera; the right camera's image is ``frame.images[right_camera]``,
the baseline comes from the two mounts and the principal points' offset (``doffs = right.cx - left.cx``, 0 in
the simulator) from the two cameras' calibration: Z = f B / (d + doffs). The stereo range then goes through
the same pixel-to-world projection as a depth image's (Luo eq. 3-5), with the stereo spread as the range's
uncertainty.
"""

from __future__ import annotations

import math

import numpy as np

from perception.frames import Box, CameraInfo, FrameBundle
from perception.projection import DepthSample, project_box
from perception.ranging.base import RangeMeasurement, RangingError
from perception.ranging.depth_image import centre_ray
from perception.stereo_thermal import StereoConfig, locate_person

DISPARITY_SIGMA_PX = 0.5  # matched-feature disparity noise, for the range's standard deviation
# The legs' midpoint's disparity noise, for the range's standard deviation: a product default, deliberately
# conservative. It is 0.244 px rounded, what the TMF experiment's calibration (`target-tracker experiment tmf
# --calibrate`, NoiseModel.legs_disparity_px in experiments/tmf/experiment.py) fitted when the simulator's thermal
# cameras took one sample per pixel column (commit f750f2a), which puts every edge on a column boundary. With four
# samples per column, as tmf_two_robots has now, the same calibration gives 0.0528 px; but the standard deviation
# here has no term for the edges' own spread (the experiment's covariance adds it), and a real camera's edges are not
# the simulator's. Below 3.6 m (f = 686 px, B = 0.2 m) the 5 mm floor in measure() would cover 0.0528 px anyway.
LEGS_DISPARITY_SIGMA_PX = 0.25


class ThermalStereoRanging:
    def __init__(self, right_camera: str = "ir_right", pixel_sigma_px: float = 2.0,
                 cameras: dict[str, CameraInfo] | None = None, stereo_centre: str = "features") -> None:
        self.right_camera = right_camera
        self.pixel_sigma_px = float(pixel_sigma_px)
        self.cameras = cameras or {}
        self.config = StereoConfig(centre=stereo_centre)  # "legs": the legs' midpoint (perception.stereo_legs)

    def _right_info(self) -> CameraInfo:
        right = self.cameras.get(self.right_camera)
        if right is None:
            raise RangingError(f"thermal_stereo: no calibration for the right camera {self.right_camera!r} "
                               f"(cameras: {', '.join(sorted(self.cameras)) or 'none'})")
        return right

    def _baseline(self, left: CameraInfo) -> float:
        return float(np.linalg.norm(np.subtract(left.mount_m, self._right_info().mount_m)))

    def _doffs(self, left: CameraInfo) -> float:
        """The rectified pair's principal-point offset, ``cx_right - cx_left`` (pixels)."""
        return float(self._right_info().cx - left.cx)

    def measure(self, frame: FrameBundle, box: Box, camera: CameraInfo, robot_pose: np.ndarray,
                robot_cov: np.ndarray | None, surface_offset_m: float) -> RangeMeasurement:
        ray = centre_ray(box, camera, robot_pose)
        left, right = frame.images.get(camera.name), frame.images.get(self.right_camera)
        if left is None or right is None:
            return RangeMeasurement(None, None, ray)
        b = self._baseline(camera)
        res = locate_person(_grey(left), _grey(right), box, camera, b, self.config, self._doffs(camera))
        if not res.valid:
            return RangeMeasurement(None, None, ray)
        z = float(res.depth_m)
        n = max(res.n_inliers, 1)
        if res.centre_method == "legs":  # the legs' edges' disparity noise alone (LEGS_DISPARITY_SIGMA_PX)
            std = z * z / (camera.fx * b) * LEGS_DISPARITY_SIGMA_PX
        else:  # disparity noise through eq. 3 (sigma_z = z^2 sigma_d / (f B)) and the features' own spread
            std = math.hypot(z * z / (camera.fx * b) * DISPARITY_SIGMA_PX,
                             (res.depth_spread_m or 0.0) / math.sqrt(n))
        sample = DepthSample(depth_m=z, std_m=max(std, 0.005), n_valid=res.n_inliers, valid_fraction=1.0)
        # no surface offset: the matched features lie on the warm silhouette's edges, whose depth is the body
        # centre's (measured on tmf_two_robots: +0.12 m bias with the offset, under 0.03 m without)
        world = project_box(box, sample, camera, robot_pose, robot_cov, pixel_sigma_px=self.pixel_sigma_px,
                            surface_offset_m=0.0)
        return RangeMeasurement(world, sample, ray, res.n_inliers)


def _grey(image: np.ndarray) -> np.ndarray:
    import cv2

    return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
