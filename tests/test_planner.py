"""The grid path planner (perception.mapping.planner): clear of obstacles, shortest against an independent
reference (scikit-image's minimum-cost-path search on the same costs), and honest when there is no way."""

from __future__ import annotations

import math

import numpy as np
import pytest
from skimage.graph import MCP_Geometric

from perception.mapping.grid import OccupancyGrid
from perception.mapping.planner import Path, PlannerConfig, Replanner, blocked_cells, plan_path
from tests.grids import free_grid, occupy

RADIUS = 0.19


def clearance_along(grid: OccupancyGrid, path: Path) -> float:
    """The least distance from any point of the path (sampled every 1 cm) to an occupied cell's centre."""
    occ = grid.cell_centre(np.argwhere(grid.log_odds > grid.l_occ_thresh)[:, ::-1])
    pts = np.concatenate([a + np.linspace(0, 1, max(2, int(np.linalg.norm(b - a) / 0.01)))[:, None] * (b - a)
                          for a, b in zip(path.points[:-1], path.points[1:], strict=True)])
    return float(np.min(np.linalg.norm(pts[:, None, :] - occ[None, :, :], axis=2)))


def test_on_open_floor_the_path_is_the_straight_line() -> None:
    path = plan_path(free_grid(), (-2.0, -1.0), (3.0, 2.0), RADIUS)
    assert path is not None and len(path.points) == 2
    assert path.length_m == pytest.approx(math.hypot(5.0, 3.0))


def test_the_path_goes_through_the_gap_in_a_wall_and_keeps_its_clearance() -> None:
    grid = occupy(occupy(free_grid(), 0.0, -5.0, 0.2, -0.6), 0.0, 0.6, 0.2, 5.0)  # a wall with a 1.2 m door
    cfg = PlannerConfig(clearance_m=0.15)
    path = plan_path(grid, (-2.0, 3.0), (2.0, 3.0), RADIUS, cfg)
    assert path is not None
    assert np.any(np.abs(path.points[:, 1]) < 0.6)  # through the door
    assert clearance_along(grid, path) >= RADIUS + cfg.clearance_m - 1e-6
    assert path.length_m > 4.0 + 2 * 1.5  # round the wall's end, not through it


def test_the_cost_is_the_reference_minimum_cost_path() -> None:
    """On random boxes, the search's cost equals scikit-image's MCP_Geometric on the same cost map (blocked cells
    impassable) up to the diagonal corner-cutting this planner forbids, which can only make it dearer."""
    rng = np.random.default_rng(7)
    for _ in range(6):
        grid = free_grid()
        for _ in range(8):
            x, y = rng.uniform(-4, 4, 2)
            occupy(grid, x, y, x + rng.uniform(0.2, 1.2), y + rng.uniform(0.2, 1.2))
        grid.log_odds[rng.random(grid.shape) < 0.2] = 0.0  # some unknown floor
        cfg = PlannerConfig(margin_m=20.0)  # the whole grid: the reference searches all of it
        blocked = blocked_cells(grid, RADIUS + cfg.clearance_m)
        free_cells = np.argwhere(~blocked)
        s, g = free_cells[rng.choice(len(free_cells), 2, replace=False)]
        start, goal = grid.cell_centre(s[::-1]), grid.cell_centre(g[::-1])
        path = plan_path(grid, start, goal, RADIUS, cfg)
        costs = np.where(grid.log_odds < grid.l_free_thresh, 1.0, cfg.unknown_cost)
        costs = np.where(blocked, np.inf, costs)
        mcp = MCP_Geometric(costs, fully_connected=True)
        cum, _ = mcp.find_costs([tuple(s)], [tuple(g)])
        ref = float(cum[tuple(g)]) * grid.resolution
        if not np.isfinite(ref):
            assert path is None
            continue
        assert path is not None
        assert ref - 1e-9 <= path.cost_m <= ref * 1.05 + 1e-9
        assert path.length_m <= path.cost_m + 1e-9  # the string-pulled path is never longer than the cell path
        assert clearance_along(grid, path) >= RADIUS + cfg.clearance_m - 1e-6


def test_a_walled_in_goal_has_no_path() -> None:
    grid = free_grid()
    for box in ((1.0, -1.0, 3.0, -0.8), (1.0, 0.8, 3.0, 1.0), (1.0, -1.0, 1.2, 1.0), (2.8, -1.0, 3.0, 1.0)):
        occupy(grid, *box)
    assert plan_path(grid, (-2.0, 0.0), (2.0, 0.0), RADIUS) is None


def test_a_start_or_goal_beside_an_obstacle_still_plans_out() -> None:
    """The robot brushing a box, the target's own body on the map where it stood: left or reached through the
    grown obstacle, within escape_m of it only."""
    grid = occupy(free_grid(), -0.5, 0.25, 0.5, 0.6)  # a box 0.25 m beside the start
    path = plan_path(grid, (0.0, 0.0), (0.0, -3.0), RADIUS)
    assert path is not None and path.points[-1][1] == -3.0
    occupy(grid, 1.9, 1.9, 2.1, 2.1)  # something where the target stood
    assert plan_path(grid, (0.0, -2.0), (2.0, 2.0), RADIUS) is not None


def test_off_the_grid_there_is_no_path() -> None:
    assert plan_path(free_grid(), (0.0, 0.0), (50.0, 0.0), RADIUS) is None


def test_lookahead_walks_along_the_path_from_the_nearest_point() -> None:
    path = Path(np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]), 4.0)
    assert np.allclose(path.lookahead((0.0, 0.0), 1.0), (1.0, 0.0))
    assert np.allclose(path.lookahead((1.0, 0.3), 1.5), (2.0, 0.5))  # round the corner
    assert np.allclose(path.lookahead((1.9, 1.5), 1.0), (2.0, 2.0))  # no further than the goal
    assert np.allclose(path.lookahead((-1.0, 0.0), 0.5), (0.5, 0.0))  # from before the start


def test_replanner_plans_again_when_the_goal_moves_or_time_is_up() -> None:
    grid = free_grid()
    route = Replanner(replan_s=1.0, lookahead_m=0.5)
    assert np.allclose(route.aim(grid, (0, 0), (3, 0), RADIUS, now=0.0), (0.5, 0.0))
    first = route.path
    route.aim(grid, (0, 0), (3, 0.1), RADIUS, now=0.5)
    assert route.path is first  # moved less than moved_m, and in time
    occupy(grid, 1.0, -1.0, 1.5, 1.0)  # the map fills in
    route.aim(grid, (0, 0), (3, 0), RADIUS, now=1.0)
    assert route.path is not first and len(route.path.points) > 2
    route.aim(grid, (0, 0), (0, 3), RADIUS, now=1.1)
    assert np.allclose(route.path.points[-1], (0, 3))


@pytest.mark.parametrize("bad", [{"clearance_m": math.nan}, {"margin_m": -1.0}, {"unknown_cost": 0.5},
                                 {"escape_cost": math.inf}, {"escape_m": math.nan}])
def test_planner_config_refuses_bad_numbers(bad) -> None:
    with pytest.raises(ValueError, match=next(iter(bad))):
        PlannerConfig(**bad)
