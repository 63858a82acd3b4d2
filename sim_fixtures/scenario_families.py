"""Generated scenario families (issue 21): rooms nobody tuned the mission on, drawn from a seed.

``generate(family, n, seed)`` gives ``n`` scenarios as TOML-ready dicts (``to_toml`` writes one, ``write`` a
folder of them). Families:

    open       a few obstacles, a person or a robot at up to the robot's own speed
    cluttered  many boxes and cylinders, several within 0.5 m of the target's path
    occluded   tall occluders between the robot and the path: the target walks behind them
    crowd      bystanders of the target's own class, some crossing between the robot and the target
    walking    a person at walking speed (0.8-1.3 m/s), faster than the robot can drive

Every family varies the room (size, textures, lighting), the obstacles, the target's kind, speed and path
(loops, there-and-back, turns), pauses (also at the start) and bystanders crossing. The geometry is checked
here, beyond what ``scenario validate`` checks: paths keep ``PATH_CLEARANCE_M`` from every obstacle and
``WALL_MARGIN_M`` from the walls, the robot starts clear, facing the target at 2-3.2 m with nothing between.

Scenario ``k`` of ``(family, seed)`` draws from its own child seed (``SeedSequence(seed, spawn_key=(family
code, k))``), so it is the same whatever ``n`` is. Its name is ``{family}_s{seed}_{k:02d}``; the family is
also in its description and in the file's first comment.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sim_fixtures.textures import FLOOR_KINDS, WALL_KINDS
from sim_fixtures.world import HUMAN_RADIUS_M

FAMILIES = ("open", "cluttered", "occluded", "crowd", "walking")
# the top target speed of every family but walking: the mission's follow.max_speed_mps when the families were
# drawn up ("up to the robot's own limit"); the follower now drives 1.3 m/s, and walking covers 0.8-1.3 m/s
ROBOT_MAX_SPEED_MPS = 0.45
ROBOT_RADIUS_M = 0.19  # RobotSpec.radius_m's default
DURATION_S = 40.0
DT_S = 0.0666667  # 15 Hz, as the shipped scenarios
PATH_CLEARANCE_M = 0.35  # actor path centreline to any obstacle: a person's 0.25 m body and 0.1 m to spare
NEAR_PATH_M = 0.5  # "some obstacles within 0.5 m of the target's path" (issue 21)
WALL_MARGIN_M = 0.8  # actor paths keep this from the walls, so the robot can follow on either side
PASSAGE_M = 0.8  # two obstacles' footprints, and an obstacle and a wall, stay this far apart (or touch the wall)
START_RANGE_M = (2.0, 3.2)  # robot start to target start: beyond the default 1.5 m standoff, well in view
START_CLEAR_M = 1.2  # no actor path passes closer to the robot's start
_STEP_M = 0.05  # paths are checked at points this far apart
_ROUND = 3  # decimals written; every check runs on the rounded values


@dataclass(frozen=True)
class FamilySpec:
    """What a family draws from: ranges are (low, high), counts inclusive."""

    room_x: tuple[float, float]
    room_y: tuple[float, float]
    kinds: tuple[str, ...]  # target kind drawn uniformly from these
    speed_human: tuple[float, float]
    speed_robot: tuple[float, float]
    near: tuple[int, int]  # obstacles within NEAR_PATH_M of the path
    free: tuple[int, int]  # obstacles elsewhere
    occluders: tuple[int, int]  # tall obstacles between the robot's start and the path
    bystanders: tuple[int, int]
    same_class: bool  # bystanders of the target's kind (else the other kind)
    shapes: tuple[str, ...] = ("loop", "out_and_back", "wander")


_TOP = ROBOT_MAX_SPEED_MPS
SPECS: dict[str, FamilySpec] = {
    "open": FamilySpec((7.0, 13.0), (6.0, 10.0), ("human", "robot"), (0.15, _TOP), (0.15, _TOP),
                       (0, 1), (0, 2), (0, 0), (0, 1), False),
    "cluttered": FamilySpec((9.0, 14.0), (7.0, 11.0), ("human", "robot"), (0.15, 0.4), (0.15, 0.4),
                            (2, 4), (3, 6), (0, 1), (0, 1), False),
    "occluded": FamilySpec((8.0, 13.0), (7.0, 10.0), ("human", "robot"), (0.15, _TOP), (0.15, _TOP),
                           (0, 2), (0, 2), (1, 3), (0, 1), False, ("loop", "wander")),  # turns to hide round
    "crowd": FamilySpec((8.0, 13.0), (7.0, 10.0), ("human", "robot"), (0.2, _TOP), (0.2, _TOP),
                        (0, 2), (0, 2), (0, 1), (2, 4), True),
    "walking": FamilySpec((9.0, 14.0), (7.0, 11.0), ("human",), (0.8, 1.3), (0.8, 1.3),
                          (0, 2), (1, 3), (0, 1), (0, 2), False, ("loop", "out_and_back")),
}


# ------------------------------------------------------------------------------------------------ geometry


def footprint_distance(points: np.ndarray, ob: dict[str, Any]) -> np.ndarray:
    """Distance (m) from each of ``points`` (N x 2) to an obstacle's footprint (a scenario obstacle table); 0 inside."""
    p = np.asarray(points, float).reshape(-1, 2) - np.asarray(ob["center_m"], float)
    if ob["kind"] == "cylinder":
        return np.maximum(np.hypot(p[:, 0], p[:, 1]) - float(ob["size_m"][0]), 0.0)
    yaw = math.radians(float(ob.get("yaw_deg", 0.0)))
    c, s = math.cos(yaw), math.sin(yaw)
    lx, ly = c * p[:, 0] + s * p[:, 1], -s * p[:, 0] + c * p[:, 1]
    qx = np.maximum(np.abs(lx) - float(ob["size_m"][0]) / 2, 0.0)
    qy = np.maximum(np.abs(ly) - float(ob["size_m"][1]) / 2, 0.0)
    return np.hypot(qx, qy)


