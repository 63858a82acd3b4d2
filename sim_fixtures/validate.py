"""Check a raw scenario dict (parsed TOML) and list every problem, one human-readable line each.

:func:`problems` never raises, whatever it is given; :func:`sim_fixtures.scenario.scenario_from_dict`
refuses a scenario for which it returns anything. Each line starts with the dotted key path of the
offending value, e.g.::

    duration_s: must be > 0 (got -3)
    world.obstacles[1].colour: unknown key (did you mean 'color'?)
    target.waypoints_m[2]: [9.5, 1.0] is outside the world [0, 8] x [0, 6]
    robots[0].start_pose: robot 'tracker' starts inside obstacle 0 (box at [3.0, 3.0]) ...

The known keys of each table come from the fields of the matching dataclass in
:mod:`sim_fixtures.scenario`, so a new field is a known key at once; ``_CHECKS`` below holds the
expected type and range of the fields that have one (new fields fall back to their annotation).
A subtree whose type is wrong is reported once and not descended into.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Callable
from dataclasses import MISSING, fields
from pathlib import Path
from typing import Any

from sim_fixtures.scenario import (
    CAMERA_DEFAULTS,
    CAMERA_KINDS,
    SENSOR_KINDS,
    Actor,
    CameraSpec,
    LaserSpec,
    Lighting,
    Obstacle,
    RobotNoise,
    RobotSpec,
    Scenario,
    World,
)
from sim_fixtures.textures import FLOOR_KINDS, WALL_KINDS  # noqa: E402

Check = Callable[[Any, str], list[str]]

FLOOR_TEXTURES = ("", *FLOOR_KINDS)  # "" lets the seed choose
WALL_TEXTURES = ("", *WALL_KINDS)
OBSTACLE_KINDS = ("box", "cylinder")
ACTOR_KINDS = ("robot", "human")
_EPS = 1e-9

# ----------------------------------------------------------------------------------------- formatting


MAX_TICKS = 10_000_000  # 185 h at 15 Hz: more is a typo in dt_s, not a scenario
MAX_CAMERA_SIDE_PX = 8192  # an 8K sensor's width: a 100000-pixel camera would ask numpy for tens of GiB


def _g(v: Any) -> str:
    """A number as the TOML author wrote it (ints stay ints)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(v)
    return _short(v)


def _b(v: float) -> str:
    """A bound or a computed quantity, compactly."""
    return f"{float(v):.4g}"


def _pt(seq: Any) -> str:
    return "[" + ", ".join(repr(float(c)) for c in seq) + "]"


def _short(v: Any, limit: int = 40) -> str:
    s = repr(v)
    return s if len(s) <= limit else s[: limit - 3] + "..."


def _given(v: Any) -> str:
    """What the author wrote, in TOML terms, for 'expected X, got Y'."""
    if v is None:
        return "nothing (None)"
    if isinstance(v, bool):
        return f"a boolean ({_g(v)})"
    if isinstance(v, int):
        return f"an integer ({v})"
    if isinstance(v, float):
        return f"a float ({v!r})"
    if isinstance(v, str):
        return f"a string ({_short(v)})"
    if isinstance(v, (list, tuple)):
        return f"an array of {len(v)} item{'s' if len(v) != 1 else ''} ({_short(list(v))})"
    if isinstance(v, dict):
        if not v:
            return "an empty table"
        return f"a table (keys: {', '.join(map(str, list(v)[:6]))}{', ...' if len(v) > 6 else ''})"
    return f"a {type(v).__name__} ({_short(v)})"


def _join(path: str, key: Any) -> str:
    return f"{path}.{key}" if path else str(key)


def _suggest(key: Any, known: list[str]) -> str:
    close = difflib.get_close_matches(str(key), known, n=1, cutoff=0.6)
    if close:
        return f" (did you mean '{close[0]}'?)"
    return f" (known keys here: {', '.join(known)})"


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_list(v: Any) -> bool:
    return isinstance(v, (list, tuple))


# ------------------------------------------------------------------------------------ value checkers


def _any(v: Any, path: str) -> list[str]:
    return []


