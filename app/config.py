"""Mission configuration: typed defaults, overridable from a TOML file or a scenario's ``[mission]`` table.

A bad config is refused before anything starts, with one line per problem naming the key
(unknown keys with a suggestion, wrong types, out-of-range values).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from perception.target_state import TargetStateConfig

# keys that moved: a config that still uses one is told where it went
MOVED = {"tracking.lost_after": "target.coast_s (the target is lost once unseen for longer)",
         "recovery.coast_s": "target.coast_s"}

class ConfigError(ValueError):
    def __init__(self, problems: list[str], source: str = "config") -> None:
        self.problems, self.source = problems, source
        super().__init__(f"{source}: " + "; ".join(problems))


@dataclass(frozen=True)
class DetectorConfig:
    plugin: str = "yolo_onnx"  # see perception.detectors.registry
    model: str = "models/rgb_detector.onnx"
    conf_threshold: float = 0.35
    iou_threshold: float = 0.45
    threads: int = 1
    timeout_s: float = 10.0  # a detection still running past this is taken as a hung detector (counted, skipped)
    providers: tuple[str, ...] = ("TensorrtExecutionProvider", "CUDAExecutionProvider", "CPUExecutionProvider")
    target_class: str = ""  # "" = the scenario's target kind ("person" or "robot")
    # while tracking, the detector runs on a worker thread (perception.detectors.background): a simulated run reads
    # its result this many ticks after its frame, exactly (a modelled latency; 0: in the tick itself, which waits);
    # a run paced on the wall clock reads it as soon as it is done
    latency_ticks: int = 1


@dataclass(frozen=True)
class TrackingConfig:
    tracker: str = "kcf"  # kcf | csrt | mil
    kcf_grey_features: bool = True  # grey-level features: half the cost of colour names, same IoU measured here
    hamming_max: int = 18  # measured: same target frame to frame 95th pct 11-13, background median 29
    iou_min: float = 0.35  # measured: frame to frame at least 0.68; a jump to another object gives 0
    fail_limit: int = 2  # consecutive failed checks before the track is declared wrong
    verify_period: int = 1  # verify every N frames
    confirm_every: int = 10  # run the detector every N frames while tracking
    # measured: simulator, true target 0.57-0.92, bystander 0.07-0.33; real footage (the real check set's
    # tuning split), the same person 0.43 and up on 95 % of frame pairs, other people at most 0.26
    appearance_min: float = 0.4
    gate_m: float = 1.2  # ... and lie this close to where the target filter predicts it
    # ... or, once the prediction is stale (target.coast_s), within a walk at this speed from where it was last
    # measured: a brisk walk, faster than any target in the scenario families
    reach_speed_mps: float = 1.8
    resize_ratio: float = 0.2  # re-initialise KCF when the detection's size differs by more than this


@dataclass(frozen=True)
class FollowConfig:
    """``max_speed_mps`` 1.3: a person walks at 1.0-1.4 m/s, and the robot must keep up (the simulated Robotino
    drives 1.4 m/s). ``approach_speed_mps`` 0.45: closing in on a target that does not walk away is done at the
    old pace (KCF keeps its box size, and a target that grows fast in the image is lost); the target's own speed
    away from the robot comes on top, up to ``max_speed_mps``. ``k_feedforward`` 1.0: the target's own speed
    away from the robot (and across its view) is added to the standoff control, so that it holds the standoff
    behind a walking person instead of settling where the lag gives the speed; a velocity less sure than
    ``feedforward_std_mps`` (a fresh or coasting track) counts for less."""

    standoff_m: float = 1.5  # hold this distance to the target
    min_distance_m: float = 0.8  # never closer: back away below this
    max_speed_mps: float = 1.3
    approach_speed_mps: float = 0.45
    max_reverse_mps: float = 0.5  # backing away (blind: the camera looks ahead), from a target walking at it
    # a target about to walk into the robot (its line passes within give_way_clearance_m, within
    # give_way_horizon_s): step aside at up to give_way_mps. A holonomic base only; 0 turns it off (differential)
    give_way_mps: float = 0.6
    give_way_clearance_m: float = 0.8
    give_way_horizon_s: float = 3.0
    max_yaw_rate_rps: float = 1.2
    k_linear: float = 0.6
    k_yaw: float = 1.8
    k_feedforward: float = 1.0
    feedforward_std_mps: float = 0.3
    rotate_only: bool = False  # keep the target centred without driving (Luo experiment 1)
    # hold the standoff at least as far as the whole target fits in the camera's view (a person 1.75 m tall, a
    # camera 0.4 m up with a 74-degree vertical view: 1.9 m): nearer, its head leaves the image, the tracker's
    # patch is half a torso, and a turn of the person is a new look the verification refuses
    keep_in_view: bool = True


@dataclass(frozen=True)
class AvoidConfig:
    """Avoidance reacts to what lies on the robot's path (behaviours.act.AvoidObstacles): within ``danger_m`` of its
    edge it stops (and escalates), within ``slow_m`` beyond that it steers around, and farther off it drives no
    faster than it can stop in the room it has: what it covers in ``reaction_s``, then braking at
    ``brake_decel_mps2``, with ``danger_m`` to spare. ``reaction_s`` 0.25: a 15 Hz frame's age and one tick, with
    room to spare. ``brake_decel_mps2`` 1.0: under the simulated Robotino's 1.5 m/s^2, as a loaded base on a
    smooth floor. At 1.3 m/s it needs 1.37 m from its edge; at 0.45 m/s, 0.41 m."""

    danger_m: float = 0.2  # clearance kept (from the robot's edge): nearer, on its path, stop and escalate
    slow_m: float = 0.25  # beyond danger_m: slow down and steer around
    steer_horizon_s: float = 1.0  # ... when the chosen speed would reach danger_m within this long
    reaction_s: float = 0.25
    brake_decel_mps2: float = 1.0
    stop_s: float = 0.6
    back_off_s: float = 1.2
    back_off_speed_mps: float = 0.15
    side_margin_m: float = 0.1  # the path checked: the robot's width plus this on each side
    # an obstacle on the chosen arc but not on one within this much yaw rate of it: drive that arc instead
    # (stage "adjust"; the chosen mode stays): a pursuit that cuts a corner past a box beside it bends away
    adjust_yaw_rps: float = 0.5
    map_every: int = 2  # rebuild the free-space map every N frames (3 cm of travel per frame at full speed)
    memory_persist_s: float = 0.8  # an obstacle cell is remembered once seen over this long (bodies walk on)


@dataclass(frozen=True)
class RecoveryConfig:
    go_to_last_known_s: float = 8.0
    arrive_m: float = 0.7  # stop this short of the last known position
    # ... carried on at the target's last velocity for at most this long (perception.target_state.
    # expected_position): GoToLastKnown drives, and Search turns first, to where it should be by now
    predict_s: float = 3.0
    max_speed_mps: float = 0.6  # driving to it: where it was is behind an obstacle, or out of view, as often as not
    search_angle_deg: float = 60.0
    search_yaw_rate_rps: float = 0.7
    search_s: float = 14.0  # the whole search (left, right, wide sweep)
    attempts: int = 1  # go to the last known position and search this many times before holding "lost"
    # ... then keep watching: turn in place at this rate (one turn in 21 s) until it shows up again; 0 holds still
    lost_yaw_rps: float = 0.3
    # drive there along the shortest path on the map (perception.mapping.planner), kept plan_clearance_m off
    # what the map shows occupied, re-planned every replan_s, steering at the point lookahead_m on along it
    plan: bool = True
    plan_clearance_m: float = 0.15
    replan_s: float = 1.0
    lookahead_m: float = 0.8


@dataclass(frozen=True)
class WatchdogConfig:
    frame_timeout_s: float = 0.5  # stop the robot when no good frame came for this long
    # the localiser's pose is stale (and the robot stops) when it has had no absolute fix (marker) for this long
    # and its position uncertainty has grown past perception.localisation's stale_position_std_m
    localisation_timeout_s: float = 2.0


@dataclass(frozen=True)
class DriveConfig:
    """The drive's limits, enforced by app.safety.SafetyLayer between the tree and the sink (a rig's [drive]).

    The defaults sit above anything the tree asks for (follow.max_speed_mps 1.3, max_yaw_rate_rps 1.2, a full
    reversal in one tick at 15 Hz), so in simulation the layer changes no command."""

    max_linear_mps: float = 1.5  # on |(vx, vy)|
    max_angular_rps: float = 1.5
    max_accel_mps2: float = 20.0  # per linear axis, on the mission clock; braking to zero is never limited
    max_angular_accel_rps2: float = 60.0
    deadman_s: float = 0.5  # a real-time loop that sent no command for this long (wall clock): every robot stopped


@dataclass(frozen=True)
class RangingConfig:
    source: str = "depth_image"  # how the target's range is measured: see perception.ranging.registry
    right_camera: str = "ir_right"  # thermal_stereo: the pair's right camera
    # thermal_stereo: the person's point, "features" (the TMF paper's median of the matched features) or "legs" (the
    # midpoint of the legs' axes from their silhouettes, the features where two legs are not seen; see
    # perception.stereo_legs)
    stereo_centre: str = "features"
    pixel_sigma_px: float = 2.0  # box-centre noise, for the covariance (and the bearing's, for rays)


@dataclass(frozen=True)
class MapConfig:
    enabled: bool = True  # keep an occupancy grid and an objects layer (depth free space and any laser)
    resolution_m: float = 0.1
    size_m: float = 30.0  # square, centred on the start pose
    search_clearance_m: float = 1.0  # Search turns first to the side whose sweep is not blocked this near


@dataclass(frozen=True)
class FleetConfig:
    enabled: bool = True  # share estimates when the mission runs several robots or a transport is named
    transport: str = "inprocess"  # inprocess | zenoh (see app.transport.registry)
    fusion: str = "map"  # map (product of Gaussians, TMF eq. 10-12) | ci (covariance intersection)
    # MAP: each source's variance is blend x its online-learnt accuracy (SensorAccuracy) + (1 - blend) x its own
    # covariance, 0..1. 0.5 measured best (issue 17, fleet_relay seeds 7/41/123, tmf_two_robots 150 ticks seeds
    # 5/31/77): mean fused RMSE 0.059/0.027 m, NEES 3.8/1.2; own covariances only (0, the TMF experiment's choice)
    # 0.061/0.036 m with NEES 13/20 (the target filter's covariance is overconfident); 0.25 0.060/0.030 m, NEES
    # 5.4/3.1; 0.75 0.062/0.033 m, NEES 3.4/0.8; 1 0.078/0.036 m (the sources' own relative precision lost)
    blend: float = 0.5
    max_age_s: float = 0.5  # peers' estimates older than this are not fused
    lease_s: float = 1.0  # a robot silent this long drops out of the fusion and the assignment
    # plausibility of every fleet message (app.transport.messages.Limits): positions within +- max_position_m on
    # each axis (the fleet side does not know the room), standard deviations between min_std_m and max_std_m
    max_position_m: float = 1000.0
    min_std_m: float = 0.001
    max_std_m: float = 100.0
    bearing_sigma_deg: float = 1.0  # angular noise of a bearing ray, for the triangulation's covariance
    max_gap_m: float = 0.3  # rays whose closest points are further apart are not triangulated
    gate_m: float = 12.0  # assignment: robots further than this from a target are not sent to it
    switch_penalty_m: float = 0.5  # assignment: a new robot must be this much closer to take a target over
    follow_fleet: bool = True  # a robot that does not see the target goes where the fleet says it is
    listen: tuple[str, ...] = ()  # zenoh: endpoints to listen on, e.g. "tcp/0.0.0.0:7447" or "tls/..."
    connect: tuple[str, ...] = ()  # zenoh: peers' endpoints
    tls_root_ca: str = ""  # zenoh TLS (with mutual authentication): the CA, this robot's certificate and key
    tls_cert: str = ""
    tls_key: str = ""
    # zenoh mTLS: the fleet's robot ids, each the common name of that robot's certificate; a peer may then put only
    # under its own id, so a robot with a valid certificate cannot speak for another one (empty: not checked)
    tls_peer_names: tuple[str, ...] = ()


@dataclass(frozen=True)
class MissionConfig:
    camera: str = "left"
    rate_hz: float = 15.0  # live tick rate; simulation runs as fast as it can
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    tracking: TrackingConfig = field(default_factory=TrackingConfig)
    follow: FollowConfig = field(default_factory=FollowConfig)
    avoid: AvoidConfig = field(default_factory=AvoidConfig)
    target: TargetStateConfig = field(default_factory=TargetStateConfig)  # coasting and lost: perception.target_state
    recovery: RecoveryConfig = field(default_factory=RecoveryConfig)
    watchdog: WatchdogConfig = field(default_factory=WatchdogConfig)
    drive: DriveConfig = field(default_factory=DriveConfig)
    ranging: RangingConfig = field(default_factory=RangingConfig)
    fleet: FleetConfig = field(default_factory=FleetConfig)
    map: MapConfig = field(default_factory=MapConfig)
    # a calibration file from `target-tracker calibrate` (intrinsics, omni or stereo): its intrinsics replace
    # the tracking camera's (and, for a stereo file, ranging.right_camera's); the mounts stay the rig's
    calibration: str = ""
    # per-robot overrides: [robots.<name>] tables over everything above, e.g. another camera or ranging source
    robots: dict[str, MissionConfig] = field(default_factory=dict)

    def for_robot(self, name: str) -> MissionConfig:
        """This robot's settings: its ``[robots.<name>]`` table over the shared ones."""
        return self.robots.get(name, self)


