"""The temperature layer: thermal pixels projected through the camera-laser extrinsics onto what the laser sees.

For each laser return the surface is taken as vertical (the 2.5-D assumption of a 2-D laser map), so
the return stands for a vertical strip at its position; points of that strip at ``band_m`` heights are
projected into the thermal image (Zhang and Pless's extrinsics: ``p_cam = R p_laser + t``), the grey
levels there are turned into degrees by the camera's radiometric calibration, and the median of the
samples that land in the image is the return's temperature. Per cell the layer keeps the highest
and the latest temperature and when it was seen (Haider's rich map). Occlusion between the camera's
and the laser's viewpoints (a few centimetres apart) is not modelled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from perception.cameras import PinholeCamera, mount_rotation
from perception.frames import CameraInfo, LaserInfo
from perception.mapping.grid import GridConfig


@dataclass(frozen=True)
class Radiometry:
    """Radiometric calibration of an 8-bit thermal camera: grey level ``g`` is ``coldest_c + g (hottest_c -
    coldest_c) / 255`` degC (linear; the simulator's cameras and FLIR's linear-temperature mode)."""

    coldest_c: float
    hottest_c: float

    def __post_init__(self) -> None:
        if not self.hottest_c > self.coldest_c:
            raise ValueError(f"Radiometry: hottest_c ({self.hottest_c}) must exceed coldest_c ({self.coldest_c})")

    @staticmethod
    def from_info(info: CameraInfo) -> Radiometry:
        if info.temp_range_c is None:
            raise ValueError(f"camera {info.name!r} has no radiometric calibration (CameraInfo.temp_range_c is None)")
        return Radiometry(float(info.temp_range_c[0]), float(info.temp_range_c[1]))

    @property
    def c_per_level(self) -> float:
        return (self.hottest_c - self.coldest_c) / 255.0

    def to_celsius(self, grey) -> np.ndarray:
        return (self.coldest_c + np.asarray(grey, dtype=np.float32) * np.float32(self.c_per_level)).astype(np.float32)

    def to_grey(self, temp_c) -> np.ndarray:
        return np.clip((np.asarray(temp_c, dtype=np.float64) - self.coldest_c) / self.c_per_level, 0, 255)

    def remap(self, image: np.ndarray, other: Radiometry) -> np.ndarray:
        """The same scene as a camera with ``other``'s calibration would show it (e.g. for a detector trained on
        another range); temperatures outside ``other``'s range clip."""
        lut = np.rint(other.to_grey(self.to_celsius(np.arange(256)))).astype(np.uint8)
        return cv2.LUT(image, lut)


@dataclass(frozen=True)
class CameraLaserExtrinsics:
    """Laser frame (x along beam angle 0, y left, z up) to the camera's optical frame: ``p_cam = R p_laser + t``."""

    rotation: np.ndarray
    translation: np.ndarray

    @staticmethod
    def from_mounts(camera: CameraInfo, laser: LaserInfo) -> CameraLaserExtrinsics:
        """Nominal extrinsics from the two mounts on the robot body (a calibration replaces these)."""
        c, s = math.cos(laser.yaw_rad), math.sin(laser.yaw_rad)
        r_bl = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        r_bo = mount_rotation(camera.model, camera.yaw_rad)
        t = r_bo.T @ (np.asarray(laser.mount_m, dtype=np.float64) - np.asarray(camera.mount_m, dtype=np.float64))
        return CameraLaserExtrinsics(r_bo.T @ r_bl, t)

    @staticmethod
    def from_camera_to_laser(phi, delta) -> CameraLaserExtrinsics:
        """From the thesis's form ``P_L = Phi P_C + Delta`` (eq. 4.6; what a Zhang-Pless calibration solves for)."""
        phi, delta = np.asarray(phi, dtype=np.float64), np.asarray(delta, dtype=np.float64).reshape(3)
        return CameraLaserExtrinsics(phi.T, -phi.T @ delta)

    def as_dict(self) -> dict[str, list]:
        return {"rotation": np.asarray(self.rotation).tolist(), "translation": np.asarray(self.translation).tolist()}

    @staticmethod
    def from_dict(d: dict) -> CameraLaserExtrinsics:
        r, t = np.asarray(d["rotation"], dtype=np.float64), np.asarray(d["translation"], dtype=np.float64)
        if r.shape != (3, 3) or t.shape != (3,):
            raise ValueError(f"extrinsics: rotation must be 3x3 and translation 3 long (got {r.shape}, {t.shape})")
        return CameraLaserExtrinsics(r, t)