def _num(*, gt: float | None = None, ge: float | None = None, lt: float | None = None, le: float | None = None,
         integer: bool = False, unit: str = "", note: str = "") -> Check:
    u = f" {unit}" if unit else ""
    n = f"; {note}" if note else ""

    def check(v: Any, path: str) -> list[str]:
        if integer and not _is_int(v):
            return [f"{path}: expected an integer, got {_given(v)}"]
        if not _is_num(v):
            return [f"{path}: expected a number, got {_given(v)}"]
        if isinstance(v, float) and not math.isfinite(v):
            return [f"{path}: must be a finite number (got {_g(v)})"]
        if abs(v) > 1e12 and not integer:
            return [f"{path}: {_short(v, 30)} is implausibly large{u}"]
        lo = gt if gt is not None else ge
        hi = lt if lt is not None else le
        lo_ok = lo is None or (v > lo if gt is not None else v >= lo)
        hi_ok = hi is None or (v < hi if lt is not None else v <= hi)
        if lo_ok and hi_ok:
            return []
        if lo is not None and hi is not None:
            if gt is None and lt is None:
                return [f"{path}: must be between {_g(lo)} and {_g(hi)}{u} (got {_g(v)}){n}"]
            rel = f"{'>' if gt is not None else '>='} {_g(lo)} and {'<' if lt is not None else '<='} {_g(hi)}"
            return [f"{path}: must be {rel}{u} (got {_g(v)}){n}"]
        if not lo_ok:
            return [f"{path}: must be {'>' if gt is not None else '>='} {_g(lo)}{u} (got {_g(v)}){n}"]
        return [f"{path}: must be {'<' if lt is not None else '<='} {_g(hi)}{u} (got {_g(v)}){n}"]

    return check


def _str(choices: tuple[str, ...] | None = None, *, what: str = "value", nonempty: bool = False) -> Check:
    def check(v: Any, path: str) -> list[str]:
        if not isinstance(v, str):
            return [f"{path}: expected a string, got {_given(v)}"]
        if nonempty and not v.strip():
            return [f"{path}: must not be empty"]
        if choices is not None and v not in choices:
            shown = ", ".join(repr(c) for c in choices)
            close = difflib.get_close_matches(v, [c for c in choices if c], n=1, cutoff=0.6)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            return [f"{path}: unknown {what} {v!r} (allowed: {shown}{hint})"]
        return []

    return check


def _bool(v: Any, path: str) -> list[str]:
    return [] if isinstance(v, bool) else [f"{path}: expected true or false, got {_given(v)}"]


def _vec(n: int, label: str, elem: Check | None = None, what: str = "numbers") -> Check:
    elem = elem or _num()

    def check(v: Any, path: str) -> list[str]:
        if not _is_list(v) or len(v) != n:
            return [f"{path}: expected {label} ({n} {what}), got {_given(v)}"]
        out: list[str] = []
        for i, x in enumerate(v):
            out += elem(x, f"{path}[{i}]")
        return out

    return check


_POS = _num(gt=0)
_NONNEG = _num(ge=0)
_rgb = _vec(3, "[r, g, b]", _num(ge=0, le=255, integer=True), "integers 0-255")
_xy = _vec(2, "[x, y] in metres")

_ANNOTATION_CHECKS: dict[str, Check] = {
    "float": _num(),
    "float | None": _num(),
    "int": _num(integer=True),
    "bool": _bool,
    "str": _str(),
    "tuple[float, float]": _vec(2, "a pair"),
    "tuple[float, float, float]": _vec(3, "a triple"),
    "tuple[int, int, int] | None": _rgb,
}


def _table(v: Any, path: str, schema: dict[str, Check], required: list[str], what: str, out: list[str],
           hints: dict[str, str] | None = None) -> bool:
    """Check a table's keys and values; False (after one line) when ``v`` is not a table at all."""
    if not isinstance(v, dict):
        out.append(f"{path or 'scenario'}: expected {what}, got {_given(v)}")
        return False
    known = list(schema)
    for k, x in v.items():
        kp = _join(path, k)
        if k not in schema:
            out.append(f"{kp}: unknown key{_suggest(k, known)}")
            continue
        out += schema[k](x, kp)
    for k in required:
        if k not in v:
            hint = (hints or {}).get(k)
            out.append(f"{_join(path, k)}: missing required key" + (f" ({hint})" if hint else ""))
    return True