def wall_distance(points: np.ndarray, size: Sequence[float]) -> np.ndarray:
    """Distance from each point (inside the room) to the nearest wall."""
    p = np.asarray(points, float).reshape(-1, 2)
    return np.minimum.reduce([p[:, 0], p[:, 1], size[0] - p[:, 0], size[1] - p[:, 1]])


def segment_points(a: Sequence[float], b: Sequence[float], step: float = _STEP_M) -> np.ndarray:
    """Points from ``a`` to ``b`` (both included) at most ``step`` apart."""
    n = max(1, int(math.ceil(math.dist(a, b) / step)))
    f = np.linspace(0.0, 1.0, n + 1)[:, None]
    return (1 - f) * np.asarray(a, float) + f * np.asarray(b, float)


def path_points(waypoints: Sequence[Sequence[float]], loop: bool, step: float = _STEP_M) -> np.ndarray:
    """Every point an actor on these waypoints passes (the closing leg of a loop of three or more included)."""
    pts = [tuple(w) for w in waypoints]
    if loop and len(pts) > 2:
        pts.append(pts[0])
    if len(pts) == 1:
        return np.asarray(pts, float)
    return np.vstack([segment_points(a, b, step) for a, b in zip(pts[:-1], pts[1:], strict=True)])


def outline(ob: dict[str, Any], step: float = 0.02) -> np.ndarray:
    """Points on an obstacle footprint's edge, at most about ``step`` apart."""
    cx, cy = ob["center_m"]
    if ob["kind"] == "cylinder":
        r = float(ob["size_m"][0])
        a = np.linspace(0, 2 * math.pi, max(8, int(2 * math.pi * r / step)), endpoint=False)
        return np.c_[cx + r * np.cos(a), cy + r * np.sin(a)]
    yaw = math.radians(float(ob.get("yaw_deg", 0.0)))
    hx, hy = float(ob["size_m"][0]) / 2, float(ob["size_m"][1]) / 2
    corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy)]
    local = np.vstack([segment_points(a, b, step) for a, b in zip(corners[:-1], corners[1:], strict=True)])
    c, s = math.cos(yaw), math.sin(yaw)
    return np.c_[cx + c * local[:, 0] - s * local[:, 1], cy + s * local[:, 0] + c * local[:, 1]]


