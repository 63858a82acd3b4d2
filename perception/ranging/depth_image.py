"""Range from the tracking camera's own depth image (a ZED-like RGB-D stereo camera): Luo eq. 3-5."""

from __future__ import annotations

import numpy as np

from perception.frames import Box, CameraInfo, FrameBundle
from perception.projection import box_centre, box_depth, project_box
from perception.ranging.base import RangeMeasurement
from perception.triangulation import pixel_ray


class DepthImageRanging:
    def __init__(self, pixel_sigma_px: float = 2.0) -> None:
        self.pixel_sigma_px = float(pixel_sigma_px)

    def measure(self, frame: FrameBundle, box: Box, camera: CameraInfo, robot_pose: np.ndarray,
                robot_cov: np.ndarray | None, surface_offset_m: float) -> RangeMeasurement:
        ray = centre_ray(box, camera, robot_pose)
        sample = box_depth(frame.depth, box) if frame.depth is not None else None
        if sample is None:
            return RangeMeasurement(None, None, ray)
        world = project_box(box, sample, camera, robot_pose, robot_cov, pixel_sigma_px=self.pixel_sigma_px,
                            surface_offset_m=surface_offset_m)
        return RangeMeasurement(world, sample, ray, sample.n_valid)


def centre_ray(box: Box, camera: CameraInfo, robot_pose: np.ndarray):
    """The world ray through the box centre (pixel centres at integers, as ``project_box`` takes it, so the ray and
    the world estimate share their line of sight); None where the pixel does not lift (outside a mirror's image)."""
    try:
        return pixel_ray(*box_centre(box), camera, robot_pose)
    except ValueError:
        return None
