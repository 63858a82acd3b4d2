"""Occupancy grids built by hand for the planner and recovery tests."""

from __future__ import annotations

import numpy as np

from perception.mapping.grid import GridConfig, OccupancyGrid


def free_grid(size: float = 10.0, res: float = 0.1) -> OccupancyGrid:
    """A ``size`` m square map around the origin, every cell known free."""
    grid = OccupancyGrid(GridConfig(resolution_m=res, size_m=(size, size), origin_m=(-size / 2, -size / 2)))
    grid.log_odds[:] = grid.l_min
    return grid


def occupy(grid: OccupancyGrid, x0: float, y0: float, x1: float, y1: float) -> OccupancyGrid:
    """Mark occupied every cell whose centre lies in [x0, x1] x [y0, y1]."""
    rows, cols = grid.shape
    centres = grid.cell_centre(np.stack(np.meshgrid(np.arange(cols), np.arange(rows)), axis=-1))
    inside = (centres[..., 0] >= x0) & (centres[..., 0] <= x1) & (centres[..., 1] >= y0) & (centres[..., 1] <= y1)
    grid.log_odds[inside] = grid.l_max
    return grid
