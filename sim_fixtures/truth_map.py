"""The simulator's ground-truth map of a scenario, rasterised on a mapping grid (:class:`GridConfig`).

The room's walls and the obstacles whose height span contains the laser's scan plane are drawn
with OpenCV at sub-cell precision: their outlines are the *surface* cells (what a noise-free laser
hits), their insides *solid* (no laser reaches in there), the rest of the room *free*. People and
robots move, so cells within ``actor_margin_m`` of where they are at the end of the run are *don't
care* (a standing person is in the map, not in the static truth). Everything outside the room is
don't care as well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from perception.mapping.grid import GridConfig
from sim_fixtures.scenario import Obstacle, Scenario

_SHIFT = 4


@dataclass(frozen=True)
class TruthMap:
    surface: np.ndarray  # bool (rows, cols): outlines of walls and obstacles
    solid: np.ndarray  # bool: inside obstacles or outside the room (including the outline cells)
    free: np.ndarray  # bool: in the room, in no obstacle, not on an outline
    dont_care: np.ndarray  # bool: near people and robots

    def classes(self) -> np.ndarray:
        """int8 like ``OccupancyGrid.classes()``: 1 surface, 0 free, -1 anything else."""
        out = np.full(self.surface.shape, -1, np.int8)
        out[self.free] = 0
        out[self.surface] = 1
        return out


def _outline(ob: Obstacle) -> np.ndarray:
    """Footprint polygon (K, 2) in world metres."""
    cx, cy = ob.center_m
    if ob.kind == "cylinder":
        r = float(ob.size_m[0])
        a = np.linspace(0.0, 2 * math.pi, 96, endpoint=False)
        return np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], axis=1)
    hx, hy = ob.size_m[0] / 2, ob.size_m[1] / 2
    yaw = math.radians(ob.yaw_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    local = np.array([[-hx, -hy], [hx, -hy], [hx, hy], [-hx, hy]])
    return np.stack([cx + c * local[:, 0] - s * local[:, 1], cy + s * local[:, 0] + c * local[:, 1]], axis=1)


def _to_px(grid: GridConfig, pts: np.ndarray) -> np.ndarray:
    """World points to cv2 pixel coordinates (cell centres at integers) in 1/16 cells."""
    cells = (np.asarray(pts, dtype=np.float64) - np.asarray(grid.origin_m)) / grid.resolution_m - 0.5
    return np.rint(cells * (1 << _SHIFT)).astype(np.int32)


def rasterise_truth(scenario: Scenario, grid: GridConfig, scan_height_m: float | None = 0.2,
                    actor_positions: dict[str, tuple[float, float]] | None = None, actor_margin_m: float = 0.4
                    ) -> TruthMap:
    """Ground truth on ``grid``. Obstacles lower than ``scan_height_m`` are left out (None keeps all);
    ``actor_positions`` (name -> x, y) mark the don't-care discs of people and robots."""
    shape = grid.shape
    sx, sy = scenario.world.size_m
    room = np.array([[0.0, 0.0], [sx, 0.0], [sx, sy], [0.0, sy]])
    inside = np.zeros(shape, np.uint8)
    cv2.fillPoly(inside, [_to_px(grid, room)], 1, lineType=cv2.LINE_8, shift=_SHIFT)
    surface = np.zeros(shape, np.uint8)
    cv2.polylines(surface, [_to_px(grid, room)], True, 1, thickness=1, lineType=cv2.LINE_8, shift=_SHIFT)
    solid = (1 - inside).astype(np.uint8)
    for ob in scenario.world.obstacles:
        if scan_height_m is not None and ob.height_m < scan_height_m:
            continue
        poly = _to_px(grid, _outline(ob))
        cv2.fillPoly(solid, [poly], 1, lineType=cv2.LINE_8, shift=_SHIFT)
        cv2.polylines(surface, [poly], True, 1, thickness=1, lineType=cv2.LINE_8, shift=_SHIFT)
    surface_b = surface > 0
    solid_b = (solid > 0) | surface_b
    free = ~solid_b
    dont_care = np.zeros(shape, np.uint8)
    for x, y in (actor_positions or {}).values():
        c = _to_px(grid, np.array([[x, y]]))[0]
        cv2.circle(dont_care, (int(c[0]), int(c[1])), int(round(actor_margin_m / grid.resolution_m * (1 << _SHIFT))),
                   1, thickness=-1, lineType=cv2.LINE_8, shift=_SHIFT)
    return TruthMap(surface=surface_b, solid=solid_b, free=free, dont_care=dont_care > 0)
