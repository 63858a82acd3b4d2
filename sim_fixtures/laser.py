"""A simulated 2-D laser range finder (Hokuyo UTM-30LX-like by default; see ``LaserSpec``).

The scan plane is level, so every beam is a horizontal ray at the mount height: the camera renderer's
column intersection (:class:`sim_fixtures.render.GridRenderer`) does the ray cast on a one-row grid,
against the same walls, boxes, cylinders, people and robots the cameras see (a primitive is hit where
its height span contains the scan plane). Ranges get Gaussian noise, are rounded to whole
millimetres (the sensor's resolution, and lossless in a 16-bit recording) and are NaN where the
return falls outside ``[min_range_m, max_range_m]``.

Timing: the simulator ticks slower than the 40 Hz sweep rate, so each tick delivers the *latest*
sweep, taken at the tick's time (the sweeps in between are not simulated). When the simulator
ticks faster than the sweep rate a sweep is delivered only on ticks in which a new sweep period
``[k / rate, (k + 1) / rate)`` has begun. Motion during the 25 ms sweep is not simulated.
"""

from __future__ import annotations

import math

import numpy as np

from perception.frames import LaserInfo, LaserScan, depth_from_mm_u16, depth_to_mm_u16
from sim_fixtures.render import GridRenderer, Light, Prim, RayGrid
from sim_fixtures.scenario import LaserSpec

_EPS = 1e-9


class ScanGrid(RayGrid):
    """One row of level rays (elevation 0) at the beam azimuths: the renderer's grid for a scan plane."""

    def __init__(self, az_body: np.ndarray) -> None:
        self.W, self.H = len(az_body), 1
        self.az_body = np.asarray(az_body, dtype=np.float64)
        self.tan_e = np.zeros((1, 1), np.float32)

    def row_span(self, c0, c1, tan_lo, tan_hi):
        n = c1 - c0
        hit = np.broadcast_to((np.asarray(tan_lo) <= 0.0) & (np.asarray(tan_hi) >= 0.0), (n,))
        return np.zeros(n, np.int64), hit.astype(np.int64)


def laser_info(spec: LaserSpec, name: str = "laser") -> LaserInfo:
    n = int(math.floor(spec.fov_deg / spec.resolution_deg + 1e-6)) + (0 if spec.fov_deg >= 360.0 else 1)
    inc = math.radians(spec.resolution_deg)
    return LaserInfo(name=name, n_beams=n, angle_min=-0.5 * inc * (n - 1), angle_increment=inc,
                     range_min=float(spec.min_range_m), range_max=float(spec.max_range_m), rate_hz=float(spec.rate_hz),
                     range_noise_m=float(spec.range_noise_m), mount_m=tuple(float(v) for v in spec.mount_m),
                     yaw_rad=math.radians(spec.yaw_deg))


class SimLaser:
    """One laser on a robot: ``scan(prims, body_pose, t)`` returns a LaserScan, or None between sweeps."""

    def __init__(self, spec: LaserSpec, room: tuple[float, float], ceiling_z: float, rng: np.random.Generator,
                 name: str = "laser") -> None:
        self.spec, self.rng = spec, rng
        self.info = laser_info(spec, name)
        grid = ScanGrid(self.info.yaw_rad + self.info.angles)
        self.renderer = GridRenderer(grid, float(spec.mount_m[2]), room, ceiling_z, Light(0.0, math.pi / 4))
        self._last_period: int | None = None

    def due(self, t: float) -> bool:
        """True once per sweep period (and at the first call)."""
        period = math.floor(t * self.spec.rate_hz + _EPS)
        if self._last_period is not None and period == self._last_period:
            return False
        self._last_period = period
        return True

    def true_ranges(self, prims: list[Prim], body_pose) -> tuple[np.ndarray, np.ndarray]:
        """Noise-free range (float64 metres, inf for no surface) and object id of every beam."""
        x, y, th = (float(v) for v in body_pose)
        c, s = math.cos(th), math.sin(th)
        mx, my, _ = self.info.mount_m
        with np.errstate(invalid="ignore"):  # beams parallel to a box side: inf * 0 in columns that miss it
            buf = self.renderer.render(prims, x + c * mx - s * my, y + s * mx + c * my, th)
        return buf.R[0].astype(np.float64), buf.OBJ[0].copy()

    def scan(self, prims: list[Prim], body_pose, t: float) -> LaserScan | None:
        if not self.due(t):
            return None
        r, _ = self.true_ranges(prims, body_pose)
        noisy = r + self.spec.range_noise_m * self.rng.standard_normal(r.shape)
        out = np.where((noisy >= self.info.range_min) & (noisy <= self.info.range_max), noisy, np.nan)
        ranges = depth_from_mm_u16(depth_to_mm_u16(out.astype(np.float32)))
        return LaserScan(t=float(t), info=self.info, ranges=ranges)
