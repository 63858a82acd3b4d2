"""Scan-to-map matching: refine the localiser's pose so that a scan's returns fall on the map's walls.

A likelihood field ``F = exp(-d^2 / (2 sigma^2))`` (``d``: distance to the nearest occupied cell, from
``cv2.distanceTransform``) is interpolated bilinearly at the returns, and Gauss-Newton (a few steps on a
three times wider field first, then on the fine one) minimises
``sum (1 - F)^2 / s^2 + (xi - xi0)^T P^-1 (xi - xi0)`` over the pose ``xi = (x, y, theta)``, with the
localiser's pose ``xi0`` and covariance ``P`` as the prior (Hector-SLAM-like matching, with the filter
as the motion prior). The correction is used for mapping only; it is refused (the prior kept) when
too few returns land near walls afterwards, or when it moves the pose beyond the prior's 99 % ellipse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from perception.mapping.grid import OccupancyGrid


@dataclass(frozen=True)
class ScanMatchConfig:
    sigma_m: float = 0.08  # width of the likelihood field
    coarse_factor: float = 3.0  # a first, wider field pulls in poses that start further off
    residual_std: float = 0.5  # of 1 - F per return
    coarse_iterations: int = 4
    iterations: int = 8
    beam_step: int = 2  # use every n-th return
    min_occupied_cells: int = 150  # the map must hold this much wall before matching starts
    min_inlier_share: float = 0.5  # returns within 2 sigma of a wall after matching
    gate_chi2: float = 11.34  # 3 dof, 99 %
    min_prior_std_m: float = 0.01  # floor on the prior (a filter that claims millimetres would freeze the pose)
    min_prior_std_rad: float = 0.004
    field_every: int = 4  # recompute the likelihood field every n scans (the map changes slowly)


@dataclass(frozen=True)
class MatchResult:
    pose: np.ndarray  # refined (or prior) pose
    accepted: bool
    inlier_share: float
    correction: np.ndarray  # pose - prior (theta wrapped)
    reason: str = ""


class ScanMatcher:
    def __init__(self, config: ScanMatchConfig | None = None) -> None:
        self.config = config or ScanMatchConfig()
        self._fields: list[tuple[np.ndarray, np.ndarray, np.ndarray]] | None = None
        self._calls = 0
        self.accepted = 0
        self.rejected = 0

    def _update_field(self, grid: OccupancyGrid) -> bool:
        occ = grid.log_odds > grid.l_occ_thresh
        if int(np.count_nonzero(occ)) < self.config.min_occupied_cells:
            return False
        if self._fields is None or self._calls % max(1, self.config.field_every) == 0:
            d = cv2.distanceTransform((~occ).astype(np.uint8), cv2.DIST_L2, 5) * np.float32(grid.resolution)
            d2 = d * d
            self._fields = []
            for sigma in (self.config.coarse_factor * self.config.sigma_m, self.config.sigma_m):  # coarse, fine
                f = np.exp(-d2 / np.float32(2.0 * sigma ** 2)).astype(np.float32)
                gy, gx = np.gradient(f)  # per cell
                self._fields.append((f, gx.astype(np.float32), gy.astype(np.float32)))
        return True

    def _sample(self, grid: OccupancyGrid, xy: np.ndarray, level: int = 1
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Field value and its gradient (per metre) at world points, bilinear; zero outside the grid."""
        cf = grid.to_cell_f(xy) - 0.5  # cell centres at integers
        rows, cols = grid.shape
        c0 = np.floor(cf[:, 0]).astype(np.int64)
        r0 = np.floor(cf[:, 1]).astype(np.int64)
        ok = (c0 >= 0) & (c0 < cols - 1) & (r0 >= 0) & (r0 < rows - 1)
        fx, fy = cf[:, 0] - c0, cf[:, 1] - r0
        c0, r0 = np.where(ok, c0, 0), np.where(ok, r0, 0)

        def bil(a: np.ndarray) -> np.ndarray:
            v = (a[r0, c0] * (1 - fx) * (1 - fy) + a[r0, c0 + 1] * fx * (1 - fy)
                 + a[r0 + 1, c0] * (1 - fx) * fy + a[r0 + 1, c0 + 1] * fx * fy)
            return np.where(ok, v, 0.0)

        f, gx, gy = self._fields[level]
        inv = 1.0 / grid.resolution
        return bil(f), bil(gx) * inv, bil(gy) * inv

    def match(self, grid: OccupancyGrid, points_sensor: np.ndarray, mount_xy_yaw: tuple[float, float, float],
              prior_pose, prior_cov: np.ndarray) -> MatchResult:
        """Refine ``prior_pose`` (robot body, world) for a scan whose returns are ``points_sensor`` (N, 2) in the
        sensor frame of a sensor mounted at ``mount_xy_yaw`` on the body."""
        cfg = self.config
        prior = np.asarray(prior_pose, dtype=np.float64).reshape(3)
        self._calls += 1
        if not self._update_field(grid) or len(points_sensor) < 20:
            return MatchResult(prior, False, 0.0, np.zeros(3), "map too empty")
        mx, my, myaw = mount_xy_yaw
        cm, sm = math.cos(myaw), math.sin(myaw)
        p = np.asarray(points_sensor, dtype=np.float64)[:: max(1, cfg.beam_step)]
        pb = np.stack([mx + cm * p[:, 0] - sm * p[:, 1], my + sm * p[:, 0] + cm * p[:, 1]], axis=1)  # body frame
        cov = np.asarray(prior_cov, dtype=np.float64).reshape(3, 3).copy()
        cov[0, 0] = max(cov[0, 0], cfg.min_prior_std_m ** 2)
        cov[1, 1] = max(cov[1, 1], cfg.min_prior_std_m ** 2)
        cov[2, 2] = max(cov[2, 2], cfg.min_prior_std_rad ** 2)
        info = np.linalg.inv(cov)
        w = 1.0 / cfg.residual_std ** 2
        xi = prior.copy()
        for it in range(cfg.coarse_iterations + cfg.iterations):
            level = 0 if it < cfg.coarse_iterations else 1
            c, s = math.cos(xi[2]), math.sin(xi[2])
            world = np.stack([xi[0] + c * pb[:, 0] - s * pb[:, 1], xi[1] + s * pb[:, 0] + c * pb[:, 1]], axis=1)
            f, gx, gy = self._sample(grid, world, level)
            e = 1.0 - f
            dth_x = -s * pb[:, 0] - c * pb[:, 1]
            dth_y = c * pb[:, 0] - s * pb[:, 1]
            j = -np.stack([gx, gy, gx * dth_x + gy * dth_y], axis=1)
            delta = xi - prior
            delta[2] = math.remainder(delta[2], 2 * math.pi)
            h = w * (j.T @ j) + info
            g = w * (j.T @ e) + info @ delta
            try:
                step = -np.linalg.solve(h, g)
            except np.linalg.LinAlgError:
                break
            xi = xi + step
            if level == 1 and abs(step[0]) + abs(step[1]) < 1e-4 and abs(step[2]) < 1e-4:
                break
        c, s = math.cos(xi[2]), math.sin(xi[2])
        world = np.stack([xi[0] + c * pb[:, 0] - s * pb[:, 1], xi[1] + s * pb[:, 0] + c * pb[:, 1]], axis=1)
        f, _, _ = self._sample(grid, world)
        inliers = float(np.mean(f > math.exp(-2.0)))
        corr = xi - prior
        corr[2] = math.remainder(corr[2], 2 * math.pi)
        d2 = float(corr @ info @ corr)
        if inliers < cfg.min_inlier_share:
            self.rejected += 1
            return MatchResult(prior, False, inliers, np.zeros(3), f"only {inliers:.0%} of returns on walls")
        if d2 > cfg.gate_chi2:
            self.rejected += 1
            return MatchResult(prior, False, inliers, np.zeros(3), f"correction outside the prior (d2 {d2:.1f})")
        self.accepted += 1
        xi[2] = math.remainder(xi[2], 2 * math.pi)
        return MatchResult(xi, True, inliers, corr)
