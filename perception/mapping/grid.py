"""Occupancy grid with log-odds updates along every laser beam (Elfes and Moravec; Thrun et al. ch. 9).

Each cell holds ``L = log(p / (1 - p))``. One scan lowers every cell a beam passes through by
``log(p_miss / (1 - p_miss))`` and raises the cell of each return by ``log(p_hit / (1 - p_hit))``; a
cell is updated at most once per scan for each (a cell both crossed and hit counts as hit), and ``L``
is clamped to ``[logit(p_min), logit(p_max)]`` so that a cell seen a thousand times can still change.
Beams without a return (beyond the range, no echo) clear the cells along them, up to
``max_free_range_m``, and mark nothing.

The beams are drawn with OpenCV (``cv2.polylines``: 8-connected Bresenham lines from the sensor's cell
to each end cell, one call for the whole scan) into a scratch mask over the scan's bounding window; the
mask then updates ``L`` with two array operations. Cells are indexed ``[row, col]`` with row 0 at
``origin_m[1]`` (y up); the ROS ``map_server`` image flips that (see :mod:`perception.mapping.io`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

UNKNOWN, FREE, OCCUPIED = -1, 0, 1


def logit(p: float) -> float:
    return math.log(p / (1.0 - p))


@dataclass(frozen=True)
class GridConfig:
    """Geometry and sensor model of a grid; ``origin_m`` is the world position of the outer corner of cell (0, 0)."""

    resolution_m: float = 0.05
    size_m: tuple[float, float] = (20.0, 20.0)
    origin_m: tuple[float, float] = (-10.0, -10.0)
    p_hit: float = 0.7  # inverse sensor model: a return makes its cell this likely occupied
    p_miss: float = 0.4  # a beam through a cell makes it this likely occupied
    p_min: float = 0.12  # clamps (saturation)
    p_max: float = 0.97
    occupied_thresh: float = 0.65  # classification, as ROS map_server reads the image
    free_thresh: float = 0.196
    max_free_range_m: float = 12.0  # beams without a return clear free space this far (and no further)
    # a beam with a return clears free space only up to this short of it: beams grazing a surface would
    # otherwise clear the surface's own cells (they cross them just before they hit next to them)
    hit_free_margin_m: float = 0.05

    def __post_init__(self) -> None:
        problems = []
        if not self.resolution_m > 0:
            problems.append(f"resolution_m must be > 0 (got {self.resolution_m})")
        if len(self.size_m) != 2 or not all(s > 0 for s in self.size_m):
            problems.append(f"size_m must be two lengths > 0 (got {self.size_m})")
        if len(self.origin_m) != 2:
            problems.append(f"origin_m must be [x, y] (got {self.origin_m})")
        if not 0.0 < self.p_min < self.p_miss < 0.5 < self.p_hit < self.p_max < 1.0:
            problems.append("probabilities must satisfy 0 < p_min < p_miss < 0.5 < p_hit < p_max < 1 (got "
                            f"p_min {self.p_min}, p_miss {self.p_miss}, p_hit {self.p_hit}, p_max {self.p_max})")
        if not 0.0 <= self.hit_free_margin_m < 1.0:
            problems.append(f"hit_free_margin_m must be in [0, 1) m (got {self.hit_free_margin_m})")
        if not 0.0 < self.free_thresh < 0.5 < self.occupied_thresh < 1.0:
            problems.append(f"thresholds must satisfy 0 < free_thresh < 0.5 < occupied_thresh < 1 (got "
                            f"{self.free_thresh}, {self.occupied_thresh})")
        if not self.max_free_range_m > 0:
            problems.append(f"max_free_range_m must be > 0 (got {self.max_free_range_m})")
        if problems:
            raise ValueError("GridConfig: " + "; ".join(problems))
        cells = (self.size_m[0] / self.resolution_m) * (self.size_m[1] / self.resolution_m)
        if cells > 64e6:
            raise ValueError(f"GridConfig: {cells:.3g} cells is too many (at most 64 million); coarsen resolution_m")

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        return (int(math.ceil(self.size_m[1] / self.resolution_m - 1e-9)),
                int(math.ceil(self.size_m[0] / self.resolution_m - 1e-9)))

    @staticmethod
    def covering(x0: float, y0: float, x1: float, y1: float, resolution_m: float = 0.05, margin_m: float = 1.0,
                 **kw) -> GridConfig:
        """A grid over the rectangle [x0, x1] x [y0, y1] plus a margin on every side."""
        return GridConfig(resolution_m=resolution_m, size_m=(x1 - x0 + 2 * margin_m, y1 - y0 + 2 * margin_m),
                          origin_m=(x0 - margin_m, y0 - margin_m), **kw)


class OccupancyGrid:
    def __init__(self, config: GridConfig | None = None) -> None:
        self.config = cfg = config or GridConfig()
        self.log_odds = np.zeros(cfg.shape, np.float32)
        self.l_hit, self.l_miss = np.float32(logit(cfg.p_hit)), np.float32(logit(cfg.p_miss))
        self.l_min, self.l_max = np.float32(logit(cfg.p_min)), np.float32(logit(cfg.p_max))
        self.l_occ_thresh, self.l_free_thresh = logit(cfg.occupied_thresh), logit(cfg.free_thresh)
        self.scans = 0

    # -- geometry ----------------------------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        return self.log_odds.shape  # type: ignore[return-value]

    @property
    def resolution(self) -> float:
        return self.config.resolution_m

    def to_cell_f(self, xy) -> np.ndarray:
        """World (..., 2) to continuous cell coordinates (col, row); cell (c, r) spans [c, c + 1) x [r, r + 1)."""
        p = np.asarray(xy, dtype=np.float64)
        return (p - np.asarray(self.config.origin_m)) / self.config.resolution_m

    def to_cell(self, xy) -> np.ndarray:
        """World (..., 2) to integer (col, row)."""
        return np.floor(self.to_cell_f(xy)).astype(np.int64)

    def cell_centre(self, cr) -> np.ndarray:
        """Integer (col, row) (..., 2) to the world position of the cell centre."""
        return (np.asarray(cr, dtype=np.float64) + 0.5) * self.config.resolution_m + np.asarray(self.config.origin_m)

    def inside(self, cr) -> np.ndarray:
        cr = np.asarray(cr)
        rows, cols = self.shape
        return (cr[..., 0] >= 0) & (cr[..., 0] < cols) & (cr[..., 1] >= 0) & (cr[..., 1] < rows)

    # -- update ------------------------------------------------------------------------------------------------
    def update_scan(self, origin_xy, end_xy, hit) -> None:
        """One scan: beams from ``origin_xy`` (2,) to ``end_xy`` (N, 2) world points; ``hit`` (N,) marks returns.

        Beams without a return should already end at their free-space limit (see :func:`beam_ends`).
        """
        end = np.asarray(end_xy, dtype=np.float64).reshape(-1, 2)
        hit = np.asarray(hit, dtype=bool).reshape(-1)
        if len(end) != len(hit):
            raise ValueError(f"update_scan: {len(end)} end points but {len(hit)} hit flags")
        self.scans += 1
        if len(end) == 0:
            return
        o = self.to_cell_f(np.asarray(origin_xy, dtype=np.float64).reshape(2))
        e = self.to_cell_f(end)
        rows, cols = self.shape
        lo = np.floor(np.minimum(e.min(axis=0), o)).astype(np.int64) - 1
        hi = np.floor(np.maximum(e.max(axis=0), o)).astype(np.int64) + 2
        c0, r0 = max(int(lo[0]), 0), max(int(lo[1]), 0)
        c1, r1 = min(int(hi[0]), cols), min(int(hi[1]), rows)
        if c1 <= c0 or r1 <= r0:
            return
        # free segments of beams with a return stop hit_free_margin_m short of it
        d = e - o
        length = np.hypot(d[:, 0], d[:, 1])
        margin = self.config.hit_free_margin_m / self.resolution
        keep = np.where(hit, np.maximum(length - margin, 0.0) / np.maximum(length, 1e-12), 1.0)
        ef = o + d * keep[:, None]
        # Bresenham (cv2, 8-connected) from the cell holding the sensor to the cell holding each beam's end, in
        # window coordinates (cv2 rounds sub-pixel end points of LINE_8 lines to whole pixels anyway)
        off = np.array([c0, r0])
        segs = np.empty((len(ef), 2, 2), np.int32)
        segs[:, 0] = np.floor(o).astype(np.int64) - off
        segs[:, 1] = np.floor(ef).astype(np.int64) - off
        free = np.zeros((r1 - r0, c1 - c0), np.uint8)
        cv2.polylines(free, list(segs), isClosed=False, color=1, thickness=1, lineType=cv2.LINE_8)
        hc = np.floor(e[hit]).astype(np.int64) - np.array([c0, r0])
        ok = (hc[:, 0] >= 0) & (hc[:, 0] < c1 - c0) & (hc[:, 1] >= 0) & (hc[:, 1] < r1 - r0)
        hc = hc[ok]
        occ = np.zeros_like(free)
        occ[hc[:, 1], hc[:, 0]] = 1
        free[occ > 0] = 0
        win = self.log_odds[r0:r1, c0:c1]
        win[free > 0] += self.l_miss
        win[occ > 0] += self.l_hit
        np.clip(win, self.l_min, self.l_max, out=win)

    # -- read-out ----------------------------------------------------------------------------------------------
    def probabilities(self) -> np.ndarray:
        return (1.0 - 1.0 / (1.0 + np.exp(self.log_odds))).astype(np.float32)

    def classes(self) -> np.ndarray:
        """int8 per cell: OCCUPIED (1), FREE (0) or UNKNOWN (-1), by the config's thresholds."""
        out = np.full(self.shape, UNKNOWN, np.int8)
        out[self.log_odds > self.l_occ_thresh] = OCCUPIED
        out[self.log_odds < self.l_free_thresh] = FREE
        return out

    def state(self, xy) -> np.ndarray | int:
        """Class of the cell under each world point (UNKNOWN outside the grid)."""
        cr = self.to_cell(xy)
        ok = self.inside(cr)
        lo = np.zeros(ok.shape, np.float32)
        crc = np.where(ok[..., None], cr, 0)
        lo[ok] = self.log_odds[crc[..., 1], crc[..., 0]][ok]
        out = np.where(lo > self.l_occ_thresh, OCCUPIED, np.where(lo < self.l_free_thresh, FREE, UNKNOWN))
        out = np.where(ok, out, UNKNOWN)
        return int(out) if out.ndim == 0 else out

    def is_free(self, xy, clearance_m: float = 0.0) -> bool:
        """Known free at ``xy`` (a world point), and every cell within ``clearance_m`` is not occupied."""
        if self.state(xy) != FREE:
            return False
        if clearance_m <= 0:
            return True
        return not self._any_occupied_within(np.asarray(xy, dtype=np.float64), clearance_m)

    def is_occupied(self, xy) -> bool:
        return self.state(xy) == OCCUPIED

    def _window(self, xy, radius_m: float) -> tuple[int, int, int, int] | None:
        """Rows ``r0:r1`` and columns ``c0:c1`` of the square of cells within ``radius_m`` of ``xy``, clipped to
        the grid; None when nothing of it lies on the grid."""
        c, r = self.to_cell(xy)
        k = int(math.ceil(radius_m / self.resolution))
        rows, cols = self.shape
        r0, r1, c0, c1 = max(r - k, 0), min(r + k + 1, rows), max(c - k, 0), min(c + k + 1, cols)
        return None if r1 <= r0 or c1 <= c0 else (r0, r1, c0, c1)

    def _any_occupied_within(self, xy: np.ndarray, radius_m: float) -> bool:
        win = self._window(xy, radius_m)
        if win is None:
            return False
        r0, r1, c0, c1 = win
        occ = self.log_odds[r0:r1, c0:c1] > self.l_occ_thresh
        if not occ.any():
            return False
        yy, xx = np.nonzero(occ)
        centres = self.cell_centre(np.stack([xx + c0, yy + r0], axis=1))
        return bool(np.any(np.hypot(*(centres - xy).T) <= radius_m))

    def occupied_within(self, xy, radius_m: float) -> np.ndarray:
        """World centres (N, 2) of the occupied cells within ``radius_m`` of world point ``xy``."""
        xy = np.asarray(xy, dtype=np.float64)
        win = self._window(xy, radius_m)
        if win is None:
            return np.zeros((0, 2))
        r0, r1, c0, c1 = win
        yy, xx = np.nonzero(self.log_odds[r0:r1, c0:c1] > self.l_occ_thresh)
        if len(yy) == 0:
            return np.zeros((0, 2))
        centres = self.cell_centre(np.stack([xx + c0, yy + r0], axis=1))
        return centres[np.hypot(*(centres - xy).T) <= radius_m]

    def occupied_along(self, a, b) -> bool:
        """Whether the straight segment from world point ``a`` to ``b`` crosses an occupied cell (line of sight)."""
        return self.first_occupied_along(a, b) is not None

    def first_occupied_along(self, a, b) -> np.ndarray | None:
        """World centre of the first occupied cell on the segment from ``a`` to ``b``, or None."""
        a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
        n = int(math.ceil(2.0 * np.linalg.norm(b - a) / self.resolution)) + 1
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        cr = self.to_cell(pts)
        ok = self.inside(cr)
        cr = cr[ok]
        occ = self.log_odds[cr[:, 1], cr[:, 0]] > self.l_occ_thresh
        if not occ.any():
            return None
        return self.cell_centre(cr[int(np.argmax(occ))])

    def nearest_free(self, xy, max_radius_m: float = 2.0, clearance_m: float = 0.0) -> np.ndarray | None:
        """The centre of the known-free cell nearest ``xy`` within ``max_radius_m`` whose surroundings within
        ``clearance_m`` hold no occupied cell; None when there is none (e.g. a goal inside a wall)."""
        win = self._window(xy, max_radius_m)
        if win is None:
            return None
        r0, r1, c0, c1 = win
        lo = self.log_odds[r0:r1, c0:c1]
        ok = lo < self.l_free_thresh
        if clearance_m > 0:
            occ = (lo > self.l_occ_thresh).astype(np.uint8)
            kk = 2 * int(math.ceil(clearance_m / self.resolution)) + 1
            near_occ = cv2.dilate(occ, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (kk, kk)))
            ok &= near_occ == 0
        if not ok.any():
            return None
        yy, xx = np.nonzero(ok)
        centres = self.cell_centre(np.stack([xx + c0, yy + r0], axis=1))
        d = np.hypot(*(centres - np.asarray(xy, dtype=np.float64)).T)
        i = int(np.argmin(d))
        return centres[i] if d[i] <= max_radius_m else None


def beam_ends(origin_xy, angles_world: np.ndarray, ranges: np.ndarray, range_max: float, max_free_range_m: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """World end points (N, 2) and hit flags (N,) of a scan's beams: a return ends at its range and is a hit; a
    beam without one (NaN, inf or at/over ``range_max``) ends at ``min(range_max, max_free_range_m)``, no hit."""
    r = np.asarray(ranges, dtype=np.float64)
    hit = np.isfinite(r) & (r < range_max)
    reach = np.where(hit, r, min(range_max, max_free_range_m))
    o = np.asarray(origin_xy, dtype=np.float64).reshape(2)
    ends = o + reach[:, None] * np.stack([np.cos(angles_world), np.sin(angles_world)], axis=1)
    return ends, hit
