"""Scenario data model: the scenario TOML keys (README, "Scenarios") as typed, validated dataclasses.

A scenario is refused as a whole before anything runs: :func:`load_scenario` collects every
problem (see :mod:`sim_fixtures.validate`) and raises :class:`ScenarioError` with one line each.
Angles in TOML are degrees where the key ends in ``_deg``; ``start_pose`` is ``[x, y, theta]``
with theta in radians, matching the trace's ``robot_pose``.
"""

from __future__ import annotations

import copy
import dataclasses
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

CAMERA_KINDS = ("stereo", "stereo_ir", "omni_ir", "thermal", "rgb")
SENSOR_KINDS = (*CAMERA_KINDS, "laser")
SCENARIO_DIR = Path(__file__).parent / "scenarios"


class ScenarioError(ValueError):
    """A scenario that cannot run; ``problems`` holds one human-readable line per fault."""

    def __init__(self, problems: list[str], source: str = "scenario") -> None:
        self.problems = list(problems)
        self.source = source
        super().__init__(f"{source}: " + "; ".join(self.problems))


@dataclass(frozen=True)
class Lighting:
    brightness: float = 1.0  # global gain on the rendered radiance
    variation: float = 0.15  # amplitude of slow exposure / light changes over time
    light_azimuth_deg: float = 40.0
    light_elevation_deg: float = 55.0


@dataclass(frozen=True)
class Obstacle:
    kind: str  # "box" | "cylinder"
    center_m: tuple[float, float]
    size_m: tuple[float, ...]  # box: (sx, sy, sz); cylinder: (radius, height)
    yaw_deg: float = 0.0
    color: tuple[int, int, int] | None = None  # RGB 0-255; None picks one from the seed
    temperature_c: float | None = None  # None: ambient; radiators are warm boxes
    name: str = ""

    @property
    def height_m(self) -> float:
        return float(self.size_m[2] if self.kind == "box" else self.size_m[1])

    @property
    def footprint_radius_m(self) -> float:
        """Radius of the circle that bounds the footprint (cheap culling and clearance checks)."""
        if self.kind == "cylinder":
            return float(self.size_m[0])
        return 0.5 * float((self.size_m[0] ** 2 + self.size_m[1] ** 2) ** 0.5)


@dataclass(frozen=True)
class World:
    size_m: tuple[float, float]  # the room spans [0, sx] x [0, sy]
    wall_height_m: float = 2.6
    ambient_c: float = 21.0
    floor_texture: str = ""  # "" picks one from the seed; see sim_fixtures.textures
    wall_texture: str = ""
    lighting: Lighting = field(default_factory=Lighting)
    obstacles: tuple[Obstacle, ...] = ()


@dataclass(frozen=True)
class Actor:
    """A moving target or bystander on scripted waypoints."""

    kind: str  # "robot" | "human"
    waypoints_m: tuple[tuple[float, float], ...]
    speed_mps: float = 0.3
    loop: bool = True
    pause_s: float = 0.0  # pause at every waypoint
    start_delay_s: float = 0.0
    height_m: float = 1.75  # humans only
    color: tuple[int, int, int] | None = None  # robot body / human clothes; None: from seed
    name: str = ""
    pause_turn_deg: tuple[float, ...] = ()  # per waypoint: the turn on the spot while paused there (+ = left)


@dataclass(frozen=True)
class CameraSpec:
    """One camera (or stereo pair) on a robot; defaults depend on the sensor kind."""

    width: int
    height: int
    hfov_deg: float
    mount_m: tuple[float, float, float]  # camera centre (left camera for pairs) in the body frame
    yaw_deg: float = 0.0
    baseline_m: float = 0.0  # stereo pairs: right camera sits baseline_m to the right
    max_range_m: float = 15.0
    min_range_m: float = 0.1
    disparity_noise_px: float = 0.15  # stereo depth noise grows as z^2 * this / (f B)
    noise_std: float = 2.0  # image noise, grey levels
    motion_blur: bool = True
    xi: float = 0.95  # omni only: Mei mirror parameter
    elevation_deg: tuple[float, float] = (-55.0, 25.0)  # omni only: ring from inner to outer edge
    # thermal and omni cameras: samples per image column (omni: per panorama azimuth column), averaged, as a pixel
    # integrates the light over its footprint; one sample per column puts every vertical edge on a column boundary
    column_supersample: int = 1
    temp_range_c: tuple[float, float] = (14.0, 44.0)  # thermal only: temperatures of grey levels 0 and 255


