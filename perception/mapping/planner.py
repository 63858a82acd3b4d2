"""A shortest path on the occupancy grid, kept clear of what the grid shows occupied.

Recovery drives to the target's last known position, which lies behind an obstacle as often as not (that is
why the target was lost). A straight line there runs the robot into the obstacle and leaves avoidance to sort
it out; a path round it does not. The grid is cropped to the rectangle around start and goal (plus a margin),
occupied cells are grown by the robot's radius plus a clearance, and ``scipy.sparse.csgraph.dijkstra`` finds
the shortest 8-connected path. Unknown cells are allowed at a higher cost: a room is mostly unseen when the
robot sets off, and the way round a box is usually through floor the robot has not looked at yet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from .grid import OccupancyGrid

# 8-connected moves (d_row, d_col) and their lengths in cells
_MOVES = ((0, 1), (1, 0), (1, 1), (1, -1))


@dataclass(frozen=True)
class PlannerConfig:
    clearance_m: float = 0.15  # kept between the robot's edge and any occupied cell
    unknown_cost: float = 1.5  # a metre through unknown floor costs this many metres through known free floor
    margin_m: float = 2.0  # the grid is searched over the start/goal rectangle grown by this much a side
    escape_m: float = 0.3  # a start or goal in the grown obstacles may go through them this far beyond their growth
    escape_cost: float = 20.0  # ... at this many times the cost of free floor

    def __post_init__(self) -> None:
        for key in ("clearance_m", "margin_m", "escape_m"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"PlannerConfig: {key} must be a finite length >= 0 (got {v})")
        for key in ("unknown_cost", "escape_cost"):
            v = getattr(self, key)
            if not (math.isfinite(v) and v >= 1.0):
                raise ValueError(f"PlannerConfig: {key} must be finite and >= 1 (got {v})")


@dataclass(frozen=True)
class Path:
    points: np.ndarray  # (n, 2) world positions from start to goal, cell centres between the exact end points
    length_m: float
    cost_m: float = 0.0  # the search's cost of the cell path (metres of known free floor it is worth)

    def lookahead(self, xy, distance_m: float) -> np.ndarray:
        """The point ``distance_m`` on along the path from where ``xy`` projects onto it (a pure-pursuit goal);
        the goal itself when less than that is left."""
        pts = self.points
        if len(pts) == 1:
            return pts[0].copy()
        a, b = pts[:-1], pts[1:]
        d = b - a
        seg = np.hypot(*d.T)
        t = np.clip(np.einsum("ij,ij->i", np.asarray(xy, dtype=np.float64) - a, d) / np.maximum(seg ** 2, 1e-12),
                    0.0, 1.0)
        k = int(np.argmin(np.hypot(*(a + t[:, None] * d - xy).T)))
        along = np.concatenate([[0.0], np.cumsum(seg)])
        s = min(along[k] + t[k] * seg[k] + distance_m, along[-1])
        i = min(int(np.searchsorted(along, s, side="right")) - 1, len(seg) - 1)
        f = 0.0 if seg[i] == 0 else (s - along[i]) / seg[i]
        return a[i] + f * d[i]


def blocked_cells(grid: OccupancyGrid, radius_m: float) -> np.ndarray:
    """Cells whose centre lies within ``radius_m`` of an occupied cell's centre (the robot's centre may not go
    there); exact Euclidean distances (``cv2.distanceTransform``), not a kernel rounded up to whole cells."""
    not_occ = (grid.log_odds <= grid.l_occ_thresh).astype(np.uint8)
    if not_occ.all():
        return np.zeros(grid.shape, bool)
    dist = cv2.distanceTransform(not_occ, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    return dist * grid.resolution < radius_m


def plan_path(grid: OccupancyGrid, start, goal, robot_radius_m: float,
              config: PlannerConfig | None = None) -> Path | None:
    """The shortest path from ``start`` to ``goal`` (world points) that keeps the robot ``clearance_m`` off every
    occupied cell; None when there is none on the grid (the goal walled in, say).

    A start or goal inside the grown obstacles may be left or reached through them, at ``escape_cost``, within
    ``escape_m`` beyond the growth: a robot brushing a box can still plan its way out."""
    cfg = config or PlannerConfig()
    start = np.asarray(start, dtype=np.float64)
    goal = np.asarray(goal, dtype=np.float64)
    if not (np.all(np.isfinite(start)) and np.all(np.isfinite(goal))):
        return None
    rows, cols = grid.shape
    cells = [tuple(int(v) for v in grid.to_cell(p)) for p in (start, goal)]
    if not all(0 <= c < cols and 0 <= r < rows for c, r in cells):
        return None  # start or goal off the grid
    blocked = blocked_cells(grid, robot_radius_m + cfg.clearance_m)
    (c0, r0), (c1, r1) = grid.to_cell(np.minimum(start, goal) - cfg.margin_m), \
        grid.to_cell(np.maximum(start, goal) + cfg.margin_m)
    near = (max(int(c0), 0), max(int(r0), 0), min(int(c1) + 1, cols), min(int(r1) + 1, rows))
    # the rectangle round start and goal first (fast); the whole grid when the way round leaves it
    for window in dict.fromkeys((near, (0, 0, cols, rows))):
        path = _search(grid, blocked, window, start, goal, cells, robot_radius_m, cfg)
        if path is not None:
            return path
    return None


def _search(grid: OccupancyGrid, blocked_all: np.ndarray, window: tuple[int, int, int, int], start: np.ndarray,
            goal: np.ndarray, cells, robot_radius_m: float, cfg: PlannerConfig) -> Path | None:
    c0, r0, c1, r1 = window
    (sc, sr), (gc, gr) = cells
    blocked = blocked_all[r0:r1, c0:c1]
    lo_odds = grid.log_odds[r0:r1, c0:c1]
    cost = np.where(lo_odds < grid.l_free_thresh, 1.0, cfg.unknown_cost)
    h, w = cost.shape
    s, g = (sr - r0) * w + (sc - c0), (gr - r0) * w + (gc - c0)
    # a start or goal inside the grown obstacles (the robot brushing a box; the target's own body, seen where it
    # stood) may be left or reached through them, dearly, within escape_m of it only
    escape = np.zeros_like(blocked)
    for r, c in ((sr - r0, sc - c0), (gr - r0, gc - c0)):
        if blocked[r, c]:
            escape |= _disc(blocked.shape, r, c, (robot_radius_m + cfg.clearance_m + cfg.escape_m) / grid.resolution)
    escape &= blocked
    cost = np.where(escape, cfg.escape_cost, cost)
    passable = ~blocked | escape
    graph = _grid_graph(cost, passable)
    dist, pred = dijkstra(graph, directed=False, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return None
    idx = [g]
    while idx[-1] != s:
        idx.append(int(pred[idx[-1]]))
    idx.reverse()
    rr, cc = np.divmod(np.asarray(idx), w)
    pts = grid.cell_centre(np.stack([cc + c0, rr + r0], axis=1))
    pts[0], pts[-1] = start, goal
    pts = _shortcut(pts, blocked, grid, (c0, r0))
    length = float(np.sum(np.hypot(*np.diff(pts, axis=0).T))) if len(pts) > 1 else 0.0
    return Path(points=pts, length_m=length, cost_m=float(dist[g]) * grid.resolution)


def _disc(shape: tuple[int, int], r: int, c: int, radius_cells: float) -> np.ndarray:
    rr, cc = np.ogrid[:shape[0], :shape[1]]
    return (rr - r) ** 2 + (cc - c) ** 2 <= radius_cells ** 2


def _grid_graph(cost: np.ndarray, passable: np.ndarray) -> csr_matrix:
    """The 8-connected graph of passable cells; an edge weighs its length (cells) times its cells' mean cost."""
    h, w = cost.shape
    index = np.arange(h * w).reshape(h, w)
    src, dst, wt = [], [], []
    for dr, dc in _MOVES:
        rs, rd = slice(0, h - dr), slice(dr, h)
        cs, cd = (slice(0, w - dc), slice(dc, w)) if dc >= 0 else (slice(-dc, w), slice(0, w + dc))
        ok = passable[rs, cs] & passable[rd, cd]
        if dr and dc:  # no corner cutting: a diagonal needs both cells beside it passable
            ok &= passable[rs, cd] & passable[rd, cs]
        step = math.hypot(dr, dc)
        src.append(index[rs, cs][ok])
        dst.append(index[rd, cd][ok])
        wt.append((step * 0.5 * (cost[rs, cs] + cost[rd, cd]))[ok])
    src_a, dst_a, wt_a = np.concatenate(src), np.concatenate(dst), np.concatenate(wt)
    return csr_matrix((wt_a, (src_a, dst_a)), shape=(h * w, h * w))