def _schema(cls: type, checks: dict[str, Check], drop: tuple[str, ...] = (), extra: dict[str, Check] | None = None,
            all_optional: bool = False) -> tuple[dict[str, Check], list[str]]:
    """Known keys = the dataclass fields (minus ``drop``, plus ``extra``); required = fields without default."""
    schema: dict[str, Check] = {}
    required: list[str] = []
    for f in fields(cls):
        if f.name in drop:
            continue
        schema[f.name] = checks.get(f.name) or _ANNOTATION_CHECKS.get(str(f.type), _any)
        if not all_optional and f.default is MISSING and f.default_factory is MISSING:
            required.append(f.name)
    schema.update(extra or {})
    return schema, required


def _array_of(item: Check, what: str, min_items: int = 0) -> Check:
    def check(v: Any, path: str) -> list[str]:
        if not _is_list(v):
            return [f"{path}: expected an array of {what}, got {_given(v)}"]
        if len(v) < min_items:
            return [f"{path}: needs at least {min_items} of {what} (got an empty array)"]
        out: list[str] = []
        for i, x in enumerate(v):
            out += item(x, f"{path}[{i}]")
        return out

    return check


# ---------------------------------------------------------------------------------------- sub-tables

_HINTS = {
    "name": "a string",
    "seed": "an integer",
    "duration_s": "simulated time in seconds",
    "dt_s": "simulation time step in seconds",
    "world": "a [world] table with at least size_m",
    "target": "a [target] table with kind and waypoints_m",
    "robots": "at least one [[robots]] table",
    "size_m": "room size [sx, sy] in metres",
    "kind": "the kind of thing this is",
    "center_m": "[x, y] in metres",
    "waypoints_m": "an array of [x, y] points in metres",
    "start_pose": "[x, y, theta] in metres and radians",
}
_OBST_HINTS = {**_HINTS, "kind": "'box' or 'cylinder'", "size_m": "box: [sx, sy, sz]; cylinder: [radius, height]"}
_ACTOR_HINTS = {**_HINTS, "kind": "'robot' or 'human'"}

_LIGHTING, _ = _schema(Lighting, {
    "brightness": _num(gt=0), "variation": _NONNEG,
    "light_azimuth_deg": _num(), "light_elevation_deg": _num(ge=-90, le=90, unit="deg"),
}, all_optional=True)

_OBSTACLE, _OBSTACLE_REQ = _schema(Obstacle, {
    "kind": _str(OBSTACLE_KINDS, what="obstacle kind"), "center_m": _xy, "size_m": _any,  # size checked per kind
    "yaw_deg": _num(), "color": _rgb, "temperature_c": _num(gt=-273.15, unit="degC"), "name": _str(),
})


def _check_obstacle(v: Any, path: str) -> list[str]:
    out: list[str] = []
    if not _table(v, path, _OBSTACLE, _OBSTACLE_REQ, "a table with kind, center_m and size_m", out, _OBST_HINTS):
        return out
    if "size_m" in v:
        sp = _join(path, "size_m")
        kind = v.get("kind")
        if kind == "box":
            out += _vec(3, "box size [sx, sy, sz] in metres", _POS)(v["size_m"], sp)
        elif kind == "cylinder":
            out += _vec(2, "cylinder size [radius, height] in metres", _POS)(v["size_m"], sp)
        elif not _is_list(v["size_m"]):
            out.append(f"{sp}: expected an array of sizes in metres, got {_given(v['size_m'])}")
        else:
            for i, x in enumerate(v["size_m"]):
                out += _POS(x, f"{sp}[{i}]")
    return out


