"""One robot's runner: its components and behaviour tree, built before the first tick, and one tick of it.

``build_context`` builds every component of a robot from its config (a missing model fails here, not
in the middle of a mission); ``make_robot_run`` grows the mission tree over it; ``tick_robot`` ticks
the tree on one frame bundle and returns the tick's trace line (without ground truth: that is
``app.run_metrics``'s). Nothing here knows where frames come from or where commands go (see
``app.robot_io``), and nothing imports the simulator.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

from app.config import ConfigError, DetectorConfig, MissionConfig
from app.fleet_link import FleetLink, fleet_limits, rejected_counts
from app.tree_log import TreeStatusLog
from behaviours.context import (
    CLOCK,
    CMD_VELOCITY,
    DETECTIONS,
    FLEET_ASSIGNMENT,
    FLEET_ESTIMATE,
    FLEET_PEERS,
    FRAME,
    MODE,
    ROBOT_POSE,
    TARGET_BOX,
    TARGET_ESTIMATE,
    TARGET_RAY,
    TARGET_SOURCE,
    TARGET_STATUS,
    VERIFY,
    MissionContext,
)
from behaviours.tree import build_mission_tree
from perception.detectors.background import BackgroundDetector
from perception.detectors.registry import create_detector, detector_options
from perception.fleet_fusion import FleetFusion
from perception.frames import CameraInfo, FrameBundle
from perception.localisation import Localiser, LocaliserConfig
from perception.obstacles import ObstacleConfig, ObstacleMemory
from perception.ranging.registry import create_ranging, ranging_options
from perception.target_filter import TargetFilter, TargetFilterConfig
from perception.trackers.registry import create_tracker
from perception.verification import AppearanceModel, TrackVerifier, VerifierConfig

TARGET_RADIUS_M = {"robot": 0.19, "person": 0.13}
TARGET_HEIGHT_M = {"robot": 0.5, "person": 1.75}  # follow.keep_in_view: the whole target in the camera's view


def build_context(robot: str, camera: CameraInfo, config: MissionConfig, target_class: str,
                  start_pose: tuple[float, float, float], detector: Any = None,
                  tracker_factory: Callable[[], Any] | None = None,
                  cameras: dict[str, CameraInfo] | None = None, live: bool = False) -> MissionContext:
    """Every component of one robot, built before the first tick (a missing model fails here).

    ``config`` is this robot's (``MissionConfig.for_robot``); ``cameras`` all of its cameras by name. ``live``: the
    loop is paced on the wall clock, and the background detector's results are read as soon as they are done
    (otherwise ``detector.latency_ticks`` after their frame, for a run that does not depend on the machine).
    """
    d, t = config.detector, config.tracking
    if detector is None:
        detector = create_detector(d.plugin, **detector_kwargs(d))
    background = None
    if d.latency_ticks > 0:
        background = BackgroundDetector(detector, None if live else d.latency_ticks, timeout_s=d.timeout_s)
    return MissionContext(
        robot=robot, camera=camera, config=config, detector=detector, background_detector=background,
        tracker_factory=tracker_factory or (lambda: create_tracker(t.tracker, **_tracker_options(t))),
        verifier=TrackVerifier(VerifierConfig(hamming_max=t.hamming_max, iou_min=t.iou_min, fail_limit=t.fail_limit,
                                              period=t.verify_period)),
        appearance=AppearanceModel(threshold=t.appearance_min),
        localiser=Localiser(start_pose, LocaliserConfig(marker_timeout_s=config.watchdog.localisation_timeout_s)),
        target_filter=TargetFilter(TargetFilterConfig(max_coast_s=config.target.forget_s,
                                                         accel_std_mps2=config.target.accel_std_mps2)),
        obstacle_config=ObstacleConfig(), obstacle_memory=ObstacleMemory(persist_s=config.avoid.memory_persist_s),
        target_class=target_class, target_radius_m=TARGET_RADIUS_M.get(target_class, 0.15),
        target_height_m=TARGET_HEIGHT_M.get(target_class, 1.0),
        ranging=_ranging(config, cameras or {camera.name: camera}), cameras=dict(cameras or {camera.name: camera}),
        **_map_layers(config, start_pose),
    )


def _map_layers(config: MissionConfig, start_pose) -> dict[str, Any]:
    if not config.map.enabled:
        return {}
    from perception.mapping.grid import GridConfig, OccupancyGrid
    from perception.mapping.objects import ObjectsLayer

    half = config.map.size_m / 2.0
    x, y = float(start_pose[0]), float(start_pose[1])
    grid = OccupancyGrid(GridConfig(resolution_m=config.map.resolution_m, size_m=(config.map.size_m,) * 2,
                                    origin_m=(x - half, y - half)))
    return {"world_map": grid, "map_objects": ObjectsLayer()}


PROJECT_ROOT = Path(__file__).resolve().parent.parent
# a plugin whose models are not ONNX gets its own committed model when detector.model is left at its default
# a plugin's own model and thresholds, used where the config leaves DetectorConfig's (the simulator YOLO's)
PLUGIN_DEFAULTS: dict[str, dict[str, Any]] = {
    "cascade": {"model": "models/person_lbp_cascade.xml"},
    "blazepose_onnx": {"model": "models/person_blazepose.onnx", "conf_threshold": 0.75, "iou_threshold": 0.3},
}


def detector_kwargs(d: DetectorConfig, model: str | None = None, threads: int | None = None) -> dict[str, Any]:
    """What the mission gives the detector plugin ``d.plugin``: the config's settings, the plugin's own
    defaults where the config has DetectorConfig's, only the keys the plugin takes."""
    own = PLUGIN_DEFAULTS.get(d.plugin, {})

    def pick(key: str, value: Any) -> Any:
        return own.get(key, value) if value == getattr(DetectorConfig, key) else value

    offered = {"model_path": resolve_model_path(model or pick("model", d.model)),
               "conf_threshold": pick("conf_threshold", d.conf_threshold),
               "iou_threshold": pick("iou_threshold", d.iou_threshold),
               "threads": d.threads if threads is None else threads, "providers": list(d.providers)}
    accepted = set(detector_options(d.plugin))
    return {k: v for k, v in offered.items() if k in accepted}


