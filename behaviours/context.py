"""What the mission's behaviours share: the perception components of one robot and its blackboard namespace.

Behaviours stay thin: they read and write declared blackboard keys and call these components.
Components are built once, from config, before the first tick (a missing model fails here, not
in the middle of a mission).
"""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

import py_trees

from perception.frames import CameraInfo

# Blackboard keys, relative to the robot's namespace ("/<robot>/..."). Every value that one behaviour hands to
# another goes through one of these; ``PER_FRAME`` ones are cleared on a skipped frame.
FRAME = "frame"  # FrameBundle of this tick
CLOCK = "clock"  # time of this tick, s (the mission clock: the frame's time)
FRAME_LAST_GOOD_T = "frame/last_good_t"  # time of the last frame that passed CheckFrame
FRAME_SKIPPED = "frame/skipped"  # frames skipped so far
ROBOT_POSE = "robot/pose"  # np.ndarray [x, y, theta] from the localisation filter
ROBOT_COV = "robot/cov"
LOCALISATION_OK = "robot/localisation_ok"
TARGET_BOX = "target/box"  # Box | None this tick
TARGET_SOURCE = "target/source"  # "detector" | "tracker" | "reinit" | None
TARGET_LOCKED = "target/locked"
TARGET_STATUS = "target/status"  # perception.target_state: waiting | tracking | reacquiring | coasting | lost
TARGET_EVER_SEEN = "target/ever_seen"
TARGET_LAST_SEEN_T = "target/last_seen_t"  # time of the last tick with a box
TRACKER = "target/tracker"  # the locked tracker (perception.trackers), created at the first lock
DETECTIONS = "target/detections"  # detections of this tick (list, possibly empty), or None when not run
BODIES = "perception/bodies"  # every detection of this tick, any class (people and robots), or None when not run
VERIFY = "target/verification"  # VerificationResult | None
TARGET_WORLD = "target/world"  # WorldEstimate of this tick | None
TARGET_DEPTH = "target/depth"  # DepthSample of the box this tick | None
TARGET_ESTIMATE = "target/estimate"  # (mean xy, cov) from the target filter, None when too old
TARGET_VELOCITY = "target/velocity"  # (mean vxy, cov) from the target filter, with the estimate (None without)
TARGET_LAST_KNOWN = "target/last_known"  # (xy, t) of the last measured position
TARGET_LAST_VELOCITY = "target/last_velocity"  # (mean vxy, cov) from the target filter at that measurement
TARGET_RAY = "target/ray"  # world bearing Ray through the target's centre this tick | None
FLEET_ESTIMATE = "fleet/estimate"  # perception.fleet_fusion.FleetEstimate | None
FLEET_ASSIGNMENT = "fleet/assignment"  # {target: robot}
FLEET_PEERS = "fleet/peers"  # robots heard from within the lease
FLEET_TABLE = "fleet/table"  # {robot: its latest perception.fleet_fusion.Observation}, own included
FREE_SPACE = "obstacles/free_space"  # perception.obstacles.FreeSpace, rebuilt every avoid.map_every frames
STATIC_SPACE = "obstacles/static_space"  # FREE_SPACE without the detected bodies (what the map keeps)
OBSTACLE_MEMORY = "obstacles/memory"  # perception.obstacles.ObstacleMemory: obstacle points out of view
MAP_GRID = "map/grid"  # perception.mapping.grid.OccupancyGrid | None (map.enabled)
MAP_OBJECTS = "map/objects"  # perception.mapping.objects.ObjectsLayer | None
RECOVERY_PATH = "recovery/path"  # perception.mapping.planner.Path to the last known position | None
AVOID_STAGE = "avoid/stage"  # perception.avoidance stage of this tick
CMD_VELOCITY = "cmd/velocity"  # (vx, vy, wz) body frame
MODE = "mode"

# what one frame says: a skipped frame clears these, so no behaviour acts on the last frame's box
PER_FRAME = (TARGET_BOX, TARGET_SOURCE, DETECTIONS, BODIES, VERIFY, TARGET_WORLD, TARGET_DEPTH, TARGET_RAY,
             TARGET_ESTIMATE, TARGET_VELOCITY)


