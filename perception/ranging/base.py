"""The ranging plugin protocol and what a measurement is.

A ranging source gets the tick's frame bundle, the target's box in the tracking camera and the robot's
pose, and returns what it could measure: a world position with a covariance (a depth image, a thermal
stereo pair), a bearing ray (a camera that measures no range, e.g. the omnidirectional one: the fleet
triangulates it with another robot's ray), or both.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from perception.frames import Box, CameraInfo, FrameBundle
from perception.projection import DepthSample, WorldEstimate
from perception.triangulation import Ray


class RangingError(ValueError):
    """A ranging source that cannot work with the cameras it was given (named in the message)."""


@dataclass(frozen=True)
class RangeMeasurement:
    world: WorldEstimate | None  # position and covariance in the world frame, when the source measures range
    depth: DepthSample | None  # the range behind ``world`` (for obstacle mapping and the trace)
    ray: Ray | None  # world ray from the camera through the target's centre
    n_features: int = 0  # features behind the measurement (stereo inliers), for the reliability weights


class RangingSource(Protocol):
    def measure(self, frame: FrameBundle, box: Box, camera: CameraInfo, robot_pose: np.ndarray,
                robot_cov: np.ndarray | None, surface_offset_m: float) -> RangeMeasurement: ...