_WORLD, _WORLD_REQ = _schema(World, {
    "size_m": _vec(2, "room size [sx, sy] in metres", _POS),
    "wall_height_m": _POS,
    "ambient_c": _num(gt=-273.15, unit="degC"),
    "floor_texture": _str(FLOOR_TEXTURES, what="floor texture"),
    "wall_texture": _str(WALL_TEXTURES, what="wall texture"),
    "lighting": lambda v, p: _sub(v, p, _LIGHTING, [], "a [world.lighting] table"),
    "obstacles": _array_of(_check_obstacle, "obstacle tables ([[world.obstacles]])"),
})


def _sub(v: Any, path: str, schema: dict[str, Check], required: list[str], what: str) -> list[str]:
    out: list[str] = []
    _table(v, path, schema, required, what, out, _HINTS)
    return out


def _check_world(v: Any, path: str) -> list[str]:
    return _sub(v, path, _WORLD, _WORLD_REQ, "a [world] table")


_ACTOR, _ACTOR_REQ = _schema(Actor, {
    "kind": _str(ACTOR_KINDS, what="actor kind"),
    "waypoints_m": _array_of(_xy, "[x, y] waypoints in metres", min_items=1),
    "speed_mps": _POS, "loop": _bool, "pause_s": _NONNEG, "start_delay_s": _NONNEG,
    "height_m": _num(ge=0.5, le=2.5, unit="m"), "color": _rgb, "name": _str(),
    "pause_turn_deg": _array_of(_num(ge=-180, le=180, unit="deg"), "turns in degrees, one per waypoint"),
})


def _check_actor(v: Any, path: str) -> list[str]:
    out: list[str] = []
    _table(v, path, _ACTOR, _ACTOR_REQ, "a table with kind and waypoints_m", out, _ACTOR_HINTS)
    return out


def _camera_check(kind: str) -> Check:
    pinhole = kind != "omni_ir"
    pair = kind in ("stereo", "stereo_ir")
    schema, _ = _schema(CameraSpec, {
        "width": _num(gt=0, le=MAX_CAMERA_SIDE_PX, integer=True, unit="px"),
        "height": _num(gt=0, le=MAX_CAMERA_SIDE_PX, integer=True, unit="px"),
        "hfov_deg": _num(gt=0, lt=180, unit="deg", note="a pinhole camera cannot see 180 deg or more") if pinhole
        else _num(gt=0, le=360, unit="deg"),
        "mount_m": _vec(3, "mount position [x, y, z] in the body frame, metres"),
        "yaw_deg": _num(),
        "baseline_m": _num(gt=0, unit="m", note="a stereo pair needs two separated cameras") if pair else _NONNEG,
        "max_range_m": _POS, "min_range_m": _NONNEG, "disparity_noise_px": _NONNEG, "noise_std": _NONNEG,
        "motion_blur": _bool, "xi": _NONNEG,
        "column_supersample": _num(ge=1, le=16, integer=True),
        "elevation_deg": _vec(2, "[inner, outer] elevation in degrees", _num(ge=-90, le=90, unit="deg")),
        "temp_range_c": _vec(2, "[coldest, hottest] temperature in degC of grey levels 0 and 255",
                             _num(gt=-273.15, unit="degC")),
    }, all_optional=True)
    default = CAMERA_DEFAULTS[kind]

    def check(v: Any, path: str) -> list[str]:
        out: list[str] = []
        if not _table(v, path, schema, [], f"a table of {kind} camera settings", out):
            return out
        lo = v.get("min_range_m", default.min_range_m)
        hi = v.get("max_range_m", default.max_range_m)
        if ("min_range_m" in v or "max_range_m" in v) and not _NONNEG(lo, "") and not _POS(hi, "") and lo >= hi:
            out.append(f"{path}: min_range_m ({_g(lo)}) must be below max_range_m ({_g(hi)})")
        el = v.get("elevation_deg")
        if el is not None and not schema["elevation_deg"](el, "") and el[0] >= el[1]:
            out.append(f"{_join(path, 'elevation_deg')}: inner edge ({_g(el[0])} deg) must be below "
                       f"the outer edge ({_g(el[1])} deg)")
        tr = v.get("temp_range_c")
        if tr is not None and not schema["temp_range_c"](tr, "") and tr[0] >= tr[1]:
            out.append(f"{_join(path, 'temp_range_c')}: the coldest temperature ({_g(tr[0])} degC) must be below "
                       f"the hottest ({_g(tr[1])} degC)")
        ss = v.get("column_supersample")
        if kind in ("stereo", "rgb") and ss not in (None, 1) and not schema["column_supersample"](ss, ""):
            out.append(f"{_join(path, 'column_supersample')}: supersampling is for thermal and omni cameras; "
                       f"'{kind}' renders one sample per column (leave it out or set 1)")
        return out

    return check


