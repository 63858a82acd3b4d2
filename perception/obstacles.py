"""Obstacles from the stereo depth image, as free space by bearing in front of the robot (Luo et al. Sec. 3:
"If there is any obstacle, detected from the depth image, in front of the robot ... the robot avoids the obstacle").

The depth map (z-depth in metres, NaN where stereo failed) is subsampled, back-projected with the camera model
and placed on the robot with its mount (:func:`perception.cameras.mount_rotation`, height from ``mount_m[2]``).
Points near the floor and above the robot's reach are dropped, so are pixels inside ``exclude`` boxes (the
tracked target is not an obstacle), and what remains is binned by bearing from the robot centre (body frame:
x forward, y left, bearings positive to the left). Each sector's range is the ``min_points``-th nearest
point: up to ``min_points - 1`` stray points cannot fake a nearer obstacle, and a thin pole with a few dozen
points among hundreds of wall points is not averaged away as a percentile of the whole sector would be.

Unknown is not free: a sector with fewer than ``min_points`` valid depth samples of any kind (floor
included: in the open the floor is seen in every sector from about 0.6 m out) has no evidence either
way, typically because something right in front of the lens blinds the stereo matcher. Such a sector is
flagged ``unknown`` and reports range 0.0, so any reader of ``ranges_m`` treats it as blocked until seen.

Limits: the camera sees the floor only from about 0.6 m ahead (level camera, 0.40 m high, 74 degree
vertical field of view), so a low object closer than that is invisible; the region outside the
horizontal field of view is not judged at all (turn to look before driving there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from perception.cameras import mount_rotation
from perception.frames import Box, CameraInfo


@dataclass(frozen=True)
class ObstacleConfig:
    """How depth pixels become obstacles. Defaults fit the simulated ZED-Mini-like camera on a Robotino.

    ``floor_margin_m`` 0.06: floor height noise is sigma_z * h_cam / z, about 1.2 cm at 4 m for this
    stereo rig (sigma_z = z^2 * 0.15 px / (f B) = 0.12 m at 4 m), so 6 cm is 5 sigma at the far end;
    cables, thresholds and rugs stay below it. ``max_height_m`` 1.0: the robot itself is 0.46 m tall
    (camera head), so everything up to that blocks; counting up to 1.0 m also keeps table tops, chair
    seats and shelves as obstacles (driving the camera mast into an overhang is the costly mistake,
    refusing to pass under one is cheap), while door lintels (about 2 m) and the ceiling (2.6 m in the
    simulator, in view from 2.9 m out) are dropped with a wide margin against height noise (under
    0.1 m at 4 m). ``sectors`` 24: 3.75 degrees each over the 90 degree field of view, 8 cm at 1.2 m, finer
    than the robot's 0.38 m width at any range it must react at. ``max_range_m`` 4: stereo depth noise
    at 4 m is already 0.12 m and the robot (at most about 0.5 m/s) needs seconds, not metres, of warning.
    ``min_points`` 8 (after the stride): a 10 cm pole 0.5 m tall at 4 m still gives about 17 samples
    with stride 4, while isolated noise, speckle and flying pixels give one or two.
    """

    floor_margin_m: float = 0.06
    max_height_m: float = 1.0
    sectors: int = 24
    max_range_m: float = 4.0
    min_points: int = 8
    stride: int = 4
    robot_radius_m: float = 0.19
    keep_points: bool = True  # store the obstacle points (FreeSpace.points_body) for corridor tests and display

    def __post_init__(self) -> None:
        if self.sectors < 1 or self.stride < 1 or self.min_points < 1:
            raise ValueError(f"sectors, stride and min_points must be >= 1 (got {self.sectors}, {self.stride}, "
                             f"{self.min_points})")
        if not 0.0 <= self.floor_margin_m < self.max_height_m:
            raise ValueError(f"need 0 <= floor_margin_m < max_height_m (got {self.floor_margin_m}, "
                             f"{self.max_height_m})")
        if self.max_range_m <= 0 or self.robot_radius_m < 0:
            raise ValueError("max_range_m must be > 0 and robot_radius_m >= 0")


@dataclass(frozen=True, eq=False)  # arrays inside: compare fields explicitly
class FreeSpace:
    """Nearest obstacle by bearing sector in the body frame, as the avoidance behaviour reads it.

    ``ranges_m[k]`` is the floor-plane distance from the robot centre to the nearest obstacle in sector
    ``k`` (centre ``bearings_rad[k]``, spanning +-``half_width_rad``): ``inf`` when the sector was seen and
    is free to ``max_range_m``, 0.0 when it is ``unknown`` (no depth to judge by: treat as blocked).
    """

    bearings_rad: np.ndarray  # (K,) ascending, right (negative) to left (positive)
    ranges_m: np.ndarray  # (K,)
    half_width_rad: float
    unknown: np.ndarray | None = None  # (K,) bool; None: all known
    points_body: np.ndarray | None = None  # (N, 2) obstacle points (x, y) in the body frame
    robot_radius_m: float = 0.19
    max_range_m: float = 4.0
    min_points: int = 8
    blind_m: float = 0.0  # information: nearer than this (from the robot centre) the camera sees no floor, so low
    # obstacles there are invisible in every sector; tall ones are seen from about 0.15 m in front of the lens

    def __post_init__(self) -> None:
        if self.unknown is None:
            object.__setattr__(self, "unknown", np.zeros(len(self.bearings_rad), bool))

    @property
    def fov_rad(self) -> tuple[float, float]:
        """Bearing span the sectors cover (right edge, left edge)."""
        return (float(self.bearings_rad[0] - self.half_width_rad), float(self.bearings_rad[-1] + self.half_width_rad))

    def nearest(self, bearing_min: float, bearing_max: float) -> float:
        """Nearest obstacle over the sectors overlapping [bearing_min, bearing_max]; inf when free or not in view,
        0.0 when an overlapping sector is unknown."""
        lo, hi = min(bearing_min, bearing_max), max(bearing_min, bearing_max)
        hit = (self.bearings_rad + self.half_width_rad > lo) & (self.bearings_rad - self.half_width_rad < hi)
        return float(self.ranges_m[hit].min()) if hit.any() else math.inf

    def clear_ahead(self, width_m: float, distance_m: float) -> bool:
        """Is the corridor |y| <= width_m / 2, 0 <= x <= distance_m (body frame, from the robot centre) free?

        To check that the robot can advance its centre by D, pass ``distance_m = D + robot radius``.
        """
        return self._corridor_clear(0.0, width_m, distance_m)

    def path_distance(self, curvature: float, half_width_m: float, length_m: float) -> float:
        """How far the robot can drive along the arc of ``curvature`` (see ``path_distance``) before a band of
        ``half_width_m`` either side of it meets an obstacle in view: inf when it is clear for ``length_m``
        (from the robot centre). An unknown sector blocks where the view begins (``blind_m``, or the robot's
        radius) when the straight corridor of that length reaches into it beyond there: nearer, no sector sees
        anything (the obstacle memory covers it), so an edge sector that a near wall leaves short of samples
        does not close the path. A view that is all unknown (no valid depth anywhere: a covered lens, a depth image
        all NaN, zero or infinite) blocks at the robot itself: blocked only where the view begins, that wall would
        move on with the robot, which would creep blind into whatever it cannot see.
        """
        if self.unknown is not None and self.unknown.any():
            if self.unknown.all():
                return self.robot_radius_m
            rel = self.bearings_rad
            seen_from = max(self.robot_radius_m, self.blind_m)
            # checked to just past where the view begins, so that a view that is all unknown blocks any path
            reach = _wedge_reach(rel - self.half_width_rad, rel + self.half_width_rad,
                                 max(length_m, seen_from + 0.05), half_width_m)
            if np.any(self.unknown & (reach > seen_from)):
                return seen_from
        if self.points_body is None:  # sectors only: straight, conservatively
            return math.inf if self._corridor_clear(0.0, 2.0 * half_width_m, length_m) \
                else float(self.nearest(-0.3, 0.3))
        d = path_distance(self.points_body, curvature, half_width_m, self.min_points)
        return d if d <= length_m else math.inf

    def best_heading(self, preferred_rad: float, clearance_m: float) -> float | None:
        """The bearing closest to ``preferred_rad`` along which a corridor of the robot's width is free for
        ``clearance_m`` (from the robot centre); None when there is none in view.

        Candidates are the preferred bearing itself (clipped into the field of view) and the sector centres.
        """
        lo, hi = self.fov_rad
        candidates = np.concatenate([[min(max(preferred_rad, lo), hi)], self.bearings_rad])
        order = np.argsort(np.abs(candidates - preferred_rad), kind="stable")
        width = 2.0 * self.robot_radius_m
        seen_from = max(self.robot_radius_m, self.blind_m)  # as path_distance judges unknown sectors
        for heading in candidates[order]:
            if self._corridor_clear(float(heading), width, max(clearance_m, seen_from + 0.05), seen_from):
                return float(heading)
        return None

    def _corridor_clear(self, heading: float, width_m: float, length_m: float,
                        unknown_from_m: float | None = None) -> bool:
        """Corridor of ``width_m`` from the robot centre along ``heading`` for ``length_m``.

        With the obstacle points: blocked when ``min_points`` of them lie inside. Without them, sector by
        sector and conservatively: blocked when the part of a sector beyond its range reaches into the
        corridor. An unknown sector blocks whenever the corridor passes through it outside the robot's own
        footprint, as an obstacle touching the robot would (its range is 0.0). That is strict: the camera
        sits inside every such corridor, so one unknown sector anywhere in view closes them all; the
        behaviour should turn towards the seen side, which ``nearest`` shows.
        """
        half = 0.5 * width_m
        rel = self.bearings_rad - heading
        reach = _wedge_reach(rel - self.half_width_rad, rel + self.half_width_rad, length_m, half)
        if np.any(self.unknown & (reach > (self.robot_radius_m if unknown_from_m is None else unknown_from_m))):
            return False
        if self.points_body is not None:
            if len(self.points_body) == 0:
                return True
            c, s = math.cos(heading), math.sin(heading)
            px, py = self.points_body[:, 0], self.points_body[:, 1]
            along, across = c * px + s * py, -s * px + c * py
            inside = (along >= 0.0) & (along <= length_m) & (np.abs(across) <= half)
            return int(np.count_nonzero(inside)) < self.min_points
        known = ~self.unknown & np.isfinite(self.ranges_m)
        return not np.any(known & (self.ranges_m <= reach))


def _wedge_reach(a: np.ndarray, b: np.ndarray, length: float, half: float) -> np.ndarray:
    """Farthest distance from the origin inside the rectangle [0, length] x [-half, half] within bearings [a, b]
    (per sector; 0 where the wedge misses the rectangle). The maximum of a convex function over the convex
    polygon wedge-and-rectangle lies on a vertex: a bounding ray's exit point or a rectangle corner."""

    def exit_dist(phi: np.ndarray) -> np.ndarray:
        c, s = np.cos(phi), np.abs(np.sin(phi))
        with np.errstate(divide="ignore"):
            tx = np.where(c > 1e-12, length / np.maximum(c, 1e-12), np.where(c >= -1e-12, np.inf, 0.0))
            ty = np.where(s > 1e-12, half / np.maximum(s, 1e-12), np.inf)
        return np.minimum(tx, ty)

    reach = np.maximum(exit_dist(a), exit_dist(b))
    for cx, cy in ((length, half), (length, -half), (0.0, half), (0.0, -half)):
        phi = math.atan2(cy, cx)
        inside = (a <= phi) & (phi <= b)
        reach = np.where(inside, np.maximum(reach, math.hypot(cx, cy)), reach)
    return reach