def _type_ok(value: Any, annotation: Any) -> bool:
    text = str(annotation)
    if text in ("float", "<class 'float'>"):
        return isinstance(value, int | float) and not isinstance(value, bool)
    if text in ("int", "<class 'int'>"):
        return isinstance(value, int) and not isinstance(value, bool)
    if text in ("bool", "<class 'bool'>"):
        return isinstance(value, bool)
    if text in ("str", "<class 'str'>"):
        return isinstance(value, str)
    if text.startswith("tuple"):
        return isinstance(value, list | tuple) and all(isinstance(v, str) for v in value)
    return True


def _build(cls: type, raw: dict[str, Any], path: str, out: list[str]) -> Any:
    fields = {f.name: f for f in dataclasses.fields(cls)}
    values: dict[str, Any] = {}
    for key, value in raw.items():
        where = f"{path}{key}"
        moved = next((to for old, to in MOVED.items() if where == old or where.endswith("." + old)), None)
        if moved:
            out.append(f"{where}: moved to {moved}")
            continue
        if key not in fields:
            close = difflib.get_close_matches(key, list(fields), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else f" (known: {', '.join(fields)})"
            out.append(f"{where}: unknown key{hint}")
            continue
        f = fields[key]
        if f.default_factory is not dataclasses.MISSING and dataclasses.is_dataclass(f.default_factory):
            if not isinstance(value, dict):
                out.append(f"{where}: expected a table, got {type(value).__name__}")
                continue
            values[key] = _build(f.default_factory, value, f"{where}.", out)
            continue
        if not _type_ok(value, f.type):
            out.append(f"{where}: expected {f.type}, got {type(value).__name__} ({value!r})")
            continue
        if isinstance(value, float) and not math.isfinite(value):  # NaN passes every comparison: refuse it here
            out.append(f"{where}: must be a finite number (got {value})")
            continue
        if isinstance(value, int | float) and not isinstance(value, bool) and value < 0:
            out.append(f"{where}: must not be negative (got {value})")
            continue
        values[key] = tuple(value) if isinstance(value, list) else value
    try:
        return cls(**values)
    except TypeError as exc:
        out.append(f"{path or 'config'}: {exc}")
        return cls()


def _merge(base: dict[str, Any], over: dict[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def mission_config(raw: dict[str, Any] | None, source: str = "config") -> MissionConfig:
    """Defaults overridden by ``raw``; every problem reported at once."""
    problems: list[str] = []
    if raw is not None and not isinstance(raw, dict):
        raise ConfigError([f"mission settings must be a table, got {type(raw).__name__}"], source)
    raw = dict(raw or {})
    per_robot = raw.pop("robots", {})
    if not isinstance(per_robot, dict) or not all(isinstance(v, dict) for v in per_robot.values()):
        problems.append("robots: expected a table of [robots.<name>] tables")
        per_robot = {}
    cfg = _checked(raw, "", problems)
    robots = {}
    for name, over in per_robot.items():
        if "robots" in over:
            problems.append(f"robots.{name}.robots: per-robot tables do not nest")
            continue
        robots[name] = _checked(_merge(raw, over), f"robots.{name}.", problems)
    if problems:
        raise ConfigError(problems, source)
    return dataclasses.replace(cfg, robots=robots)


def _checked(raw: dict[str, Any], where: str, problems: list[str]) -> MissionConfig:
    """Build one config; check across keys only when each key on its own was fine."""
    own: list[str] = []
    cfg = _build(MissionConfig, raw, where, own)
    if not own:
        _check(cfg, where, own)
    problems.extend(p for p in own if p not in problems)  # a shared key's problem is reported once
    return cfg


# (low, high, low excluded): each number's range, beyond finite and not negative (checked while building); the
# highs are far past any sane robot's value, there to refuse a typo (threads = 100000) before it costs memory
_POS = True
RANGES: dict[str, tuple[float, float, bool]] = {
    "rate_hz": (0, 1000, _POS),
    "detector.conf_threshold": (0, 1, False), "detector.iou_threshold": (0, 1, False),
    "detector.threads": (1, 64, False), "detector.latency_ticks": (0, 100, False),
    "tracking.hamming_max": (0, 64, False), "tracking.iou_min": (0, 1, False), "tracking.fail_limit": (1, 1000, False),
    "tracking.verify_period": (1, 10000, False), "tracking.confirm_every": (1, 10000, False),
    "tracking.appearance_min": (0, 1, False), "tracking.gate_m": (0, 100, _POS),
    "tracking.reach_speed_mps": (0, 20, _POS), "tracking.resize_ratio": (0, 1, _POS),
    "follow.standoff_m": (0, 50, _POS), "follow.min_distance_m": (0, 50, False),
    "follow.max_speed_mps": (0, 10, _POS), "follow.approach_speed_mps": (0, 10, False),
    "follow.max_reverse_mps": (0, 10, False), "follow.give_way_mps": (0, 10, False),
    "follow.give_way_clearance_m": (0, 10, False), "follow.give_way_horizon_s": (0, 60, False),
    "follow.max_yaw_rate_rps": (0, 20, _POS), "follow.k_linear": (0, 100, False), "follow.k_yaw": (0, 100, _POS),
    "follow.k_feedforward": (0, 2, False), "follow.feedforward_std_mps": (0, 100, _POS),
    "avoid.danger_m": (0, 10, False), "avoid.slow_m": (0, 10, False), "avoid.steer_horizon_s": (0, 60, False),
    "avoid.reaction_s": (0, 10, False), "avoid.brake_decel_mps2": (0, 100, _POS), "avoid.stop_s": (0, 60, False),
    "avoid.back_off_s": (0, 60, False), "avoid.back_off_speed_mps": (0, 10, False),
    "avoid.side_margin_m": (0, 10, False), "avoid.adjust_yaw_rps": (0, 20, False), "avoid.map_every": (1, 1000, False),
    "avoid.memory_persist_s": (0, 600, False),
    "target.coast_s": (0, 600, False),  # > 0 and <= forget_s: checked across keys
    "target.forget_s": (0, 3600, _POS), "target.accel_std_mps2": (0, 100, _POS),
    "recovery.go_to_last_known_s": (0, 3600, False), "recovery.arrive_m": (0, 100, False),
    "recovery.predict_s": (0, 600, False),
    "recovery.max_speed_mps": (0, 10, False), "recovery.search_angle_deg": (0, 180, False),
    "recovery.search_yaw_rate_rps": (0, 20, _POS), "recovery.search_s": (0, 3600, False),
    "recovery.lost_yaw_rps": (0, 20, False),
    "recovery.attempts": (1, 100, False), "recovery.plan_clearance_m": (0, 10, False),
    "recovery.replan_s": (0, 600, _POS), "recovery.lookahead_m": (0, 100, _POS),
    # localisation_timeout_s 1e9: how a rig waives it (app.rig)
    "watchdog.frame_timeout_s": (0, 600, _POS), "watchdog.localisation_timeout_s": (0, 1e9, _POS),
    "drive.max_linear_mps": (0, 20, _POS), "drive.max_angular_rps": (0, 50, _POS),
    "drive.max_accel_mps2": (0, 1000, _POS), "drive.max_angular_accel_rps2": (0, 5000, _POS),
    "drive.deadman_s": (0, 60, _POS),
    "ranging.pixel_sigma_px": (0, 1000, _POS),
    "fleet.blend": (0, 1, False), "fleet.max_age_s": (0, 600, _POS), "fleet.lease_s": (0, 3600, _POS),
    "fleet.bearing_sigma_deg": (0, 180, _POS), "fleet.max_gap_m": (0, 100, False), "fleet.gate_m": (0, 1000, _POS),
    "fleet.switch_penalty_m": (0, 1000, False), "fleet.max_position_m": (0, 1e7, _POS),
    "fleet.min_std_m": (0, 1, _POS), "fleet.max_std_m": (0, 1e4, _POS), "detector.timeout_s": (0, 3600, _POS),
    "map.resolution_m": (0, 10, _POS), "map.size_m": (0, 10000, _POS), "map.search_clearance_m": (0, 100, False),
}


def _range_problems(cfg: MissionConfig) -> list[str]:
    found = []
    for key, (lo, hi, low_excluded) in RANGES.items():
        value: Any = cfg
        for part in key.split("."):
            value = getattr(value, part, None)
        if not isinstance(value, int | float) or isinstance(value, bool):
            continue
        if (value <= lo if low_excluded else value < lo) or value > hi:
            low = f"above {lo:g}" if low_excluded else f"at least {lo:g}"
            found.append(f"{key}: must be {low} and at most {hi:g} (got {value!r})")
    return found


def _check(cfg: MissionConfig, where: str, problems: list[str]) -> None:
    """Checks across keys (each key's type and sign are checked while building)."""
    from app.transport.registry import TRANSPORTS
    from perception.ranging.registry import RANGING_SOURCES

    found: list[str] = _range_problems(cfg) if not problems else []
    if not problems and not found:
        f, t = cfg.follow, cfg.tracking
        if f.min_distance_m >= f.standoff_m:
            found.append(f"follow.min_distance_m ({f.min_distance_m}) must be below follow.standoff_m "
                         f"({f.standoff_m})")
        if cfg.detector.target_class not in ("", "person", "robot"):
            found.append(f"detector.target_class: must be 'person', 'robot' or '' (the scenario's target kind), not "
                         f"{cfg.detector.target_class!r}")
        if t.tracker not in ("kcf", "csrt", "mil"):
            found.append(f"tracking.tracker: unknown tracker {t.tracker!r} (known: kcf, csrt, mil)")
        if not 0 < cfg.target.coast_s <= cfg.target.forget_s:
            found.append(f"target.coast_s ({cfg.target.coast_s}) must be > 0 and at most target.forget_s "
                         f"({cfg.target.forget_s})")
        if cfg.ranging.source not in RANGING_SOURCES:
            found.append(f"ranging.source: unknown source {cfg.ranging.source!r} "
                         f"(known: {', '.join(sorted(RANGING_SOURCES))})")
        if cfg.ranging.stereo_centre not in ("features", "legs"):
            found.append(f"ranging.stereo_centre: must be 'features' or 'legs', not {cfg.ranging.stereo_centre!r}")
        if cfg.fleet.transport not in TRANSPORTS:
            found.append(f"fleet.transport: unknown transport {cfg.fleet.transport!r} "
                         f"(known: {', '.join(sorted(TRANSPORTS))})")
        if cfg.fleet.min_std_m >= cfg.fleet.max_std_m:
            found.append(f"fleet.min_std_m ({cfg.fleet.min_std_m}) must be below fleet.max_std_m "
                         f"({cfg.fleet.max_std_m})")
        if cfg.fleet.fusion not in ("map", "ci"):
            found.append(f"fleet.fusion: must be 'map' or 'ci', not {cfg.fleet.fusion!r}")
        m = cfg.map
        if m.enabled and not (0 < m.resolution_m < m.size_m and (m.size_m / m.resolution_m) ** 2 <= 16e6):
            found.append(f"map: resolution_m ({m.resolution_m}) and size_m ({m.size_m}) must give 1 to 16 million "
                         "cells")
    problems.extend(f"{where}{p}" for p in found)


def load_mission_config(path: str | Path | None, scenario_mission: dict[str, Any] | None = None) -> MissionConfig:
    """A config file (if given) layered over the scenario's ``[mission]`` table over the defaults."""
    merged: dict[str, Any] = {}
    for layer in (scenario_mission or {}, _read(path) if path else {}):
        merged = _merge(merged, layer)
    return mission_config(merged, str(path) if path else "scenario [mission]")


def _read(path: str | Path) -> dict[str, Any]:
    p = Path(path)
    try:
        return tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ConfigError([f"no config file at {p}"], str(p)) from None
    except IsADirectoryError:
        raise ConfigError(["is a directory, not a config file"], str(p)) from None
    except UnicodeDecodeError as exc:
        raise ConfigError([f"not UTF-8 text (byte {exc.start}); TOML files must be UTF-8"], str(p)) from None
    except OSError as exc:
        raise ConfigError([f"cannot read the file ({exc.strerror or exc})"], str(p)) from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError([f"not valid TOML: {exc}"], str(p)) from None