_LASER, _ = _schema(LaserSpec, {
    "fov_deg": _num(gt=0, le=360, unit="deg"), "resolution_deg": _num(gt=0, le=10, unit="deg"),
    "min_range_m": _NONNEG, "max_range_m": _POS, "range_noise_m": _NONNEG, "rate_hz": _num(gt=0, unit="Hz"),
    "mount_m": _vec(3, "mount position [x, y, z] in the body frame, metres"), "yaw_deg": _num(),
}, all_optional=True)
_LASER_DEFAULT = LaserSpec()


def _check_laser(v: Any, path: str) -> list[str]:
    out: list[str] = []
    if not _table(v, path, _LASER, [], "a table of laser settings", out):
        return out
    lo = v.get("min_range_m", _LASER_DEFAULT.min_range_m)
    hi = v.get("max_range_m", _LASER_DEFAULT.max_range_m)
    if not _NONNEG(lo, "") and not _POS(hi, "") and lo >= hi:
        out.append(f"{path}: min_range_m ({_g(lo)}) must be below max_range_m ({_g(hi)})")
    fov, res = v.get("fov_deg", _LASER_DEFAULT.fov_deg), v.get("resolution_deg", _LASER_DEFAULT.resolution_deg)
    if not _LASER["fov_deg"](fov, "") and not _LASER["resolution_deg"](res, "") and fov / res > 20000:
        out.append(f"{path}: {_g(fov)} deg in steps of {_g(res)} deg is {fov / res:.0f} beams; at most 20000")
    return out


def _check_robot_waypoint(v: Any, path: str) -> list[str]:
    if not _is_list(v) or len(v) not in (2, 3):
        return [f"{path}: expected a waypoint [x, y] or [x, y, theta] (metres, radians), got {_given(v)}"]
    out: list[str] = []
    for i, x in enumerate(v):
        out += _num()(x, f"{path}[{i}]")
    return out


def _check_sensors(v: Any, path: str) -> list[str]:
    if not _is_list(v):
        return [f"{path}: expected an array of sensor names ({', '.join(SENSOR_KINDS)}), got {_given(v)}"]
    out: list[str] = []
    seen: dict[str, int] = {}
    for i, s in enumerate(v):
        p = f"{path}[{i}]"
        if not isinstance(s, str):
            out.append(f"{p}: expected a sensor name string, got {_given(s)}")
        elif s not in SENSOR_KINDS:
            close = difflib.get_close_matches(s, SENSOR_KINDS, n=1, cutoff=0.6)
            hint = f"; did you mean '{close[0]}'?" if close else ""
            out.append(f"{p}: unknown sensor {s!r} (known sensors: {', '.join(SENSOR_KINDS)}{hint})")
        elif s in seen:
            out.append(f"{p}: sensor {s!r} is listed twice (also {path}[{seen[s]}])")
        else:
            seen[s] = i
    return out


def _check_commands(v: Any, path: str) -> list[str]:
    if not _is_list(v):
        return [f"{path}: expected an array of [t_s, vx, vy, wz] commands, got {_given(v)}"]
    out: list[str] = []
    prev: float | None = None
    cmd = _vec(4, "a command [t_s, vx, vy, wz] (time s, m/s, m/s, rad/s)")
    for i, c in enumerate(v):
        p = f"{path}[{i}]"
        errs = cmd(c, p)
        if errs:
            out += errs
            continue
        t = c[0]
        if t < 0:
            out.append(f"{p}: command time must be >= 0 s (got {_g(t)})")
        if prev is not None and t < prev:
            out.append(f"{p}: command time {_g(t)} s is earlier than the previous command's {_g(prev)} s "
                       "(commands must be in non-decreasing time order)")
        prev = t
    return out