def footprint_gap(a: dict[str, Any], b: dict[str, Any]) -> float:
    """Distance between two obstacle footprints (0 where they touch or overlap)."""
    return float(min(np.min(footprint_distance(outline(a), b)), np.min(footprint_distance(outline(b), a))))


def bounding_radius(ob: dict[str, Any]) -> float:
    if ob["kind"] == "cylinder":
        return float(ob["size_m"][0])
    return 0.5 * math.hypot(float(ob["size_m"][0]), float(ob["size_m"][1]))


def _bounds(ob: dict[str, Any]) -> tuple[float, float, float, float]:
    cx, cy = ob["center_m"]
    if ob["kind"] == "cylinder":
        r = float(ob["size_m"][0])
        return cx - r, cx + r, cy - r, cy + r
    yaw = math.radians(float(ob.get("yaw_deg", 0.0)))
    hx, hy = float(ob["size_m"][0]) / 2, float(ob["size_m"][1]) / 2
    ex = abs(math.cos(yaw)) * hx + abs(math.sin(yaw)) * hy
    ey = abs(math.sin(yaw)) * hx + abs(math.cos(yaw)) * hy
    return cx - ex, cx + ex, cy - ey, cy + ey


# ------------------------------------------------------------------------------------------------ drawing


def _r(v: float) -> float:
    return round(float(v), _ROUND)


def _pt(p: Sequence[float]) -> list[float]:
    return [_r(p[0]), _r(p[1])]


