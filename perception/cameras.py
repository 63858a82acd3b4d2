"""Camera models shared by the simulator and perception: pinhole and omnidirectional (Mei unified model).

Points are in the camera's optical frame (OpenCV convention: x right, y down, z forward; for the
omnidirectional camera z is the mirror axis). ``mount_rotation`` gives the rotation from that frame
to the robot body frame (x forward, y left, z up; Luo et al. Fig. 1), so the same model places
the camera on the robot for projection (Luo eq. 3-5) and for rendering.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.frames import CameraInfo


@dataclass(frozen=True)
class PinholeCamera:
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float

    @staticmethod
    def from_hfov(width: int, height: int, hfov_deg: float) -> PinholeCamera:
        """Square pixels, principal point at the image centre (pixel centres at integers)."""
        fx = (width / 2.0) / np.tan(np.radians(hfov_deg) / 2.0)
        return PinholeCamera(width, height, fx, fx, (width - 1) / 2.0, (height - 1) / 2.0)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Optical-frame points (N, 3) to pixels (N, 2); ``valid`` is False behind the camera."""
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        z = p[:, 2]
        valid = z > 1e-9
        zs = np.where(valid, z, 1.0)
        uv = np.stack([self.fx * p[:, 0] / zs + self.cx, self.fy * p[:, 1] / zs + self.cy], axis=1)
        return uv, valid

    def lift(self, uv: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) to unit rays (N, 3) in the optical frame."""
        uv = np.atleast_2d(np.asarray(uv, dtype=np.float64))
        rays = np.stack([(uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy, np.ones(len(uv))], axis=1)
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def info(self, name: str, mount_m, yaw_rad: float, modality: str, has_depth: bool = False) -> CameraInfo:
        return CameraInfo(name, "pinhole", self.width, self.height, self.fx, self.fy, self.cx, self.cy,
                          mount_m=tuple(float(v) for v in mount_m), yaw_rad=float(yaw_rad),
                          modality=modality, has_depth=has_depth)


@dataclass(frozen=True)
class OmniCamera:
    """Central catadioptric camera, Mei's unified model without distortion (``cv2.omnidir`` compatible).

    The optical axis points down the mirror axis, so the ring image shows the floor near its
    centre and the horizon on a circle; rays beyond 90 degrees from the axis are handled, which
    ``cv2.omnidir.undistortPoints`` cannot express.
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    xi: float

    @staticmethod
    def ring(width: int, height: int, xi: float, elevation_deg: tuple[float, float], margin_px: float = 5.0
             ) -> OmniCamera:
        """Choose the focal length so the outer elevation limit lands ``margin_px`` inside the image edge."""
        e_hi = np.radians(elevation_deg[1])
        rho = np.cos(e_hi) / (xi - np.sin(e_hi))
        f = (min(width, height) / 2.0 - margin_px) / rho
        return OmniCamera(width, height, f, f, (width - 1) / 2.0, (height - 1) / 2.0, xi)

    def project(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = np.atleast_2d(np.asarray(points, dtype=np.float64))
        n = np.linalg.norm(p, axis=1, keepdims=True)
        s = p / np.where(n > 0, n, 1.0)
        den = s[:, 2] + self.xi
        valid = (den > 1e-9) & (n[:, 0] > 0)
        den = np.where(valid, den, 1.0)
        uv = np.stack([self.fx * s[:, 0] / den + self.cx, self.fy * s[:, 1] / den + self.cy], axis=1)
        return uv, valid

    def lift(self, uv: np.ndarray) -> np.ndarray:
        """Mei lift: pixels to unit rays on the viewing sphere."""
        uv = np.atleast_2d(np.asarray(uv, dtype=np.float64))
        mx = (uv[:, 0] - self.cx) / self.fx
        my = (uv[:, 1] - self.cy) / self.fy
        r2 = mx * mx + my * my
        eta = (self.xi + np.sqrt(1.0 + (1.0 - self.xi**2) * r2)) / (r2 + 1.0)
        rays = np.stack([eta * mx, eta * my, eta - self.xi], axis=1)
        return rays / np.linalg.norm(rays, axis=1, keepdims=True)

    def radius_of_elevation(self, elevation_rad: np.ndarray | float) -> np.ndarray:
        """Image radius (pixels) of a ray at this elevation above the horizon (the axis points down)."""
        e = np.asarray(elevation_rad, dtype=np.float64)
        return self.fx * np.cos(e) / (self.xi - np.sin(e))

    def info(self, name: str, mount_m, yaw_rad: float, modality: str = "thermal") -> CameraInfo:
        return CameraInfo(name, "omni", self.width, self.height, self.fx, self.fy, self.cx, self.cy, xi=self.xi,
                          mount_m=tuple(float(v) for v in mount_m), yaw_rad=float(yaw_rad), modality=modality)


def camera_from_info(info: CameraInfo) -> PinholeCamera | OmniCamera:
    if info.model == "omni":
        return OmniCamera(info.width, info.height, info.fx, info.fy, info.cx, info.cy, info.xi)
    return PinholeCamera(info.width, info.height, info.fx, info.fy, info.cx, info.cy)


def mount_rotation(model: str, yaw_rad: float) -> np.ndarray:
    """Rotation from the optical frame to the body frame for a level camera turned by ``yaw_rad``."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    forward = np.array([c, s, 0.0])
    right = np.array([s, -c, 0.0])
    down = np.array([0.0, 0.0, -1.0])
    if model == "omni":  # x along yaw, y to the right, z down the mirror axis
        return np.stack([forward, right, down], axis=1)
    return np.stack([right, down, forward], axis=1)


def body_to_world(pose: tuple[float, float, float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation of a planar robot pose [x, y, theta] (body frame to world)."""
    x, y, th = (float(v) for v in pose)
    c, s = np.cos(th), np.sin(th)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), np.array([x, y, 0.0])


def world_to_optical(points_w: np.ndarray, pose, info: CameraInfo) -> np.ndarray:
    """World points (N, 3) into a camera's optical frame, for a camera mounted on a robot at ``pose``."""
    r_wb, t_wb = body_to_world(pose)
    r_bo = mount_rotation(info.model, info.yaw_rad)
    cam_w = r_wb @ np.asarray(info.mount_m, dtype=np.float64) + t_wb
    r_wo = r_wb @ r_bo
    return (np.atleast_2d(points_w) - cam_w) @ r_wo


def project_world(points_w: np.ndarray, pose, info: CameraInfo) -> tuple[np.ndarray, np.ndarray]:
    """World points to pixels of the camera described by ``info`` on a robot at ``pose``."""
    return camera_from_info(info).project(world_to_optical(points_w, pose, info))