STEREO_DEFAULT = CameraSpec(  # ZED-Mini-like
    width=640, height=480, hfov_deg=90.0, mount_m=(0.05, 0.0315, 0.40), baseline_m=0.063,
    max_range_m=15.0, min_range_m=0.1, disparity_noise_px=0.15, noise_std=2.0,
)
STEREO_IR_DEFAULT = CameraSpec(
    width=640, height=480, hfov_deg=50.0, mount_m=(0.05, 0.10, 0.55), baseline_m=0.20,
    max_range_m=20.0, min_range_m=0.3, disparity_noise_px=0.3, noise_std=1.5, motion_blur=False,
)
OMNI_IR_DEFAULT = CameraSpec(
    width=640, height=480, hfov_deg=360.0, mount_m=(0.0, 0.0, 0.75), noise_std=1.5,
    motion_blur=False, xi=0.95, elevation_deg=(-55.0, 25.0),
)
THERMAL_DEFAULT = CameraSpec(  # FLIR-A325-like: 320x240, 25 x 19 degrees, radiometric range wide enough for radiators
    width=320, height=240, hfov_deg=25.0, mount_m=(0.10, 0.0, 0.60), max_range_m=30.0, min_range_m=0.4,
    noise_std=0.5, motion_blur=False, temp_range_c=(0.0, 100.0),
)
RGB_DEFAULT = CameraSpec(  # a single colour camera (the thesis's visible-spectrum object camera), no depth
    width=480, height=360, hfov_deg=80.0, mount_m=(0.10, 0.05, 0.65), noise_std=2.0,
)
CAMERA_DEFAULTS = {"stereo": STEREO_DEFAULT, "stereo_ir": STEREO_IR_DEFAULT, "omni_ir": OMNI_IR_DEFAULT,
                   "thermal": THERMAL_DEFAULT, "rgb": RGB_DEFAULT}


@dataclass(frozen=True)
class LaserSpec:
    """A 2-D laser range finder; the defaults are a Hokuyo UTM-30LX (270 degrees in 0.25 degree steps,
    0.1 to 30 m, 40 Hz, +-30 mm up to 10 m)."""

    fov_deg: float = 270.0
    resolution_deg: float = 0.25
    min_range_m: float = 0.1
    max_range_m: float = 30.0
    range_noise_m: float = 0.01  # 1-sigma Gaussian range noise (returns are then rounded to whole millimetres)
    rate_hz: float = 40.0
    mount_m: tuple[float, float, float] = (0.12, 0.0, 0.20)  # scan centre in the body frame
    yaw_deg: float = 0.0


@dataclass(frozen=True)
class RobotNoise:
    wheel_slip: float = 0.03  # relative std of each wheel's ground speed against its encoder
    gyro_noise_rps: float = 0.005
    gyro_bias_rps: float = 0.002
    accel_noise_mps2: float = 0.05
    accel_bias_mps2: float = 0.02
    marker_xy_std_m: float = 0.01
    marker_theta_std_rad: float = 0.01
    marker_rate_hz: float = 10.0


@dataclass(frozen=True)
class RobotSpec:
    name: str
    start_pose: tuple[float, float, float]
    sensors: tuple[str, ...] = ("stereo",)  # any of SENSOR_KINDS
    cameras: dict[str, CameraSpec] = field(default_factory=dict)  # kind -> spec, defaults filled in
    noise: RobotNoise = field(default_factory=RobotNoise)
    radius_m: float = 0.19  # footprint for collisions and rendering (Robotino: 370 mm diameter)
    commands: tuple[tuple[float, float, float, float], ...] = ()  # (t_s, vx, vy, wz) steps
    laser: LaserSpec | None = None  # set when "laser" is in sensors
    # route for a waypoint follower (``target-tracker map``): [x, y] or [x, y, theta] (radians, the heading to reach)
    waypoints_m: tuple[tuple[float, ...], ...] = ()
    waypoint_speed_mps: float = 0.3


@dataclass(frozen=True)
class Scenario:
    name: str
    seed: int
    duration_s: float
    dt_s: float
    world: World
    target: Actor
    robots: tuple[RobotSpec, ...]
    bystanders: tuple[Actor, ...] = ()
    description: str = ""
    mission: dict[str, Any] = field(default_factory=dict)  # mission settings, validated by app.config
    tmf: dict[str, Any] = field(default_factory=dict)  # the TMF experiment's [tmf] table, validated there
    raw: dict[str, Any] = field(default_factory=dict, compare=False, repr=False)
    source: str = field(default="", compare=False)  # the file it was read from ("" when built in code)

    @property
    def n_ticks(self) -> int:
        return int(round(self.duration_s / self.dt_s))

    def robot(self, name: str) -> RobotSpec:
        for r in self.robots:
            if r.name == name:
                return r
        raise KeyError(f"scenario {self.name!r} has no robot {name!r}; robots: {[r.name for r in self.robots]}")


def _tuple(v: Any) -> tuple:
    return tuple(_tuple(x) if isinstance(x, list) else x for x in v)