class _Draw:
    """One scenario's draws and checks; everything comes from ``rng``, in a fixed order."""

    def __init__(self, family: str, spec: FamilySpec, rng: np.random.Generator) -> None:
        self.family, self.spec, self.rng = family, spec, rng
        self.size = (_r(rng.uniform(*spec.room_x)), _r(rng.uniform(*spec.room_y)))
        self.obstacles: list[dict[str, Any]] = []
        self.actor_paths: list[np.ndarray] = []

    def uniform(self, lo: float, hi: float) -> float:
        return float(self.rng.uniform(lo, hi))

    def count(self, span: tuple[int, int]) -> int:
        return int(self.rng.integers(span[0], span[1] + 1))

    def inside(self, p: Sequence[float], margin: float) -> bool:
        return margin <= p[0] <= self.size[0] - margin and margin <= p[1] <= self.size[1] - margin

    def room_point(self, margin: float) -> tuple[float, float]:
        return (self.uniform(margin, self.size[0] - margin), self.uniform(margin, self.size[1] - margin))

    # -- the target's path

    def path(self, shape: str) -> tuple[list[list[float]], bool]:
        m = WALL_MARGIN_M
        for _ in range(200):
            if shape == "loop":
                c = self.room_point(m + 1.0)
                big = min(self.size[0] - 2 * m, self.size[1] - 2 * m) / 2
                radius = self.uniform(1.2, max(1.3, min(3.5, big)))
                k = int(self.rng.integers(3, 7))
                ang = np.sort(self.rng.uniform(0, 2 * math.pi, k))
                pts = [(c[0] + radius * self.uniform(0.6, 1.0) * math.cos(a),
                        c[1] + radius * self.uniform(0.6, 1.0) * math.sin(a)) for a in ang]
                loop = True
            elif shape == "out_and_back":
                a = self.room_point(m)
                length, heading = self.uniform(2.5, 7.0), self.uniform(-math.pi, math.pi)
                pts, loop = [a, (a[0] + length * math.cos(heading), a[1] + length * math.sin(heading))], True
            else:  # wander: an open path with turns of 30-150 degrees either way
                pts = [self.room_point(m)]
                heading = self.uniform(-math.pi, math.pi)
                for _ in range(int(self.rng.integers(3, 6))):
                    heading += float(self.rng.choice([-1, 1])) * self.uniform(math.radians(30), math.radians(150))
                    d = self.uniform(1.5, 4.0)
                    pts.append((pts[-1][0] + d * math.cos(heading), pts[-1][1] + d * math.sin(heading)))
                loop = False
            way = [_pt(p) for p in pts]
            legs = list(zip(way, way[1:] + ([way[0]] if loop and len(way) > 2 else []), strict=False))
            if all(self.inside(p, m) for p in way) and all(math.dist(a, b) >= 1.0 for a, b in legs):
                return way, loop
        raise RuntimeError("no target path fits the room")

    def robot_start(self, target: list[float], path: np.ndarray) -> list[float] | None:
        for _ in range(100):
            d, bearing = self.uniform(*START_RANGE_M), self.uniform(-math.pi, math.pi)
            p = (target[0] + d * math.cos(bearing), target[1] + d * math.sin(bearing))
            if not self.inside(p, ROBOT_RADIUS_M + 0.4):
                continue
            if np.min(np.hypot(*(path - np.asarray(p)).T)) < START_CLEAR_M:
                continue
            facing = math.atan2(target[1] - p[1], target[0] - p[0]) + self.uniform(-0.1, 0.1)
            return [_r(p[0]), _r(p[1]), _r(facing)]
        return None

    # -- obstacles

    def box_or_cylinder(self) -> dict[str, Any]:
        if self.rng.random() < 0.5:
            size = [_r(self.uniform(0.3, 1.0)), _r(self.uniform(0.3, 1.0)), _r(self.uniform(0.5, 1.6))]
            ob = {"kind": "box", "center_m": [0.0, 0.0], "size_m": size, "yaw_deg": _r(self.uniform(0, 180))}
        else:
            ob = {"kind": "cylinder", "center_m": [0.0, 0.0],
                  "size_m": [_r(self.uniform(0.12, 0.4)), _r(self.uniform(0.5, 1.6))]}
        ob["color"] = [int(c) for c in self.rng.integers(30, 230, 3)]
        return ob

    def place(self, ob: dict[str, Any], center: Sequence[float], robot: list[float], target: list[float],
              near: tuple[float, float] | None) -> bool:
        """Put ``ob`` at ``center`` if every check passes: inside the room with passages to the walls and to other
        obstacles, clear of the robot's start and of its view of the target, and at ``near`` (lo, hi) from the
        target's path (else at least NEAR_PATH_M + 0.1), and clear of every actor path."""
        ob = {**ob, "center_m": _pt(center)}
        x0, x1, y0, y1 = _bounds(ob)
        gaps = (x0, y0, self.size[0] - x1, self.size[1] - y1)
        if min(gaps) < 0.05 or any(0.3 < g < PASSAGE_M for g in gaps):  # flush by a wall, or a passage beside it
            return False
        br = bounding_radius(ob)
        for other in self.obstacles:  # the exact gap only where the bounding circles are close
            if math.dist(ob["center_m"], other["center_m"]) - br - bounding_radius(other) < PASSAGE_M \
                    and footprint_gap(ob, other) < PASSAGE_M:
                return False
        if footprint_distance(np.asarray([robot[:2]]), ob)[0] < ROBOT_RADIUS_M + 0.5:
            return False
        if np.min(footprint_distance(segment_points(robot[:2], target), ob)) < 0.3:
            return False
        d_path = float(np.min(footprint_distance(self.actor_paths[0], ob)))
        lo, hi = near if near is not None else (NEAR_PATH_M + 0.1, math.inf)
        if not lo <= d_path <= hi:
            return False
        if any(np.min(footprint_distance(p, ob)) < PATH_CLEARANCE_M for p in self.actor_paths[1:]):
            return False
        self.obstacles.append(ob)
        return True

    def near_path_obstacle(self, robot: list[float], target: list[float], tall: bool = False) -> bool:
        """An obstacle (``tall``: a pillar or panel along the path) within NEAR_PATH_M of the target's path."""
        path = self.actor_paths[0]
        for _ in range(60):
            i = int(self.rng.integers(1, len(path) - 1))
            tangent = path[i + 1] - path[i - 1]
            ob = self.tall(math.atan2(tangent[1], tangent[0]) + math.pi / 2)[0] if tall else self.box_or_cylinder()
            normal = np.array([-tangent[1], tangent[0]]) / max(float(np.hypot(*tangent)), 1e-9)
            gap = self.uniform(PATH_CLEARANCE_M + 0.02, NEAR_PATH_M - 0.02)
            side = float(self.rng.choice([-1, 1]))
            # the footprint's extent along the normal: place, measure, shift by the difference once
            centre = path[i] + side * normal * (gap + bounding_radius(ob))
            d = float(np.min(footprint_distance(path, {**ob, "center_m": list(centre)})))
            centre = centre + side * normal * (gap - d)
            if self.place(ob, centre, robot, target, (PATH_CLEARANCE_M, NEAR_PATH_M)):
                return True
        return False

    def free_obstacle(self, robot: list[float], target: list[float]) -> None:
        for _ in range(60):
            if self.place(self.box_or_cylinder(), self.room_point(0.3), robot, target, None):
                return

    def tall(self, facing: float) -> tuple[dict[str, Any], float]:
        """A pillar, or a panel whose wide side faces the direction ``facing``; and its half-depth along it."""
        colour = [int(c) for c in self.rng.integers(30, 230, 3)]
        name = f"occluder{len(self.obstacles)}"
        if self.rng.random() < 0.5:
            size = [_r(self.uniform(0.25, 0.45)), _r(self.uniform(0.8, 2.0)), _r(self.uniform(2.0, 2.4))]
            return {"kind": "box", "center_m": [0.0, 0.0], "size_m": size, "name": name, "color": colour,
                    "yaw_deg": _r(math.degrees(facing) % 360.0)}, 0.5 * size[0]
        size = [_r(self.uniform(0.25, 0.5)), _r(self.uniform(2.0, 2.4))]
        return {"kind": "cylinder", "center_m": [0.0, 0.0], "size_m": size, "name": name, "color": colour}, size[0]

    def occluder(self, robot: list[float], target: list[float], way: list[list[float]], loop: bool) -> None:
        """A tall pillar or panel the target walks behind: inside one of its path's turns (a follower behind it
        loses sight round the corner), else between the robot's start and a later stretch of the path, else
        along the path (seen from an angle, the target passes behind it)."""
        corners = list(range(len(way))) if loop and len(way) > 2 else list(range(1, len(way) - 1))
        for i in self.rng.permutation(corners):
            w = np.asarray(way[i], float)
            a = w - np.asarray(way[i - 1], float)
            b = np.asarray(way[(i + 1) % len(way)], float) - w
            a, b = a / np.hypot(*a), b / np.hypot(*b)
            inward = b - a
            half_angle = 0.5 * math.acos(float(np.clip(-a @ b, -1.0, 1.0)))  # half the angle between the legs
            if np.hypot(*inward) < 0.3 or half_angle < math.radians(20):
                continue
            inward /= np.hypot(*inward)
            for _ in range(8):
                ob, half = self.tall(math.atan2(inward[1], inward[0]))
                depth = (PATH_CLEARANCE_M + self.uniform(0.1, 0.5)) / math.sin(half_angle) + half
                if self.place(ob, w + inward * depth, robot, target, (PATH_CLEARANCE_M, math.inf)):
                    return
        path = self.actor_paths[0]
        to_robot = np.asarray(robot[:2]) - path
        dist = np.hypot(*to_robot.T)
        tangent = np.gradient(path, axis=0)
        across = np.abs(np.sum(tangent * to_robot, axis=1)) / np.maximum(np.hypot(*tangent.T) * dist, 1e-9)
        # path points beyond the start, away from the robot, where the robot looks across the path (not along it)
        far = np.flatnonzero((np.hypot(*(path - path[0]).T) > 1.5) & (dist > 1.6) & (across < 0.8))
        for _ in range(100 if len(far) else 0):
            i = int(self.rng.choice(far))
            q, u = path[i], to_robot[i] / dist[i]
            ob, half = self.tall(math.atan2(u[1], u[0]))
            if self.place(ob, q + u * (PATH_CLEARANCE_M + half + self.uniform(0.1, 0.6)), robot, target,
                          (PATH_CLEARANCE_M, math.inf)):
                return
        self.near_path_obstacle(robot, target, tall=True)

    # -- bystanders

    def bystander_path(self, robot: list[float], target: list[float], crossing: bool
                       ) -> tuple[list[list[float]], bool] | None:
        m = 0.6
        for _ in range(80):
            if crossing:  # a line across the robot's view of the target, wall to wall
                f = self.uniform(0.35, 0.75)
                mid = np.asarray(robot[:2]) + f * (np.asarray(target) - np.asarray(robot[:2]))
                base = math.atan2(target[1] - robot[1], target[0] - robot[0]) + math.pi / 2
                h = base + self.uniform(-0.5, 0.5)
                d = np.array([math.cos(h), math.sin(h)])
                span = self.uniform(1.5, 4.0)
                way = [_pt(mid - span * d), _pt(mid + span * d)]
                loop = True
            else:
                way, loop = [_pt(self.room_point(m)) for _ in range(int(self.rng.integers(2, 5)))], True
            if not all(self.inside(p, m) for p in way):
                continue
            pts = path_points(way, loop)
            if len(way) > 1 and min(math.dist(a, b) for a, b in zip(way, way[1:], strict=False)) < 1.0:
                continue
            if np.min(np.hypot(*(pts - np.asarray(robot[:2])).T)) < START_CLEAR_M - 0.2:
                continue
            if np.min(np.hypot(*(pts - np.asarray(target)).T)) < 2 * HUMAN_RADIUS_M + 0.1:
                continue
            if any(np.min(footprint_distance(pts, ob)) < PATH_CLEARANCE_M for ob in self.obstacles):
                continue
            self.actor_paths.append(pts)
            return way, loop
        return None

    def actor(self, kind: str, way: list[list[float]], loop: bool, speed: float) -> dict[str, Any]:
        pause = 0.0 if self.rng.random() < 0.5 else self.uniform(0.5, 3.0)
        delay = 0.0 if self.rng.random() < 0.5 else self.uniform(1.0, 5.0)
        a: dict[str, Any] = {"kind": kind, "speed_mps": _r(speed), "waypoints_m": way, "loop": loop,
                             "pause_s": _r(pause), "start_delay_s": _r(delay),
                             "color": [int(c) for c in self.rng.integers(20, 235, 3)]}
        if kind == "human":
            a["height_m"] = _r(self.uniform(1.55, 1.95))
            if pause > 0 and self.rng.random() < 0.5:
                a["pause_turn_deg"] = [_r(self.uniform(-45, 45)) for _ in way]
        return a