@dataclass
class Counters:
    reacquisitions: int = 0
    reinitialisations: int = 0
    verification_failures: int = 0
    detector_runs: int = 0
    skipped_frames: int = 0
    lost_events: int = 0
    fleet_sent: int = 0
    fleet_errors: int = 0
    recovery_attempts: int = 0
    # sensor and plugin faults survived (tests/faults): the tick carried on without what failed
    detector_errors: int = 0  # a detect call raised, or returned boxes that are not boxes (that answer dropped)
    detector_timeouts: int = 0  # a detection ran past the background detector's time-out (the worker is stuck)
    tracker_rejects: int = 0  # a tracker answer that is no box inside the image, or an update that raised
    silent_stops: int = 0  # the loop stopped this robot: its frames stopped coming while others' went on


@dataclass
class MissionContext:
    """One robot's components, built from config before the first tick. A component that carries data from one
    behaviour to another (the map, the obstacle memory) is also put on the blackboard (``seed_blackboard``),
    and the behaviours reach it there, through their declared keys."""

    robot: str
    camera: CameraInfo
    config: Any  # app.config.MissionConfig
    detector: Any  # perception.detectors.base.Detector
    tracker_factory: Any  # () -> Tracker
    verifier: Any  # perception.verification.TrackVerifier
    appearance: Any  # perception.verification.AppearanceModel
    localiser: Any  # perception.localisation.Localiser
    target_filter: Any  # perception.target_filter.TargetFilter
    obstacle_config: Any  # perception.obstacles.ObstacleConfig
    target_class: str  # "person" | "robot"
    target_radius_m: float  # near surface to body centre, for projection
    target_height_m: float = 1.0  # how tall the target class stands (follow.keep_in_view)
    obstacle_memory: Any = None  # perception.obstacles.ObstacleMemory (seeds OBSTACLE_MEMORY)
    ranging: Any = None  # perception.ranging.base.RangingSource
    cameras: dict[str, CameraInfo] = field(default_factory=dict)  # all of the robot's cameras, by name
    transport: Any = None  # app.transport.Transport; None: this robot is alone
    fleet: Any = None  # perception.fleet_fusion.FleetFusion
    fleet_clock: Any = None  # () -> s: the time line messages are stamped and judged on
    world_map: Any = None  # perception.mapping.grid.OccupancyGrid | None (seeds MAP_GRID)
    map_objects: Any = None  # perception.mapping.objects.ObjectsLayer (seeds MAP_OBJECTS)
    background_detector: Any = None  # perception.detectors.background.BackgroundDetector; None: in the tick
    counters: Counters = field(default_factory=Counters)
    timings_ms: dict[str, float] = field(default_factory=lambda: defaultdict(float))

    @property
    def namespace(self) -> str:
        return f"/{self.robot}"

    def key(self, relative: str) -> str:
        return f"{self.namespace}/{relative}"

    def seed_blackboard(self) -> None:
        """Put the shared components on the blackboard before the first tick."""
        client = py_trees.blackboard.Client(name=f"{self.robot}/setup", namespace=self.namespace)
        for key, value in ((OBSTACLE_MEMORY, self.obstacle_memory), (MAP_GRID, self.world_map),
                           (MAP_OBJECTS, self.map_objects), (FLEET_TABLE, {}), (TRACKER, None)):
            client.register_key(key=key, access=py_trees.common.Access.WRITE)
            client.set(key, value, overwrite=True)


class Stopwatch:
    """Adds the wall time of a block to ``ctx.timings_ms[name]`` (per-stage latency in the report)."""

    def __init__(self, ctx: MissionContext, name: str) -> None:
        self.ctx, self.name = ctx, name

    def __enter__(self) -> Stopwatch:
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc: object) -> None:
        self.ctx.timings_ms[self.name] += 1000.0 * (time.perf_counter() - self.t0)


class MissionBehaviour(py_trees.behaviour.Behaviour):
    """A behaviour with a blackboard client in its robot's namespace and declared keys."""

    READS: tuple[str, ...] = ()
    WRITES: tuple[str, ...] = ()

    def __init__(self, name: str, ctx: MissionContext) -> None:
        super().__init__(name=name)
        self.ctx = ctx
        self.bb = self.attach_blackboard_client(name=name, namespace=ctx.namespace)
        for k in self.READS:
            self.bb.register_key(key=k, access=py_trees.common.Access.READ)
        for k in self.WRITES:
            self.bb.register_key(key=k, access=py_trees.common.Access.WRITE)

    def get(self, key: str, default: Any = None) -> Any:
        try:
            return self.bb.get(key)
        except KeyError:
            return default

    def set(self, key: str, value: Any) -> None:
        self.bb.set(key, value, overwrite=True)
