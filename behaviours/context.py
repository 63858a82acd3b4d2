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

# Blackboard keys, relative to the robot's namespace ("/<robot>/...").
FRAME = "frame"  # FrameBundle of this tick
CLOCK = "clock"  # time of this tick, s
ROBOT_POSE = "robot/pose"  # np.ndarray [x, y, theta] from the localisation filter
ROBOT_COV = "robot/cov"
LOCALISATION_OK = "robot/localisation_ok"
TARGET_BOX = "target/box"  # Box | None this tick
TARGET_SOURCE = "target/source"  # "detector" | "tracker" | "reinit" | None
TARGET_LOCKED = "target/locked"
TARGET_STATUS = "target/status"  # "waiting" | "tracking" | "reacquiring" | "unseen" | "lost"
TARGET_EVER_SEEN = "target/ever_seen"
DETECTIONS = "target/detections"  # detections of this tick (list, possibly empty), or None when not run
VERIFY = "target/verification"  # VerificationResult | None
TARGET_WORLD = "target/world"  # WorldEstimate of this tick | None
TARGET_DEPTH = "target/depth"  # DepthSample of the box this tick | None
TARGET_ESTIMATE = "target/estimate"  # (mean xy, cov) from the target filter, None when too old
TARGET_LAST_KNOWN = "target/last_known"  # (xy, t) of the last measured position
TARGET_RAY = "target/ray"  # world bearing Ray through the target's centre this tick | None
FLEET_ESTIMATE = "fleet/estimate"  # perception.fleet_fusion.FleetEstimate | None
FLEET_ASSIGNMENT = "fleet/assignment"  # {target: robot}
FLEET_PEERS = "fleet/peers"  # robots heard from within the lease
FREE_SPACE = "obstacles/free_space"
CMD_VELOCITY = "cmd/velocity"  # (vx, vy, wz) body frame
MODE = "mode"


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


@dataclass
class MissionContext:
    """One robot's components, shared by its behaviours."""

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
    obstacle_memory: Any = None  # perception.obstacles.ObstacleMemory
    ranging: Any = None  # perception.ranging.base.RangingSource
    cameras: dict[str, CameraInfo] = field(default_factory=dict)  # all of the robot's cameras, by name
    transport: Any = None  # app.transport.Transport; None: this robot is alone
    fleet: Any = None  # perception.fleet_fusion.FleetFusion
    fleet_clock: Any = None  # () -> s: the time line messages are stamped and judged on
    fleet_table: dict[str, Any] = field(default_factory=dict)  # robot -> its latest fleet_fusion.Observation
    world_map: Any = None  # perception.mapping.grid.OccupancyGrid | None
    map_objects: Any = None  # perception.mapping.objects.ObjectsLayer (the target's last known position)
    tracker: Any = None
    counters: Counters = field(default_factory=Counters)
    timings_ms: dict[str, float] = field(default_factory=lambda: defaultdict(float))

    @property
    def namespace(self) -> str:
        return f"/{self.robot}"

    def key(self, relative: str) -> str:
        return f"{self.namespace}/{relative}"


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