_NOISE, _ = _schema(RobotNoise, {f.name: _NONNEG for f in fields(RobotNoise)} | {"marker_rate_hz": _num(gt=0)},
                    all_optional=True)
_ROBOT, _ROBOT_REQ = _schema(RobotSpec, {
    "name": _str(nonempty=True),
    "start_pose": _vec(3, "[x, y, theta] (metres, metres, radians)"),
    "sensors": _check_sensors,
    "noise": lambda v, p: _sub(v, p, _NOISE, [], "a table of noise settings"),
    "radius_m": _POS,
    "commands": _check_commands,
    "laser": _check_laser,
    "waypoints_m": _array_of(_check_robot_waypoint, "waypoints [x, y] or [x, y, theta]"),
    "waypoint_speed_mps": _num(gt=0, le=3, unit="m/s"),
}, drop=("cameras",), extra={k: _camera_check(k) for k in CAMERA_KINDS})
_DEFAULT_SENSORS = list(next(f.default for f in fields(RobotSpec) if f.name == "sensors"))
_DEFAULT_RADIUS = float(next(f.default for f in fields(RobotSpec) if f.name == "radius_m"))


def _check_robot(v: Any, path: str) -> list[str]:
    out: list[str] = []
    if not _table(v, path, _ROBOT, _ROBOT_REQ, "a [[robots]] table with name and start_pose", out, _HINTS):
        return out
    sensors = v.get("sensors", _DEFAULT_SENSORS)
    if _is_list(sensors) and all(isinstance(s, str) for s in sensors):
        listed = f"{list(sensors)}" + ("" if "sensors" in v else " (the default)")
        for kind in SENSOR_KINDS:
            if kind in v and kind not in sensors:
                what = "camera" if kind in CAMERA_KINDS else "sensor"
                out.append(f"{_join(path, kind)}: settings for the '{kind}' {what}, but this robot's sensors are "
                           f"{listed}; add '{kind}' to sensors or remove this table")
    return out


TMF_PROFILES = ("ideal", "realistic")  # the TMF experiment's sensor profiles (experiments.tmf.realistic)


def _check_tmf(v: Any, path: str) -> list[str]:
    """The TMF experiment's ``[tmf]`` table: ``profile`` only."""
    out: list[str] = []
    _table(v, path, {"profile": _str(TMF_PROFILES, what="profile")}, [], "a [tmf] table", out)
    return out


_SCENARIO, _SCENARIO_REQ = _schema(Scenario, {
    "name": _str(nonempty=True),
    "seed": _num(integer=True, ge=0, note="random seeds are non-negative"),
    "duration_s": _num(gt=0, unit="s"),
    "dt_s": _num(gt=0, unit="s"),
    "description": _str(),
    "world": _check_world,
    "target": _check_actor,
    "robots": _array_of(_check_robot, "robot tables ([[robots]])", min_items=1),
    "bystanders": _array_of(_check_actor, "actor tables ([[bystanders]])"),
    "tmf": _check_tmf,
}, drop=("raw",))


# ------------------------------------------------------------------------------------------ geometry


def _box_local(px: float, py: float, cx: float, cy: float, yaw_deg: float) -> tuple[float, float]:
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    dx, dy = px - cx, py - cy
    return c * dx + s * dy, -s * dx + c * dy


def _obstacle_bounds(o: dict[str, Any]) -> tuple[float, float, float, float]:
    cx, cy = map(float, o["center_m"])
    if o["kind"] == "cylinder":
        r = float(o["size_m"][0])
        return cx - r, cx + r, cy - r, cy + r
    hx, hy = float(o["size_m"][0]) / 2, float(o["size_m"][1]) / 2
    yaw = math.radians(float(o.get("yaw_deg", 0.0)))
    ex = abs(math.cos(yaw)) * hx + abs(math.sin(yaw)) * hy
    ey = abs(math.sin(yaw)) * hx + abs(math.cos(yaw)) * hy
    return cx - ex, cx + ex, cy - ey, cy + ey