def _camera(kind: str, overrides: dict[str, Any]) -> CameraSpec:
    base = CAMERA_DEFAULTS[kind]
    values = {k: (_tuple(v) if isinstance(v, list) else v) for k, v in overrides.items()}
    return CameraSpec(**{**base.__dict__, **values})


def _actor(raw: dict[str, Any]) -> Actor:
    vals = dict(raw)
    vals["waypoints_m"] = tuple(tuple(float(c) for c in w) for w in raw["waypoints_m"])
    if "color" in vals:
        vals["color"] = tuple(vals["color"])
    if "pause_turn_deg" in vals:
        vals["pause_turn_deg"] = tuple(float(a) for a in vals["pause_turn_deg"])
    return Actor(**vals)


def scenario_from_dict(raw: dict[str, Any], source: str = "scenario") -> Scenario:
    """Validate ``raw`` (the parsed TOML) and build the scenario; raises ScenarioError listing every problem."""
    from sim_fixtures.validate import problems

    found = problems(raw)
    if found:
        raise ScenarioError(found, source)
    w = raw["world"]
    lighting = Lighting(**w.get("lighting", {}))
    obstacles = tuple(
        Obstacle(**{**o, "center_m": _tuple(o["center_m"]), "size_m": _tuple(o["size_m"]),
                    **({"color": _tuple(o["color"])} if "color" in o else {})})
        for o in w.get("obstacles", [])
    )
    world = World(**{**{k: v for k, v in w.items() if k not in ("lighting", "obstacles")},
                     "size_m": _tuple(w["size_m"]), "lighting": lighting, "obstacles": obstacles})
    robots = []
    for r in raw["robots"]:
        sensors = tuple(r.get("sensors", ["stereo"]))
        cams = {kind: _camera(kind, r.get(kind, {})) for kind in sensors if kind in CAMERA_DEFAULTS}
        laser = None
        if "laser" in sensors:
            laser = LaserSpec(**{k: (_tuple(v) if isinstance(v, list) else v) for k, v in r.get("laser", {}).items()})
        robots.append(RobotSpec(
            name=r["name"], start_pose=_tuple(r["start_pose"]), sensors=sensors, cameras=cams,
            noise=RobotNoise(**r.get("noise", {})), radius_m=r.get("radius_m", 0.19),
            commands=tuple(_tuple(c) for c in r.get("commands", [])), laser=laser,
            waypoints_m=tuple(tuple(float(c) for c in w) for w in r.get("waypoints_m", [])),
            waypoint_speed_mps=float(r.get("waypoint_speed_mps", 0.3)),
        ))
    return Scenario(
        name=raw["name"], seed=int(raw["seed"]), duration_s=float(raw["duration_s"]),
        dt_s=float(raw["dt_s"]), world=world, target=_actor(raw["target"]), robots=tuple(robots),
        bystanders=tuple(_actor(b) for b in raw.get("bystanders", [])),
        description=raw.get("description", ""), mission=copy.deepcopy(raw.get("mission", {})),
        tmf=copy.deepcopy(raw.get("tmf", {})),
        raw=copy.deepcopy(raw),
    )


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """Accept a path, or the bare name of a shipped scenario (``square`` or ``square.toml``)."""
    p = Path(name_or_path)
    if p.exists():
        return p
    shipped = SCENARIO_DIR / (p.name if p.suffix == ".toml" else f"{p.name}.toml")
    if shipped.exists():
        return shipped
    available = ", ".join(sorted(s.stem for s in SCENARIO_DIR.glob("*.toml")))
    raise ScenarioError([f"no scenario file at {p} (shipped scenarios: {available})"], str(p))


def with_column_supersample(scenario: Scenario, samples: int) -> Scenario:
    """``scenario`` with every camera at ``samples`` per pixel column (see ``CameraSpec.column_supersample``)."""
    import dataclasses

    robots = tuple(dataclasses.replace(r, cameras={k: dataclasses.replace(c, column_supersample=int(samples))
                                                   for k, c in r.cameras.items()}) for r in scenario.robots)
    return dataclasses.replace(scenario, robots=robots)


def load_scenario(name_or_path: str | Path) -> Scenario:
    path = resolve_scenario_path(name_or_path)
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError([f"not valid TOML: {exc}"], str(path)) from None
    except UnicodeDecodeError as exc:
        raise ScenarioError([f"not UTF-8 text (byte {exc.start}); TOML files must be UTF-8"], str(path)) from None
    except IsADirectoryError:
        raise ScenarioError(["is a directory, not a scenario file"], str(path)) from None
    except OSError as exc:
        raise ScenarioError([f"cannot read: {exc.strerror}"], str(path)) from None
    scenario = scenario_from_dict(raw, str(path))
    return dataclasses.replace(scenario, source=str(path.resolve()))  # absolute: a trace names it from anywhere