def _code(family: str) -> int:
    return zlib.crc32(family.encode())


def scenario_rng(family: str, seed: int, k: int) -> np.random.Generator:
    """Scenario ``k``'s generator: a child of ``seed`` keyed by the family and ``k`` alone (not by ``n``)."""
    return np.random.default_rng(np.random.SeedSequence(int(seed), spawn_key=(_code(family), int(k))))


def generate_one(family: str, seed: int, k: int) -> dict[str, Any]:
    """Scenario ``k`` of ``(family, seed)`` as a raw scenario dict (what the TOML parses to)."""
    if family not in SPECS:
        raise ValueError(f"unknown family {family!r} (families: {', '.join(FAMILIES)})")
    spec = SPECS[family]
    rng = scenario_rng(family, seed, k)
    for _ in range(50):
        d = _Draw(family, spec, rng)
        kind = str(rng.choice(spec.kinds))
        speed = d.uniform(*(spec.speed_human if kind == "human" else spec.speed_robot))
        shape = str(rng.choice(spec.shapes))
        way, loop = d.path(shape)
        d.actor_paths.append(path_points(way, loop))
        robot = d.robot_start(way[0], d.actor_paths[0])
        if robot is not None:
            break
    else:
        raise RuntimeError(f"{family} scenario {k} of seed {seed}: no start pose fits")
    target = d.actor(kind, way, loop, speed)
    n_by = d.count(spec.bystanders)
    by_kind = kind if spec.same_class else ("robot" if kind == "human" else "human")
    bystanders = []
    for i in range(n_by):
        got = d.bystander_path(robot, way[0], crossing=(i == 0 or rng.random() < 0.5))
        if got is None:
            continue
        lo, hi = (0.5, 1.3) if by_kind == "human" else (0.2, ROBOT_MAX_SPEED_MPS)
        b = d.actor(by_kind, got[0], got[1], d.uniform(lo, hi))
        bystanders.append({"name": f"bystander{len(bystanders)}", **b})
    for _ in range(d.count(spec.occluders)):
        d.occluder(robot, way[0], way, loop)
    for _ in range(d.count(spec.near)):
        d.near_path_obstacle(robot, way[0])
    for _ in range(d.count(spec.free)):
        d.free_obstacle(robot, way[0])
    near = sum(float(np.min(footprint_distance(d.actor_paths[0], o))) <= NEAR_PATH_M for o in d.obstacles)
    occluders = sum(o.get("name", "").startswith("occluder") for o in d.obstacles)
    world = {
        "size_m": list(d.size), "wall_height_m": _r(d.uniform(2.5, 3.2)), "ambient_c": _r(d.uniform(18, 25)),
        "floor_texture": str(rng.choice(FLOOR_KINDS)), "wall_texture": str(rng.choice(WALL_KINDS)),
        "lighting": {"brightness": _r(d.uniform(0.7, 1.25)), "variation": _r(d.uniform(0.0, 0.3)),
                     "light_azimuth_deg": _r(d.uniform(0, 360)), "light_elevation_deg": _r(d.uniform(30, 75))},
        "obstacles": d.obstacles,
    }
    raw: dict[str, Any] = {
        "name": f"{family}_s{seed}_{k:02d}",
        "description": (f"generated: family {family}, seed {seed}, scenario {k}; a {kind} on a {shape} path at "
                        f"{speed:.2f} m/s, {len(d.obstacles)} obstacles ({near} within {NEAR_PATH_M} m of its path, "
                        f"{occluders} occluders), {len(bystanders)} bystanders ({by_kind})"),
        "seed": int(rng.integers(0, 2**31 - 1)),
        "duration_s": DURATION_S, "dt_s": DT_S, "world": world, "target": target,
        "robots": [{"name": "tracker", "start_pose": robot, "sensors": ["stereo"]}],
    }
    if bystanders:
        raw["bystanders"] = bystanders
    return raw