def _shortcut(pts: np.ndarray, blocked: np.ndarray, grid: OccupancyGrid, corner: tuple[int, int]) -> np.ndarray:
    """Drop the staircase of cell centres: keep a point only where the straight line past it would cross a blocked
    cell (the string-pulling of any-angle planners, checked on the same grown grid)."""
    if len(pts) <= 2:
        return pts
    c0, r0 = corner
    h, w = blocked.shape

    def clear(a: np.ndarray, b: np.ndarray) -> bool:
        n = int(math.ceil(2.0 * np.linalg.norm(b - a) / grid.resolution)) + 1
        cr = grid.to_cell(a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)) - (c0, r0)
        inside = (cr[:, 0] >= 0) & (cr[:, 0] < w) & (cr[:, 1] >= 0) & (cr[:, 1] < h)
        if not inside.all():
            return False
        return not blocked[cr[:, 1], cr[:, 0]].any()

    out = [pts[0]]
    i = 0
    while i < len(pts) - 1:
        j = i + 1  # greedy: go on while the line from the last kept point stays clear
        while j + 1 < len(pts) and clear(pts[i], pts[j + 1]):
            j += 1
        out.append(pts[j])
        i = j
    return np.asarray(out)


class Replanner:
    """A path to a goal that moves or a map that fills in: planned again every ``replan_s`` or when the goal
    moved by more than ``moved_m``, steering at the point ``lookahead_m`` on along it."""

    def __init__(self, config: PlannerConfig | None = None, replan_s: float = 1.0, lookahead_m: float = 0.8,
                 moved_m: float = 0.3) -> None:
        self.config = config or PlannerConfig()
        self.replan_s, self.lookahead_m, self.moved_m = replan_s, lookahead_m, moved_m
        self.reset()

    def reset(self) -> None:
        self.path: Path | None = None
        self.planned_t = -math.inf
        self.planned_goal: np.ndarray | None = None

    def aim(self, grid: OccupancyGrid, start, goal, robot_radius_m: float, now: float) -> np.ndarray | None:
        """Where to steer now; None when the map has no path (the caller goes straight)."""
        goal = np.asarray(goal, dtype=np.float64)
        moved = self.planned_goal is None or float(np.hypot(*(goal - self.planned_goal))) > self.moved_m
        if moved or now - self.planned_t >= self.replan_s or now < self.planned_t:
            self.path = plan_path(grid, start, goal, robot_radius_m, self.config)
            self.planned_t, self.planned_goal = now, goal
        return None if self.path is None else self.path.lookahead(start, self.lookahead_m)
