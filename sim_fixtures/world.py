"""The simulated world: scripted paths, bodies of people and robots as render primitives, materials, collisions.

Bodies are built from vertical boxes, cylinders and a sphere (see :mod:`sim_fixtures.render`): a
person has two legs that swing with the gait, a torso turned to the walking direction, two arms
that swing against the legs, a neck and a head; a robot is a three-wheel holonomic base
(Robotino-like: round body, bumper, three wheels at 120 degrees, deck) with a mast and a camera head.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from sim_fixtures.render import CEILING, FIRST_FREE_ID, FLOOR, WALL0, Prim
from sim_fixtures.scenario import Obstacle, World
from sim_fixtures.textures import FLOOR_KINDS, WALL_KINDS

HUMAN_RADIUS_M = 0.25
ROBOT_TARGET_RADIUS_M = 0.19
STRIDE_M = 1.3


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class ScriptedPath:
    """Piecewise-linear motion through waypoints at constant speed, pausing at each waypoint, optionally looping."""

    def __init__(self, waypoints, speed: float, loop: bool, pause_s: float = 0.0, start_delay_s: float = 0.0,
                 pause_turn_deg=()):
        """``pause_turn_deg[i]``: how far the actor turns on the spot (degrees, + counter-clockwise) while it stands
        at waypoint ``i`` (before the start delay ends, for waypoint 0); missing entries are 0. People do not stop
        square to the line they walked: this varies the stance a standing target shows the cameras."""
        self.points = [tuple(map(float, w)) for w in waypoints]
        self.speed, self.loop, self.pause, self.delay = float(speed), bool(loop), float(pause_s), float(start_delay_s)
        self.turns = [math.radians(float(a)) for a in pause_turn_deg]
        n = len(self.points)
        pts = self.points + ([self.points[0]] if loop and n > 2 else [])
        self.segments = []  # (start time, travel time, p0, p1, heading, distance before)
        self.ends: list[int] = []  # the waypoint each segment ends at
        t, dist = 0.0, 0.0
        for i, (p0, p1) in enumerate(zip(pts[:-1], pts[1:], strict=True)):
            length = math.dist(p0, p1)
            if length < 1e-9:
                continue
            travel = length / self.speed
            self.segments.append((t, travel, p0, p1, math.atan2(p1[1] - p0[1], p1[0] - p0[0]), dist))
            self.ends.append((i + 1) % n)
            t += travel + self.pause
            dist += length
        self.cycle_s, self.cycle_m = t, dist
        if n == 2 and loop:  # there and back
            back = ScriptedPath(self.points[::-1], speed, False, pause_s)
            for (t0, tr, p0, p1, h, d), end in zip(back.segments, back.ends, strict=True):
                self.segments.append((t0 + self.cycle_s, tr, p0, p1, h, d + self.cycle_m))
                self.ends.append(n - 1 - end)
            self.cycle_s, self.cycle_m = self.cycle_s * 2, self.cycle_m * 2

    def _turn(self, waypoint: int) -> float:
        return self.turns[waypoint] if waypoint < len(self.turns) else 0.0

    def state(self, t: float) -> tuple[float, float, float, float, float]:
        """(x, y, heading, speed, distance travelled) at time t."""
        if not self.segments:
            x, y = self.points[0]
            return x, y, 0.0, 0.0, 0.0
        t = t - self.delay
        if t <= 0:
            x, y = self.points[0]
            heading = self.segments[0][4]
            return x, y, wrap_angle(heading + self._turn(0)) if self.turns else heading, 0.0, 0.0
        laps = 0
        if self.loop and self.cycle_s > 0:
            laps, t = divmod(t, self.cycle_s)
        for (t0, travel, p0, p1, heading, before), end in zip(reversed(self.segments), reversed(self.ends),
                                                              strict=True):
            if t >= t0:
                f = min((t - t0) / travel, 1.0)
                moving = f < 1.0
                x, y = p0[0] + f * (p1[0] - p0[0]), p0[1] + f * (p1[1] - p0[1])
                travelled = laps * self.cycle_m + before + f * math.dist(p0, p1)
                if not moving and self.turns:
                    heading = wrap_angle(heading + self._turn(end))
                return x, y, heading, self.speed if moving else 0.0, travelled
        x, y = self.points[0]
        return x, y, self.segments[0][4], 0.0, 0.0


@dataclass(frozen=True)
class Material:
    texture: str
    rgb: tuple[int, int, int] | None
    temperature_c: float
    thermal_texture_c: float = 0.4  # amplitude of the texture in the thermal image


class MaterialTable:
    """Object ids and their materials; ids are indices into the per-object lookup tables the renderer uses."""

    def __init__(self) -> None:
        self.materials: list[Material] = []
        self.obj_material: list[int] = []
        self.obj_names: list[str] = []

    def add_material(self, m: Material) -> int:
        self.materials.append(m)
        return len(self.materials) - 1

    def add_object(self, name: str, material: int) -> int:
        self.obj_material.append(material)
        self.obj_names.append(name)
        return len(self.obj_material) - 1


HUMAN_PARTS = ("leg_l", "leg_r", "torso", "arm_l", "arm_r", "neck", "head")
# the realistic body's parts (:class:`HumanBodyModel`): per leg a thigh and a shin of two segments each, a shoe
LEG_SEGMENTS = ("thigh_hi", "thigh_lo", "shin_hi", "shin_lo", "shoe")
REALISTIC_PARTS = tuple(f"{seg}_{side}" for side in "lr" for seg in LEG_SEGMENTS) + (
    "hips", "torso", "coat_hem", "arm_l", "arm_r", "hand_l", "hand_r", "neck", "head", "bag")


@dataclass(frozen=True)
class HumanBodyModel:
    """A person who is not two vertical cylinders under a box (the TMF experiment's ``realistic`` profile).

    Shapes (anthropometry of adults, e.g. NASA-STD-3000 / ANSUR II medians scaled to the body height ``h``): the
    thigh is ``thigh_radius_m`` at the hip and tapers to ``knee_radius_m``; the calf is ``calf_radius_m`` and the
    ankle ``ankle_radius_m``; each leg is two segments per bone (the renderer draws vertical cylinders only, so a
    taper is a stack of them). A relaxed standing knee is flexed by ``knee_flex_deg``: the shin leans, so its
    segments sit ``shin length * sin(flex)`` behind the thigh's axis; the feet stand ``stance_half_width_m`` from
    the body's axis and turn out. ``coat``: a coat's hem hangs ``coat_hem_m`` below the hip and its half-widths are
    ``coat_pad_m`` more than the shirt's; ``bag``: a shoulder bag at the hip on one side.

    Temperatures (degC; clothed surfaces sit 2-6 K below the skin below them: ISO 9920, clothing insulation
    0.5-1 clo; skin 33-34 degC on the trunk, 30-31 on the calf, 27-29 on the foot, ISO 9886 / Choi 1997): each
    part's own, so the heat signature varies over the body and the clothes are cooler than the skin.

    Motion: standing people sway (quiet-stance centre-of-mass sway 3-8 mm rms, Winter 1995): a sum of two
    sinusoids of ``sway_m`` amplitude at 0.2-0.5 Hz moves the whole body off its floor mark, and the upper body
    leans ``lean_m`` off the legs' midpoint. ``rng`` draws the person (one draw per scenario seed): the ``*_sd``
    fractions scale the shapes, a coat and a bag come with probabilities ``coat_p`` and ``bag_p``.
    """

    thigh_radius_m: float = 0.080
    knee_radius_m: float = 0.055
    calf_radius_m: float = 0.058
    ankle_radius_m: float = 0.040
    knee_flex_deg: float = 6.0
    stance_half_width_m: float = 0.11
    shape_sd: float = 0.08  # relative spread of the radii between people
    coat_p: float = 0.5
    coat_hem_m: float = 0.22
    coat_pad_m: float = 0.03
    bag_p: float = 0.5
    sway_m: float = 0.006
    lean_m: float = 0.02
    trouser_thigh_c: float = 30.0
    trouser_shin_c: float = 28.5
    shoe_c: float = 25.0
    shirt_c: float = 31.0
    coat_c: float = 26.5
    skin_c: float = 34.5
    hand_c: float = 32.0
    bag_c: float = 24.5
    temp_sd_c: float = 0.8  # spread of each surface's temperature between people

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"HumanBodyModel.{f.name} must be a finite number, got {v!r}")
            if not f.name.endswith("_c") and v < 0:
                raise ValueError(f"HumanBodyModel.{f.name} must be >= 0, got {v!r}")
ROBOT_PARTS = ("body", "bumper", "deck", "wheel0", "wheel1", "wheel2", "mast", "camera")


class Body:
    """A person or robot: its object ids and its primitives at a pose."""

    def __init__(self, kind: str, actor_index: int, table: MaterialTable, rng: np.random.Generator, ambient: float,
                 color: tuple[int, int, int] | None = None, height_m: float = 1.75, name: str = "",
                 model: HumanBodyModel | None = None, model_rng: np.random.Generator | None = None) -> None:
        self.kind, self.actor, self.height = kind, actor_index, height_m
        self.radius = HUMAN_RADIUS_M if kind == "human" else ROBOT_TARGET_RADIUS_M
        self.ids: dict[str, int] = {}
        self.model = model if kind == "human" else None
        if self.model is not None:  # its own draws (model_rng): the scene's other random draws stay as they were
            self._init_realistic(table, rng, model_rng or np.random.default_rng(0), color, name)
        elif kind == "human":
            skin = tuple(int(v) for v in rng.choice([[224, 172, 140], [198, 134, 96], [141, 85, 36], [255, 219, 172]]))
            shirt = color or tuple(int(v) for v in rng.integers(30, 230, 3))
            trousers = tuple(int(v) for v in rng.integers(20, 140, 3))
            mats = {
                "leg": table.add_material(Material("fabric", trousers, 29.0, 0.8)),
                "torso": table.add_material(Material("fabric", shirt, 31.0, 1.0)),
                "arm": table.add_material(Material("fabric", shirt, 32.0, 1.0)),
                "skin": table.add_material(Material("skin", skin, 34.5, 0.3)),
            }
            part_mat = {"leg_l": "leg", "leg_r": "leg", "torso": "torso", "arm_l": "arm", "arm_r": "arm",
                        "neck": "skin", "head": "skin"}
            for part in HUMAN_PARTS:
                self.ids[part] = table.add_object(f"{name}.{part}", mats[part_mat[part]])
        else:
            body_rgb = color or tuple(int(v) for v in rng.integers(60, 240, 3))
            mats = {
                "body": table.add_material(Material("plastic", body_rgb, ambient + 5.0, 0.5)),
                "bumper": table.add_material(Material("rubber", (40, 40, 45), ambient + 4.0, 0.3)),
                "deck": table.add_material(Material("plastic", (200, 200, 205), ambient + 6.0, 0.3)),
                "wheel": table.add_material(Material("rubber", (25, 25, 25), 42.0, 1.5)),  # warm motors
                "mast": table.add_material(Material("metal", (170, 170, 175), ambient + 3.0, 0.2)),
                "camera": table.add_material(Material("plastic", (30, 30, 35), 36.0, 0.5)),
            }
            for part in ROBOT_PARTS:
                key = "wheel" if part.startswith("wheel") else part
                self.ids[part] = table.add_object(f"{name}.{part}", mats[key])

    @property
    def id_range(self) -> tuple[int, int]:
        ids = list(self.ids.values())
        return min(ids), max(ids) + 1

    def prims(self, x: float, y: float, heading: float, travelled: float = 0.0, moving: bool = False,
              t: float = 0.0) -> list[Prim]:
        if self.model is not None:
            return self._realistic_human(x, y, heading, travelled, moving, t)
        if self.kind == "human":
            return self._human(x, y, heading, travelled, moving)
        return self._robot(x, y, heading)

    def _init_realistic(self, table: MaterialTable, rng: np.random.Generator, draw: np.random.Generator,
                        color: tuple[int, int, int] | None, name: str) -> None:
        m = self.model
        assert m is not None
        skin = tuple(int(v) for v in rng.choice([[224, 172, 140], [198, 134, 96], [141, 85, 36], [255, 219, 172]]))
        shirt = color or tuple(int(v) for v in rng.integers(30, 230, 3))
        trousers = tuple(int(v) for v in rng.integers(20, 140, 3))
        self.coat = bool(draw.random() < m.coat_p)
        self.bag = bool(draw.random() < m.bag_p)
        self.bag_side = 1.0 if draw.random() < 0.5 else -1.0
        self.shape = 1.0 + m.shape_sd * np.clip(draw.normal(0.0, 1.0, 5), -2.0, 2.0)
        self.sway_phase = draw.uniform(0.0, 2 * math.pi, 2)
        self.sway_hz = draw.uniform(0.2, 0.5, 2)
        self.lean = m.lean_m * np.clip(draw.normal(0.0, 1.0, 2), -2.0, 2.0)

        def temp(c: float) -> float:
            return float(c + m.temp_sd_c * np.clip(draw.normal(), -2.0, 2.0))

        upper_c = m.coat_c if self.coat else m.shirt_c
        mats = {
            "thigh": table.add_material(Material("fabric", trousers, temp(m.trouser_thigh_c), 0.8)),
            "shin": table.add_material(Material("fabric", trousers, temp(m.trouser_shin_c), 0.8)),
            "shoe": table.add_material(Material("rubber", (30, 30, 30), temp(m.shoe_c), 0.4)),
            "torso": table.add_material(Material("fabric", shirt, temp(upper_c), 1.0)),
            "hem": table.add_material(Material("fabric", shirt, temp(upper_c - 1.0), 1.0)),
            "arm": table.add_material(Material("fabric", shirt, temp(upper_c + 0.5), 1.0)),
            "skin": table.add_material(Material("skin", skin, temp(m.skin_c), 0.3)),
            "hand": table.add_material(Material("skin", skin, temp(m.hand_c), 0.3)),
            "bag": table.add_material(Material("fabric", (60, 50, 40), temp(m.bag_c), 0.6)),
        }
        of = {"thigh_hi": "thigh", "thigh_lo": "thigh", "shin_hi": "shin", "shin_lo": "shin", "shoe": "shoe",
              "hips": "thigh", "torso": "torso", "coat_hem": "hem", "arm": "arm", "hand": "hand", "neck": "skin",
              "head": "skin", "bag": "bag"}
        for part in REALISTIC_PARTS:
            key = part[:-2] if part[-2:] in ("_l", "_r") else part
            self.ids[part] = table.add_object(f"{name}.{part}", mats[of[key]])

    def _realistic_human(self, x, y, heading, travelled, moving, t: float) -> list[Prim]:
        """:class:`HumanBodyModel`'s person: tapered, bent legs, hips, a torso (a coat), arms with hands, a bag."""
        m = self.model
        assert m is not None
        s = self.height / 1.75
        h = self.height
        c, sn = math.cos(heading), math.sin(heading)
        swing = 0.16 * s * math.sin(2 * math.pi * travelled / STRIDE_M) if moving else 0.0
        sway = [m.sway_m * math.sin(2 * math.pi * f * t + p) for f, p in zip(self.sway_hz, self.sway_phase,
                                                                               strict=True)]
        x, y = x + sway[0], y + sway[1]  # the whole body sways off its floor mark

        def at(fwd: float, left: float) -> tuple[float, float]:
            return x + c * fwd - sn * left, y + sn * fwd + c * left

        a, ids, k = self.actor, self.ids, self.shape
        knee, hip, shoulder = 0.285 * h, 0.50 * h, 0.82 * h
        flex = math.sin(math.radians(m.knee_flex_deg))
        back = flex * knee  # the shin leans back from the knee to the ankle
        prims: list[Prim] = []
        for side, sgn, ph in (("l", 1.0, 1.0), ("r", -1.0, -1.0)):
            fwd = ph * swing
            lat = sgn * m.stance_half_width_m * s
            thigh_w, knee_w, calf_w, ankle_w = (m.thigh_radius_m * s * k[0], m.knee_radius_m * s * k[1],
                                                m.calf_radius_m * s * k[2], m.ankle_radius_m * s * k[3])
            prims += [
                Prim("cyl", *at(fwd, lat * 0.95), 0.5 * (knee + hip), hip, thigh_w, obj=ids[f"thigh_hi_{side}"],
                     actor=a),
                Prim("cyl", *at(fwd, lat * 0.97), knee, 0.5 * (knee + hip), 0.5 * (thigh_w + knee_w),
                     obj=ids[f"thigh_lo_{side}"], actor=a),
                Prim("cyl", *at(fwd - 0.3 * back, lat), 0.5 * knee, knee, calf_w, obj=ids[f"shin_hi_{side}"], actor=a),
                Prim("cyl", *at(fwd - 0.8 * back, lat), 0.06 * s, 0.5 * knee, ankle_w, obj=ids[f"shin_lo_{side}"],
                     actor=a),
                Prim("box", *at(fwd - 0.8 * back + 0.05 * s, lat * 1.05), 0.0, 0.06 * s, 0.13 * s, 0.045 * s,
                     heading + sgn * 0.2, obj=ids[f"shoe_{side}"], actor=a),
            ]
        lx, ly = at(self.lean[0], self.lean[1])  # the upper body leans off the legs' midpoint
        half_d, half_w = 0.11 * s * k[4], 0.19 * s * k[4]
        pad = m.coat_pad_m if self.coat else 0.0
        prims.append(Prim("box", x, y, hip - 0.06 * s, hip + 0.04 * s, 0.10 * s, 0.17 * s, heading, obj=ids["hips"],
                          actor=a))
        prims.append(Prim("box", lx, ly, hip - 0.04, shoulder, half_d + pad, half_w + pad, heading, obj=ids["torso"],
                          actor=a))
        if self.coat:  # the hem hangs over the thighs
            prims.append(Prim("box", lx, ly, hip - m.coat_hem_m, hip - 0.04, half_d + pad, half_w + pad, heading,
                              obj=ids["coat_hem"], actor=a))
        for side, sgn in (("l", 1.0), ("r", -1.0)):
            ax, ay = at(self.lean[0] - sgn * 0.8 * swing, self.lean[1] + sgn * (half_w + pad + 0.05 * s))
            prims.append(Prim("cyl", ax, ay, hip - 0.02, shoulder, 0.045 * s, obj=ids[f"arm_{side}"], actor=a))
            hx, hy = at(self.lean[0] - sgn * 0.8 * swing + 0.02, self.lean[1] + sgn * (half_w + pad + 0.05 * s))
            prims.append(Prim("sphere", hx, hy, hip - 0.13 * s, hip - 0.02, 0.045 * s, obj=ids[f"hand_{side}"],
                              actor=a))
        if self.bag:
            bx, by = at(self.lean[0] - 0.02, self.lean[1] + self.bag_side * (half_w + pad + 0.07 * s))
            prims.append(Prim("box", bx, by, hip - 0.12 * s, hip + 0.14 * s, 0.13 * s, 0.05 * s, heading,
                              obj=ids["bag"], actor=a))
        head_r = 0.105 * s
        nx, ny = at(self.lean[0] * 1.2, self.lean[1] * 1.2)
        prims.append(Prim("cyl", nx, ny, shoulder - 0.01, shoulder + 0.06 * s, 0.05 * s, obj=ids["neck"], actor=a))
        hx, hy = at(self.lean[0] * 1.3 + 0.01, self.lean[1] * 1.3)
        prims.append(Prim("sphere", hx, hy, h - 2 * head_r, h, head_r, obj=ids["head"], actor=a))
        return prims

    def _human(self, x, y, heading, travelled, moving) -> list[Prim]:
        s = self.height / 1.75
        c, sn = math.cos(heading), math.sin(heading)
        swing = 0.16 * s * math.sin(2 * math.pi * travelled / STRIDE_M) if moving else 0.0

        def at(fwd: float, left: float) -> tuple[float, float]:
            return x + c * fwd - sn * left, y + sn * fwd + c * left

        a, ids = self.actor, self.ids
        hip, shoulder = 0.50 * self.height, 0.82 * self.height
        lx, ly = at(swing, 0.10 * s)
        rx, ry = at(-swing, -0.10 * s)
        alx, aly = at(-0.8 * swing, 0.235 * s)
        arx, ary = at(0.8 * swing, -0.235 * s)
        hx, hy = at(0.01, 0.0)
        head_r = 0.105 * s
        return [
            Prim("cyl", lx, ly, 0.0, hip, 0.065 * s, obj=ids["leg_l"], actor=a),
            Prim("cyl", rx, ry, 0.0, hip, 0.065 * s, obj=ids["leg_r"], actor=a),
            Prim("box", x, y, hip - 0.04, shoulder, 0.11 * s, 0.19 * s, heading, obj=ids["torso"], actor=a),
            Prim("cyl", alx, aly, hip - 0.02, shoulder, 0.045 * s, obj=ids["arm_l"], actor=a),
            Prim("cyl", arx, ary, hip - 0.02, shoulder, 0.045 * s, obj=ids["arm_r"], actor=a),
            Prim("cyl", x, y, shoulder - 0.01, shoulder + 0.06 * s, 0.05 * s, obj=ids["neck"], actor=a),
            Prim("sphere", hx, hy, self.height - 2 * head_r, self.height, head_r, obj=ids["head"], actor=a),
        ]

    def _robot(self, x, y, heading) -> list[Prim]:
        a, ids = self.actor, self.ids
        prims = [
            Prim("cyl", x, y, 0.04, 0.21, 0.185, obj=ids["body"], actor=a),
            Prim("cyl", x, y, 0.03, 0.08, 0.19, obj=ids["bumper"], actor=a),
            Prim("cyl", x, y, 0.21, 0.235, 0.17, obj=ids["deck"], actor=a),
        ]
        for i in range(3):
            ang = heading + math.pi / 3 + i * 2 * math.pi / 3
            wx, wy = x + 0.15 * math.cos(ang), y + 0.15 * math.sin(ang)
            prims.append(Prim("box", wx, wy, 0.0, 0.08, 0.02, 0.045, ang, obj=ids[f"wheel{i}"], actor=a))
        mx, my = x - 0.06 * math.cos(heading), y - 0.06 * math.sin(heading)
        prims.append(Prim("cyl", mx, my, 0.235, 0.42, 0.018, obj=ids["mast"], actor=a))
        prims.append(Prim("box", mx, my, 0.42, 0.46, 0.025, 0.09, heading, obj=ids["camera"], actor=a))
        return prims


def build_world_materials(world: World, rng: np.random.Generator) -> tuple[MaterialTable, list[Prim]]:
    """Floor, ceiling, walls and static obstacles, with ids FLOOR, CEILING, WALL0..WALL0+3, then obstacles."""
    table = MaterialTable()
    amb = world.ambient_c
    floor_kind = world.floor_texture or str(rng.choice(FLOOR_KINDS))
    wall_kind = world.wall_texture or str(rng.choice(WALL_KINDS))
    floor = table.add_material(Material(floor_kind, None, amb - 1.5, 0.4))
    ceiling = table.add_material(Material("plaster", (235, 235, 230), amb + 1.0, 0.2))
    wall = table.add_material(Material(wall_kind, None, amb, 0.5))
    assert table.add_object("floor", floor) == FLOOR
    assert table.add_object("ceiling", ceiling) == CEILING
    for i in range(4):
        assert table.add_object(f"wall{i}", wall) == WALL0 + i
    prims = []
    for i, ob in enumerate(world.obstacles):
        kind = "cardboard" if ob.kind == "box" and ob.color is None and rng.random() < 0.5 else (
            str(rng.choice(["plastic", "metal", "panels"])))
        temp = amb if ob.temperature_c is None else ob.temperature_c
        amp = 2.0 if ob.temperature_c is not None and ob.temperature_c > amb + 5 else 0.4
        mat = table.add_material(Material(kind, ob.color, temp, amp))
        oid = table.add_object(ob.name or f"obstacle{i}", mat)
        prims.append(obstacle_prim(ob, oid))
    assert len(table.obj_material) == FIRST_FREE_ID + len(world.obstacles)
    return table, prims


def obstacle_prim(ob: Obstacle, obj: int) -> Prim:
    x, y = ob.center_m
    if ob.kind == "box":
        sx, sy, sz = ob.size_m
        return Prim("box", x, y, 0.0, sz, sx / 2, sy / 2, math.radians(ob.yaw_deg), obj=obj)
    radius, height = ob.size_m
    return Prim("cyl", x, y, 0.0, height, radius, obj=obj)


def obstacle_penetration(x: float, y: float, r: float, ob: Obstacle) -> float:
    """How deep a circle (robot footprint) reaches into an obstacle's footprint; <= 0 means clear."""
    cx, cy = ob.center_m
    if ob.kind == "cylinder":
        return r + ob.size_m[0] - math.hypot(x - cx, y - cy)
    yaw = math.radians(ob.yaw_deg)
    c, s = math.cos(yaw), math.sin(yaw)
    lx, ly = c * (x - cx) + s * (y - cy), -s * (x - cx) + c * (y - cy)
    qx, qy = abs(lx) - ob.size_m[0] / 2, abs(ly) - ob.size_m[1] / 2
    outside = math.hypot(max(qx, 0.0), max(qy, 0.0))
    inside = min(max(qx, qy), 0.0)  # negative distance to the nearest side when the centre is inside
    return r - (outside + inside)


def wall_penetration(x: float, y: float, r: float, size: tuple[float, float]) -> float:
    return max(r - x, r - y, x + r - size[0], y + r - size[1])


def circle_hits_obstacle(x: float, y: float, r: float, ob: Obstacle) -> bool:
    return obstacle_penetration(x, y, r, ob) > 0


def circle_hits_walls(x: float, y: float, r: float, size: tuple[float, float]) -> bool:
    return wall_penetration(x, y, r, size) > 0