def _circle_clearance(px: float, py: float, o: dict[str, Any]) -> float:
    """Distance from (px, py) to the obstacle footprint (0 inside it)."""
    cx, cy = map(float, o["center_m"])
    if o["kind"] == "cylinder":
        return max(0.0, math.hypot(px - cx, py - cy) - float(o["size_m"][0]))
    lx, ly = _box_local(px, py, cx, cy, float(o.get("yaw_deg", 0.0)))
    qx = max(abs(lx) - float(o["size_m"][0]) / 2, 0.0)
    qy = max(abs(ly) - float(o["size_m"][1]) / 2, 0.0)
    return math.hypot(qx, qy)


def _geometry(raw: dict[str, Any], out: list[str]) -> None:
    world = raw.get("world")
    if not isinstance(world, dict) or _WORLD["size_m"](world.get("size_m"), ""):
        return
    sx, sy = float(world["size_m"][0]), float(world["size_m"][1])
    room = f"the world [0, {_b(sx)}] x [0, {_b(sy)}]"

    def inside(x: float, y: float, margin: float = 0.0) -> bool:
        return margin - _EPS <= x <= sx - margin + _EPS and margin - _EPS <= y <= sy - margin + _EPS

    obstacles: list[tuple[int, dict[str, Any]]] = []
    obs = world.get("obstacles", [])
    if _is_list(obs):
        for i, o in enumerate(obs):
            if not isinstance(o, dict) or not {"kind", "center_m", "size_m"} <= set(o):
                continue
            geometry_only = {k: o[k] for k in ("kind", "center_m", "size_m", "yaw_deg") if k in o}
            if _check_obstacle(geometry_only, ""):  # other faults (a misspelt colour) still allow the checks
                continue
            p = f"world.obstacles[{i}]"
            cx, cy = map(float, o["center_m"])
            if not inside(cx, cy):
                out.append(f"{p}.center_m: {_pt(o['center_m'])} is outside {room}")
            else:
                x0, x1, y0, y1 = _obstacle_bounds(o)
                if not (inside(x0, y0) and inside(x1, y1)):
                    out.append(f"{p}: the {o['kind']} footprint spans x [{_b(x0)}, {_b(x1)}], y [{_b(y0)}, {_b(y1)}] "
                               f"and reaches outside {room}")
            obstacles.append((i, o))

    actors: list[tuple[str, Any]] = [("target", raw.get("target"))]
    if _is_list(raw.get("bystanders")):
        actors += [(f"bystanders[{i}]", b) for i, b in enumerate(raw["bystanders"])]
    for base, actor in actors:
        if not isinstance(actor, dict) or not _is_list(actor.get("waypoints_m")):
            continue
        for j, w in enumerate(actor["waypoints_m"]):
            if not _xy(w, "") and not inside(float(w[0]), float(w[1])):
                out.append(f"{base}.waypoints_m[{j}]: {_pt(w)} is outside {room}")

    robots = raw.get("robots")
    if not _is_list(robots):
        return
    placed: list[tuple[int, str, float, float, float]] = []
    for i, r in enumerate(robots):
        if not isinstance(r, dict) or _ROBOT["start_pose"](r.get("start_pose"), ""):
            continue
        radius = r.get("radius_m", _DEFAULT_RADIUS)
        if _POS(radius, ""):
            continue
        radius = float(radius)
        name = r.get("name") if isinstance(r.get("name"), str) else f"#{i}"
        x, y = float(r["start_pose"][0]), float(r["start_pose"][1])
        p = f"robots[{i}].start_pose"
        if not inside(x, y):
            out.append(f"{p}: robot '{name}' starts at {_pt((x, y))}, outside {room}")
            continue
        if not inside(x, y, radius):
            out.append(f"{p}: robot '{name}' at {_pt((x, y))} has a {_b(radius)} m footprint radius that crosses "
                       f"the walls of {room}; keep it at least {_b(radius)} m from every wall")
        for k, o in obstacles:
            gap = _circle_clearance(x, y, o)
            if gap < radius - _EPS:
                label = f" '{o['name']}'" if isinstance(o.get("name"), str) and o.get("name") else ""
                out.append(f"{p}: robot '{name}' starts inside obstacle {k}{label} ({o['kind']} at "
                           f"{_pt(o['center_m'])}): its footprint (radius {_b(radius)} m) overlaps it")
        _check_route(r, i, name, radius, inside, obstacles, room, out)
        for j, other, ox, oy, orad in placed:
            d = math.hypot(x - ox, y - oy)
            if d < radius + orad - _EPS:
                out.append(f"{p}: robot '{name}' overlaps robot '{other}' (robots[{j}]): their centres are "
                           f"{_b(d)} m apart but their footprints need {_b(radius + orad)} m")
        placed.append((i, name, x, y, radius))