@lru_cache(maxsize=16)
def _ray_grid(width: int, height: int, fx: float, fy: float, cx: float, cy: float, stride: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pixel rows and columns of the subsampled grid and their normalised ray slopes (x/z, y/z), float32."""
    s0 = stride // 2  # sample the middle of each stride cell
    cols = np.arange(s0, width, stride)
    rows = np.arange(s0, height, stride)
    a = ((cols - cx) / fx).astype(np.float32)
    b = ((rows - cy) / fy).astype(np.float32)
    return rows, cols, a, b


def blind_distance(info: CameraInfo) -> float:
    """Floor-plane distance from the robot centre at which a level pinhole camera's view first reaches the floor."""
    below = math.atan((info.height - 0.5 - info.cy) / info.fy)  # lower half of the vertical field of view
    forward = info.mount_m[0] * math.cos(info.yaw_rad) + info.mount_m[1] * math.sin(info.yaw_rad)
    return float(forward + info.mount_m[2] / math.tan(below))


def _sector_span(info: CameraInfo) -> tuple[float, float]:
    """Bearings of the image's left and right edges (body frame), right edge first."""
    left = info.yaw_rad + math.atan((info.cx + 0.5) / info.fx)
    right = info.yaw_rad - math.atan((info.width - 0.5 - info.cx) / info.fx)
    return right, left


def free_space_from_depth(depth: np.ndarray, info: CameraInfo, config: ObstacleConfig | None = None,
                          exclude: list[Box] | None = None) -> FreeSpace:
    """Free space by bearing from a z-depth image aligned with the pinhole camera ``info`` (see module doc)."""
    cfg = config or ObstacleConfig()
    if info.model != "pinhole":
        raise ValueError(f"free space needs a pinhole depth camera, got {info.model!r} ({info.name})")
    if depth.shape != (info.height, info.width):
        raise ValueError(f"depth is {depth.shape}, camera {info.name!r} is {info.height}x{info.width}")
    rows, cols, a, b = _ray_grid(info.width, info.height, float(info.fx), float(info.fy), float(info.cx),
                                 float(info.cy), cfg.stride)
    z = depth[rows[0]::cfg.stride, cols[0]::cfg.stride][:len(rows), :len(cols)]
    valid = np.isfinite(z) & (z > 0)
    if exclude:
        for bx, by, bw, bh in exclude:
            r0, r1 = np.searchsorted(rows, [by, by + bh])
            c0, c1 = np.searchsorted(cols, [bx, bx + bw])
            valid[r0:r1, c0:c1] = False
    ri, ci = np.nonzero(valid)
    zv = z[ri, ci].astype(np.float64)
    xo, yo = a[ci] * zv, b[ri] * zv  # optical frame: x right, y down, z forward
    rot = mount_rotation(info.model, info.yaw_rad)
    mx, my, mz = (float(v) for v in info.mount_m)
    px = rot[0, 0] * xo + rot[0, 1] * yo + rot[0, 2] * zv + mx
    py = rot[1, 0] * xo + rot[1, 1] * yo + rot[1, 2] * zv + my
    pz = rot[2, 0] * xo + rot[2, 1] * yo + rot[2, 2] * zv + mz

    k = cfg.sectors
    lo, hi = _sector_span(info)
    width = (hi - lo) / k
    bearing = np.arctan2(py, px)
    sector = np.clip(((bearing - lo) / width).astype(np.int64), 0, k - 1)  # just outside the span: edge sector
    seen = np.bincount(sector, minlength=k)

    rng = np.hypot(px, py)
    obstacle = ((pz >= cfg.floor_margin_m) & (pz <= cfg.max_height_m) & (rng <= cfg.max_range_m)
                & (rng >= cfg.robot_radius_m))  # inside the footprint: the robot itself
    r_ob, s_ob = rng[obstacle], sector[obstacle]
    order = np.lexsort((r_ob, s_ob))
    r_sorted = r_ob[order]
    counts = np.bincount(s_ob, minlength=k)
    starts = np.cumsum(counts) - counts
    ranges = np.full(k, np.inf)
    enough = counts >= cfg.min_points
    ranges[enough] = r_sorted[starts[enough] + cfg.min_points - 1]
    unknown = seen < cfg.min_points
    ranges[unknown] = 0.0
    bearings = lo + (np.arange(k) + 0.5) * width
    points = np.stack([px[obstacle], py[obstacle]], axis=1) if cfg.keep_points else None
    return FreeSpace(bearings_rad=bearings, ranges_m=ranges, half_width_rad=0.5 * width, unknown=unknown,
                     points_body=points, robot_radius_m=cfg.robot_radius_m, max_range_m=cfg.max_range_m,
                     min_points=cfg.min_points, blind_m=blind_distance(info))


class ObstacleMemory:
    """Obstacle points seen in the last few seconds, kept in the world frame on a 5 cm grid.

    The camera sees 90 degrees ahead only; an obstacle the robot is passing (beside it, or in the
    blind zone below the camera's view) is no longer in the depth image but still in the way. The
    avoidance checks its corridor against these remembered cells as well as the current view.

    Only what stays put counts: a cell is remembered once it has been seen over ``persist_s`` (from its first
    sighting to its latest). A wall or a box is seen from metres away, for seconds, before the robot reaches
    it; a body no detector boxed (someone walking up to the robot and away, at 1 m/s, 5 cm in a 15 Hz frame)
    leaves a smear of cells each seen once or twice, and one 0.5 m wide crossing at 1 m/s covers a cell for
    half a second; those would otherwise stand in the blind zone in front of the robot, where nothing can see
    them go, for the whole horizon.
    """

    def __init__(self, horizon_s: float = 8.0, cell_m: float = 0.05, persist_s: float = 0.8) -> None:
        self.horizon_s, self.cell_m, self.persist_s = horizon_s, cell_m, persist_s
        self._cells: dict[tuple[int, int], float] = {}  # last seen
        self._first: dict[tuple[int, int], float] = {}  # first seen

    def add(self, t: float, points_body: np.ndarray | None, pose) -> None:
        if points_body is not None and len(points_body):
            x, y, th = (float(v) for v in pose)
            c, s = math.cos(th), math.sin(th)
            pts = np.asarray(points_body, dtype=np.float64)
            wx = x + c * pts[:, 0] - s * pts[:, 1]
            wy = y + s * pts[:, 0] + c * pts[:, 1]
            cells = np.unique(np.stack([np.floor(wx / self.cell_m), np.floor(wy / self.cell_m)], axis=1)
                              .astype(np.int64), axis=0)
            for key in map(tuple, cells.tolist()):
                self._cells[key] = t
                self._first.setdefault(key, t)
        old = [k for k, tc in self._cells.items() if t - tc > self.horizon_s]
        for k in old:
            del self._cells[k]
            del self._first[k]

    def forget_seen_through(self, free: FreeSpace, pose, margin_m: float = 0.15) -> int:
        """Forget the cells the current view sees through: in a known sector, beyond the camera's blind zone,
        and nearer than that sector's nearest obstacle by ``margin_m``. What moved away goes; what the view
        does not reach (beside the robot, below the camera) stays. Returns how many were forgotten."""
        if not self._cells:
            return 0
        keys = list(self._cells)
        pts = self._body(keys, pose)
        rng = np.hypot(pts[:, 0], pts[:, 1])
        bearing = np.arctan2(pts[:, 1], pts[:, 0])
        lo, hi = free.fov_rad
        width = 2.0 * free.half_width_rad
        inside = (bearing > lo) & (bearing < hi)
        sector = np.clip(((bearing - lo) / width).astype(np.int64), 0, len(free.ranges_m) - 1)
        assert free.unknown is not None
        known = ~free.unknown[sector]
        seen_through = (inside & known & (rng > max(free.blind_m, free.robot_radius_m))
                        & (rng < np.minimum(free.ranges_m[sector], free.max_range_m) - margin_m))
        for i in np.nonzero(seen_through)[0]:
            del self._cells[keys[i]]
            del self._first[keys[i]]
        return int(np.count_nonzero(seen_through))

    def __len__(self) -> int:
        """Cells that count (seen over ``persist_s``)."""
        return len(self._kept())

    def _kept(self) -> list[tuple[int, int]]:
        return [k for k, last in self._cells.items() if last - self._first[k] >= self.persist_s]

    def points_body(self, pose) -> np.ndarray:
        """Centres of the remembered cells that count in the current body frame, (N, 2)."""
        return self._body(self._kept(), pose)

    def _body(self, keys: list[tuple[int, int]], pose) -> np.ndarray:
        if not keys:
            return np.zeros((0, 2))
        return world_to_body_xy((np.array(keys, dtype=np.float64) + 0.5) * self.cell_m, pose)


def world_to_body_xy(world_xy: np.ndarray, pose) -> np.ndarray:
    """World points (N, 2) in the body frame of a robot at planar ``pose`` [x, y, theta], (N, 2)."""
    world_xy = np.asarray(world_xy, dtype=np.float64).reshape(-1, 2)
    x, y, th = (float(v) for v in pose)
    c, s = math.cos(th), math.sin(th)
    dx, dy = world_xy[:, 0] - x, world_xy[:, 1] - y
    return np.stack([c * dx + s * dy, -s * dx + c * dy], axis=1)


def corridor_distance(points_body: np.ndarray, width_m: float, min_points: int = 2) -> float:
    """Distance ahead (from the robot centre) to the ``min_points``-th nearest point inside the corridor
    |y| <= width / 2, x > 0; inf when the corridor is clear."""
    if len(points_body) == 0:
        return math.inf
    inside = (points_body[:, 0] > 0) & (np.abs(points_body[:, 1]) <= width_m / 2)
    xs = np.sort(points_body[inside, 0])
    return float(xs[min_points - 1]) if len(xs) >= min_points else math.inf


def path_distance(points_body: np.ndarray, curvature: float, half_width_m: float, min_points: int = 2,
                  max_turn_rad: float = math.pi) -> float:
    """Distance along the robot's path to the ``min_points``-th nearest point within ``half_width_m`` of it; inf
    when the band is clear.

    The path is what a constant command (v, wz) drives: an arc of ``curvature`` wz / v (1/m, positive left) from
    the robot centre, tangent to its x axis; 0 is straight ahead. A point's distance along it is the arc length
    to the foot of its perpendicular, its offset the distance to the arc. Only the first ``max_turn_rad`` of a
    turn counts: what lies behind the robot is not on its way.
    """
    if len(points_body) == 0:
        return math.inf
    x, y = points_body[:, 0], points_body[:, 1]
    if abs(curvature) < 1e-6:
        along, offset, ahead = x, y, x >= 0.0
    else:
        r = 1.0 / abs(curvature)
        ym = y if curvature > 0 else -y  # mirrored into a left turn about the centre (0, r)
        offset = np.hypot(x, ym - r) - r
        turned = np.mod(np.arctan2(ym - r, x) + 0.5 * math.pi, 2.0 * math.pi)
        along, ahead = r * turned, turned <= max_turn_rad
    inside = ahead & (np.abs(offset) <= half_width_m)
    s = np.sort(along[inside])
    return float(s[min_points - 1]) if len(s) >= min_points else math.inf