def resolve_model_path(path: str) -> str:
    """A relative model path as given when it exists from here, else from the project root (where the
    committed models live), so ``target-tracker run`` works from any directory."""
    p = Path(path)
    if p.is_absolute() or p.exists() or not (PROJECT_ROOT / p).exists():
        return str(p)
    return str(PROJECT_ROOT / p)


def calibrated_cameras(cams: dict[str, CameraInfo], config: MissionConfig) -> dict[str, CameraInfo]:
    """The robot's cameras with the intrinsics of ``config.calibration`` in place of the rig's (mounts kept)."""
    import dataclasses

    from perception.calibration import CalibrationError
    from perception.calibration.calibration_file import load_calibration

    try:
        cal = load_calibration(config.calibration)
        names = [config.camera]
        if cal.stereo is not None:
            names.append(config.ranging.right_camera)
            pairs = zip(names, (cal.camera("left"), cal.camera("right")), strict=True)
        else:
            pairs = zip(names, (cal.camera(),), strict=True)
        out = dict(cams)
        for name, c in pairs:
            if name not in cams:
                raise CalibrationError(f"the robot has no camera {name!r} to calibrate")
            old = cams[name]
            if (c.width, c.height) != (old.width, old.height):
                raise CalibrationError(f"camera {name!r} is {old.width}x{old.height}, the calibration is for "
                                       f"{c.width}x{c.height}")
            new = c.camera_info(old.mount_m, old.yaw_rad, old.modality, name)
            out[name] = dataclasses.replace(old, model=new.model, fx=new.fx, fy=new.fy, cx=new.cx, cy=new.cy,
                                            xi=new.xi)
        return out
    except (CalibrationError, OSError) as exc:
        raise ConfigError([f"calibration {config.calibration}: {exc}"], "calibration") from None


def _ranging(config: MissionConfig, cameras: dict[str, CameraInfo]) -> Any:
    r = config.ranging
    offered = {"pixel_sigma_px": r.pixel_sigma_px, "right_camera": r.right_camera, "cameras": cameras,
               "stereo_centre": r.stereo_centre}
    accepted = set(ranging_options(r.source))
    return create_ranging(r.source, **{k: v for k, v in offered.items() if k in accepted})


def attach_fleet(ctx: MissionContext, transport: Any, clock: Callable[[], float]) -> None:
    """Give a robot its fleet link and fusion (before ``make_robot_run``: the tree grows a Fleet branch)."""
    fc = ctx.config.fleet
    limits = fleet_limits(fc)  # plausibility of what peers send (issue 22)
    ctx.transport = FleetLink(transport, clock, fc.max_age_s, limits)
    ctx.fleet_clock = clock
    ctx.fleet = FleetFusion(mode=fc.fusion, max_age_s=fc.max_age_s, bearing_sigma_deg=fc.bearing_sigma_deg,
                            max_gap_m=fc.max_gap_m, gate_m=fc.gate_m, switch_penalty_m=fc.switch_penalty_m,
                            blend=fc.blend, max_position_m=limits.max_position_m)


def _tracker_options(t: Any) -> dict[str, Any]:
    return {"desc_pca": "gray", "compressed_size": 1} if t.tracker == "kcf" and t.kcf_grey_features else {}


@dataclass
class RobotRun:
    ctx: MissionContext
    tree: py_trees.trees.BehaviourTree
    reader: Any  # blackboard client reading the robot's outputs
    snapshot: py_trees.visitors.SnapshotVisitor = field(default_factory=py_trees.visitors.SnapshotVisitor)
    tree_log: TreeStatusLog = field(default_factory=TreeStatusLog)  # the trace's "tree" field (app/tree_log.py)