def _check_route(r: dict[str, Any], i: int, name: str, radius: float, inside: Callable[..., bool],
                 obstacles: list[tuple[int, dict[str, Any]]], room: str, out: list[str]) -> None:
    """Waypoints of a robot's route must leave its footprint clear of the walls and the obstacles."""
    route = r.get("waypoints_m")
    if not _is_list(route) or _ROBOT["waypoints_m"](route, ""):
        return
    for j, w in enumerate(route):
        p = f"robots[{i}].waypoints_m[{j}]"
        x, y = float(w[0]), float(w[1])
        if not inside(x, y, radius):
            out.append(f"{p}: {_pt((x, y))} puts robot '{name}' (radius {_b(radius)} m) into the walls of {room}")
            continue
        for k, o in obstacles:
            if _circle_clearance(x, y, o) < radius - _EPS:
                out.append(f"{p}: {_pt((x, y))} puts robot '{name}' inside obstacle {k} ({o['kind']} at "
                           f"{_pt(o['center_m'])})")


def _unique_names(raw: dict[str, Any], out: list[str]) -> None:
    robots = raw.get("robots")
    if not _is_list(robots):
        return
    seen: dict[str, int] = {}
    for i, r in enumerate(robots):
        name = r.get("name") if isinstance(r, dict) else None
        if not isinstance(name, str):
            continue
        if name in seen:
            out.append(f"robots[{i}].name: duplicate robot name {name!r} (also used by robots[{seen[name]}]); "
                       "robot names must be unique")
        else:
            seen[name] = i


# ---------------------------------------------------------------------------------------------- API


def problems(raw: Any) -> list[str]:
    """Every problem with the raw scenario dict, one line each ("key.path: what is wrong"); [] when valid."""
    out: list[str] = []
    try:
        if not _table(raw, "", _SCENARIO, _SCENARIO_REQ, "a table of scenario keys (the parsed TOML document)",
                      out, _HINTS):
            return out
        d, t = raw.get("duration_s"), raw.get("dt_s")
        if d is not None and t is not None and not _SCENARIO["duration_s"](d, "") and not _SCENARIO["dt_s"](t, "") \
                and t > d:
            out.append(f"dt_s: the time step ({_g(t)} s) must not be longer than duration_s ({_g(d)} s)")
        elif d is not None and t is not None and not _SCENARIO["duration_s"](d, "") \
                and not _SCENARIO["dt_s"](t, "") and d / t > MAX_TICKS:
            out.append(f"dt_s: {_g(t)} s over duration_s {_g(d)} s is {d / t:.3g} ticks (at most {MAX_TICKS:.0e}); "
                       "a longer time step or a shorter scenario")
        _unique_names(raw, out)
        _geometry(raw, out)
    except Exception as exc:  # the validator must never be the thing that crashes
        out.append(f"scenario: the validator failed on this input ({type(exc).__name__}: {exc}); "
                   "please report this with the scenario file")
    return out


def problems_in_file(path: str | Path) -> list[str]:
    """Read and parse a scenario TOML file, then :func:`problems`; unreadable or malformed files give one line."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        return [f"{p}: no such scenario file"]
    except IsADirectoryError:
        return [f"{p}: is a directory, not a scenario file"]
    except UnicodeDecodeError as exc:
        return [f"{p}: not UTF-8 text (byte {exc.start}); TOML files must be UTF-8"]
    except OSError as exc:
        return [f"{p}: cannot read the file ({exc.strerror or exc})"]
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        return [f"{p}: not valid TOML: {exc}"]
    return problems(raw)