def surface_temperatures(points_laser: np.ndarray, image: np.ndarray, camera: PinholeCamera,
                         extrinsics: CameraLaserExtrinsics, radiometry: Radiometry, laser_height_m: float,
                         band_m: tuple[float, float] = (0.1, 0.9), samples: int = 6, min_depth_m: float = 0.4
                         ) -> np.ndarray:
    """Temperature (degC, float32) of each laser return (N, 2 in the laser frame); NaN where the camera sees none
    of its strip."""
    p = np.asarray(points_laser, dtype=np.float64).reshape(-1, 2)
    n = len(p)
    out = np.full(n, np.nan, np.float32)
    if n == 0:
        return out
    dz = np.linspace(band_m[0], band_m[1], samples) - laser_height_m
    pts = np.empty((n, samples, 3))
    pts[:, :, 0] = p[:, 0:1]
    pts[:, :, 1] = p[:, 1:2]
    pts[:, :, 2] = dz[None, :]
    pc = pts.reshape(-1, 3) @ np.asarray(extrinsics.rotation).T + np.asarray(extrinsics.translation)
    z = pc[:, 2]
    ok = z > min_depth_m
    zs = np.where(ok, z, 1.0)
    u = np.rint(camera.fx * pc[:, 0] / zs + camera.cx)
    v = np.rint(camera.fy * pc[:, 1] / zs + camera.cy)
    h, w = image.shape[:2]
    ok &= (u >= 0) & (u < w) & (v >= 0) & (v < h)
    if not ok.any():
        return out
    temps = np.full(n * samples, np.nan, np.float32)
    temps[ok] = radiometry.to_celsius(image[v[ok].astype(np.intp), u[ok].astype(np.intp)])
    temps = temps.reshape(n, samples)
    seen = ok.reshape(n, samples).any(axis=1)
    out[seen] = np.nanmedian(temps[seen], axis=1)
    return out


@dataclass(frozen=True)
class HotSpot:
    xy: tuple[float, float]  # temperature-weighted centroid of the hot cells
    max_c: float
    cells: int


class TemperatureLayer:
    """Per cell: the highest temperature seen, the latest one and its time (NaN where never seen)."""

    def __init__(self, config: GridConfig) -> None:
        self.config = config
        self.highest = np.full(config.shape, np.nan, np.float32)
        self.latest = np.full(config.shape, np.nan, np.float32)
        self.latest_t = np.full(config.shape, np.nan, np.float64)
        self.count = np.zeros(config.shape, np.int32)

    def _cells(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        cr = np.floor((np.asarray(xy, dtype=np.float64).reshape(-1, 2) - np.asarray(self.config.origin_m))
                      / self.config.resolution_m).astype(np.int64)
        rows, cols = self.config.shape
        ok = (cr[:, 0] >= 0) & (cr[:, 0] < cols) & (cr[:, 1] >= 0) & (cr[:, 1] < rows)
        return cr[:, 1], cr[:, 0], ok

    def update(self, points_world: np.ndarray, temps_c: np.ndarray, t: float) -> int:
        """Record the temperatures of world points; NaN temperatures are skipped. Returns the cells touched."""
        temps = np.asarray(temps_c, dtype=np.float32).reshape(-1)
        r, c, ok = self._cells(points_world)
        ok &= np.isfinite(temps)
        r, c, temps = r[ok], c[ok], temps[ok]
        if len(temps) == 0:
            return 0
        flat = r * self.config.shape[1] + c
        hi = self.highest.reshape(-1)
        np.fmax.at(hi, flat, temps)
        self.latest.reshape(-1)[flat] = temps  # several returns in one cell: one of them, as the scan order has it
        self.latest_t.reshape(-1)[flat] = float(t)
        np.add.at(self.count.reshape(-1), flat, 1)
        return int(len(np.unique(flat)))

    def at(self, xy) -> tuple[float, float]:
        """(highest, latest) at a world point; NaN where never seen."""
        r, c, ok = self._cells(np.asarray(xy, dtype=np.float64).reshape(1, 2))
        if not ok[0]:
            return float("nan"), float("nan")
        return float(self.highest[r[0], c[0]]), float(self.latest[r[0], c[0]])

    def hot_spots(self, threshold_c: float, min_cells: int = 2, join_m: float = 0.3) -> list[HotSpot]:
        """Groups of cells whose highest temperature reaches ``threshold_c`` (cells closer than ``join_m`` join)."""
        hot = np.nan_to_num(self.highest, nan=-np.inf) >= threshold_c
        if not hot.any():
            return []
        k = max(1, int(round(join_m / self.config.resolution_m)))
        joined = cv2.dilate(hot.astype(np.uint8), np.ones((2 * k + 1, 2 * k + 1), np.uint8))
        n, labels = cv2.connectedComponents(joined, connectivity=8)
        out = []
        for i in range(1, n):
            m = hot & (labels == i)
            cells = int(np.count_nonzero(m))
            if cells < min_cells:
                continue
            rr, cc = np.nonzero(m)
            w = self.highest[rr, cc].astype(np.float64)
            res, (ox, oy) = self.config.resolution_m, self.config.origin_m
            x = float(np.average((cc + 0.5) * res + ox, weights=w))
            y = float(np.average((rr + 0.5) * res + oy, weights=w))
            out.append(HotSpot((x, y), float(w.max()), cells))
        return out