def _reader(ctx: MissionContext) -> Any:
    client = py_trees.blackboard.Client(name=f"{ctx.robot}/runner", namespace=ctx.namespace)
    for key in (FRAME, CLOCK):
        client.register_key(key=key, access=py_trees.common.Access.WRITE)
    for key in (CMD_VELOCITY, MODE, TARGET_BOX, TARGET_ESTIMATE, TARGET_SOURCE, TARGET_STATUS, ROBOT_POSE,
                VERIFY, DETECTIONS, TARGET_RAY, FLEET_ESTIMATE, FLEET_ASSIGNMENT, FLEET_PEERS):
        client.register_key(key=key, access=py_trees.common.Access.READ)
    return client


def make_robot_run(ctx: MissionContext) -> RobotRun:
    root = build_mission_tree(ctx)
    tree = py_trees.trees.BehaviourTree(root)
    ctx.seed_blackboard()
    run = RobotRun(ctx, tree, _reader(ctx))
    tree.visitors.append(run.snapshot)
    tree.setup()
    return run


def _read(client: Any, key: str) -> Any:
    try:
        return client.get(key)
    except (KeyError, AttributeError):
        return None


def tick_robot(run: RobotRun, bundle: FrameBundle, clock: float | None = None) -> dict[str, Any]:
    """Tick one robot's tree on one bundle; returns its trace line (without ground truth)."""
    c = run.reader
    c.set(FRAME, bundle, overwrite=True)
    c.set(CLOCK, bundle.t if clock is None else clock, overwrite=True)
    run.ctx.timings_ms.clear()
    t0 = time.perf_counter()
    run.tree.tick()
    tick_ms = 1000.0 * (time.perf_counter() - t0)
    est = _read(c, TARGET_ESTIMATE)
    box = _read(c, TARGET_BOX)
    ver = _read(c, VERIFY)
    pose = _read(c, ROBOT_POSE)
    dets = _read(c, DETECTIONS)
    cmd = _read(c, CMD_VELOCITY) or (0.0, 0.0, 0.0)
    return {
        "t": bundle.t, "tick": bundle.tick, "robot": run.ctx.robot,
        "tree_status": run.tree.root.status.value, "mode": _read(c, MODE) or "detecting",
        "target_est": None if est is None else [float(est[0][0]), float(est[0][1])],
        "target_box": None if box is None else [round(float(v), 1) for v in box],
        "target_source": _read(c, TARGET_SOURCE), "target_status": _read(c, TARGET_STATUS),
        "hamming": None if ver is None else ver.hamming, "iou": None if ver is None or ver.iou is None
        else round(float(ver.iou), 3),
        "detections": None if dets is None else len(dets),
        "robot_pose": None if pose is None else [float(v) for v in pose],
        "cmd": [round(float(v), 4) for v in cmd], "tick_ms": round(tick_ms, 3),
        "stage_ms": {k: round(v, 3) for k, v in run.ctx.timings_ms.items()},
        "tree": run.tree_log.changes(run.tree.root, run.snapshot.visited),
        "target_cov": None if est is None else _cov_list(est[1]),
        **_fleet_fields(run, c),
    }


def _cov_list(cov: Any) -> list[list[float]]:
    return [[round(float(v), 6) for v in row[:2]] for row in np.asarray(cov, float)[:2]]


def _fleet_fields(run: RobotRun, c: Any) -> dict[str, Any]:
    ray = _read(c, TARGET_RAY)
    out: dict[str, Any] = {"target_ray": None if ray is None else _ray_dict(run.ctx.robot, ray)}
    if run.ctx.transport is None:
        return out
    fused = _read(c, FLEET_ESTIMATE)
    out.update({
        "fleet_est": None if fused is None else [float(fused.xy[0]), float(fused.xy[1])],
        "fleet_cov": None if fused is None else _cov_list(fused.cov),
        "fleet_sources": None if fused is None else {k: round(float(v), 4) for k, v in fused.sources.items()},
        "fleet_rays": [] if fused is None else [_ray_dict(r, ray) for r, ray in fused.rays],
        "fleet_assignment": _read(c, FLEET_ASSIGNMENT) or {},
        "fleet_peers": _read(c, FLEET_PEERS) or [],
        "fleet_t": round(float(run.ctx.fleet_clock()), 4),  # the fleet's time line (wall time across processes)
        "fleet_rejected": rejected_counts(run.ctx.transport.stats),  # running count by reason
    })
    return out


def _ray_dict(robot: str, ray: Any) -> dict[str, Any]:
    return {"robot": robot, "origin": [round(float(v), 4) for v in ray.origin],
            "direction": [round(float(v), 5) for v in ray.direction]}


