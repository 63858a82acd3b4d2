"""Assigning robots to targets.

* ``closest_robot`` -- the TMF paper's rule (eq. 13): every target gets its closest robot, so one robot may get
  two targets.
* ``Assigner`` -- one-to-one assignment by ``scipy.optimize.linear_sum_assignment`` over robot-target distances
  (K x M, rectangular), with a distance gate and a switching penalty (hysteresis) against the previous assignment.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["Assigner", "closest_robot", "distance_matrix"]


def _finite_items(points: Mapping[str, object]) -> tuple[list[str], np.ndarray]:
    keys: list[str] = []
    rows: list[np.ndarray] = []
    for key in sorted(points):
        p = np.asarray(points[key], dtype=float).reshape(-1)
        if p.shape == (2,) and np.all(np.isfinite(p)):
            keys.append(key)
            rows.append(p)
    return keys, (np.array(rows) if rows else np.zeros((0, 2)))


def distance_matrix(robot_xy: Mapping[str, object], target_xy: Mapping[str, object]):
    """``(robot_ids, target_ids, D)`` with ``D[i, j]`` the distance from robot i to target j (eq. 13).

    Ids are sorted; entries with a non-finite or malformed position are left out.
    """
    robots, r = _finite_items(robot_xy)
    targets, t = _finite_items(target_xy)
    if robots and targets:
        diff = r[:, None, :] - t[None, :, :]
        with np.errstate(over="ignore"):  # a distance too large for a float is inf: out of any gate
            d = np.hypot(diff[..., 0], diff[..., 1])  # no squares: far but finite points stay finite
    else:
        d = np.zeros((0, 0))
    return robots, targets, d.reshape(len(robots), len(targets))


def closest_robot(robot_xy: Mapping[str, object], target_xy: Mapping[str, object]) -> dict[str, str]:
    """TMF eq. (13): ``{target: closest robot}``. One robot may receive several targets. Ties go to the
    robot id that sorts first."""
    robots, targets, d = distance_matrix(robot_xy, target_xy)
    if not robots:
        return {}
    best = np.argmin(d, axis=0)
    return {t: robots[int(i)] for t, i in zip(targets, best, strict=True)}


class Assigner:
    """One target per robot at most, one robot per target at most, minimum total distance.

    ``gate_m``: robot-target pairs farther apart are never assigned (they get a large finite cost inside the
    solver and are dropped afterwards). Among feasible pairs the solver first maximises the number of assigned
    pairs, then minimises ``sum(distance) + switch_penalty_m * (number of pairs not in previous)``.
    ``switch_penalty_m``: added to every pair that differs from ``previous`` (a robot keeping its previous
    target pays nothing), so small changes in distance do not flip the assignment. No penalty without
    ``previous``.
    """

    def __init__(self, gate_m: float = float("inf"), switch_penalty_m: float = 0.0):
        if not gate_m > 0:
            raise ValueError("gate_m must be positive")
        if not (switch_penalty_m >= 0 and np.isfinite(switch_penalty_m)):
            raise ValueError("switch_penalty_m must be finite and >= 0")
        self.gate_m = float(gate_m)
        self.switch_penalty_m = float(switch_penalty_m)
        self.last_cost = 0.0  # total distance of the last returned assignment

    def cost_matrix(
        self,
        robots: list[str],
        targets: list[str],
        d: np.ndarray,
        previous: Mapping[str, str] | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(cost, feasible)`` for the solver: distance plus switching penalty, infeasible pairs at a big cost."""
        feasible = d <= self.gate_m
        cost = d.copy()
        if previous and self.switch_penalty_m > 0:
            keep = np.array([[previous.get(r) == t for t in targets] for r in robots], dtype=bool)
            cost = cost + np.where(keep, 0.0, self.switch_penalty_m)
        finite_max = float(cost[feasible].max()) if feasible.any() else 0.0
        # one infeasible pair must outweigh any sum of feasible ones
        big = (finite_max + 1.0) * (min(cost.shape) + 1) * 10.0
        cost = np.where(feasible, cost, big)
        return cost, feasible

    def assign(
        self,
        robot_xy: Mapping[str, object],
        target_xy: Mapping[str, object],
        previous: Mapping[str, str] | None = None,
    ) -> dict[str, str]:
        """``{robot: target}`` for this instant; robots without a feasible target are left out."""
        robots, targets, d = distance_matrix(robot_xy, target_xy)
        self.last_cost = 0.0
        if not robots or not targets:
            return {}
        cost, feasible = self.cost_matrix(robots, targets, d, previous)
        rows, cols = linear_sum_assignment(cost)
        out: dict[str, str] = {}
        for i, j in zip(rows, cols, strict=True):
            if feasible[i, j]:
                out[robots[int(i)]] = targets[int(j)]
                self.last_cost += float(d[i, j])
        return out