def generate(family: str, n: int, seed: int) -> list[dict[str, Any]]:
    """``n`` scenarios of ``family`` (raw dicts, TOML-ready); scenario ``k`` depends only on (family, seed, k)."""
    return [generate_one(family, seed, k) for k in range(int(n))]


def family_of(name: str) -> str | None:
    """The family a generated scenario's name says (``open_s7_03`` -> ``open``); None for any other name."""
    head, _, rest = name.partition("_s")
    parts = rest.split("_")
    if head in SPECS and len(parts) == 2 and all(p.isdigit() for p in parts):
        return head
    return None


# -------------------------------------------------------------------------------------------------- TOML


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return "[" + ", ".join(_value(x) for x in v) + "]"


def _scalars(table: dict[str, Any]) -> list[str]:
    return [f"{k} = {_value(v)}" for k, v in table.items() if not isinstance(v, dict)
            and not (isinstance(v, list) and v and isinstance(v[0], dict))]


def to_toml(raw: dict[str, Any]) -> str:
    """The scenario file: a comment naming the family, then the keys (the generator's dicts only: scalars, arrays,
    tables and arrays of tables two levels deep)."""
    family = family_of(raw["name"]) or "?"
    out = [f"# family: {family}. Generated by `target-tracker scenario generate` (sim_fixtures/scenario_families.py);",
           "# regenerate rather than edit.", *_scalars(raw)]

    def table(path: str, t: dict[str, Any], array: bool) -> None:
        out.extend(["", f"[[{path}]]" if array else f"[{path}]", *_scalars(t)])
        for k, v in t.items():
            if isinstance(v, dict):
                table(f"{path}.{k}", v, False)
            elif isinstance(v, list) and v and isinstance(v[0], dict):
                for item in v:
                    table(f"{path}.{k}", item, True)

    for key, v in raw.items():
        if isinstance(v, dict):
            table(key, v, False)
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                table(key, item, True)
    return "\n".join(out) + "\n"


def write(family: str, n: int, seed: int, out_dir: Path) -> list[Path]:
    """Write ``n`` scenario files of ``family`` into ``out_dir``; refuses (ValueError) any that fails validation."""
    from sim_fixtures.validate import problems

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for raw in generate(family, n, seed):
        found = problems(raw)
        if found:
            raise ValueError(f"generated scenario {raw['name']} is invalid: {'; '.join(found)}")
        path = out_dir / f"{raw['name']}.toml"
        path.write_text(to_toml(raw))
        paths.append(path)
    return paths
