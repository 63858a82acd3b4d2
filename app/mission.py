"""The mission runner: sources, one behaviour tree per robot, the tick loop, the trace and the report.

``run_mission`` drives the simulator (commands go back to the simulated robots) or a recorded
fixture stream (commands are computed and logged but the recorded robot moves as it did). One
trace line per robot per tick (see DESIGN.md) and a report with the Luo paper's RMSE (eq. 7).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import py_trees
from tqdm import tqdm

from app.config import ConfigError, DetectorConfig, MissionConfig
from app.fleet_link import FleetLink
from app.transport.inprocess import InProcessBus, InProcessTransport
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
from perception.detectors.registry import create_detector, detector_options
from perception.fleet_fusion import FleetFusion
from perception.frames import CameraInfo, FrameBundle
from perception.fusion import mean_nees, nees_bounds
from perception.localisation import Localiser, LocaliserConfig
from perception.obstacles import ObstacleConfig, ObstacleMemory
from perception.ranging.registry import create_ranging, ranging_options
from perception.target_filter import TargetFilter, TargetFilterConfig
from perception.trackers.registry import create_tracker
from perception.verification import AppearanceModel, TrackVerifier, VerifierConfig
from sim_fixtures.scenario import Scenario
from sim_fixtures.simulator import Simulator

TARGET_RADIUS_M = {"robot": 0.19, "person": 0.13}


class MissionObserver(Protocol):
    """Something that watches a mission run (the rerun recorder): it never changes what the robots do."""

    def start(self, scenario: Scenario, runs: dict[str, RobotRun], cameras: dict[str, dict[str, CameraInfo]]
              ) -> None: ...

    def tick(self, lines: dict[str, dict[str, Any]], bundles: dict[str, FrameBundle], runs: dict[str, RobotRun]
             ) -> None: ...

    def close(self, report: dict[str, Any]) -> None: ...


class RateKeeper:
    """Fixed-rate ticking for live runs (counts overruns); a no-op in simulation, which runs flat out."""

    def __init__(self, rate_hz: float, realtime: bool) -> None:
        self.period, self.realtime = 1.0 / rate_hz, realtime
        self.next_t = time.perf_counter() + self.period
        self.overruns = 0

    def wait(self) -> None:
        if not self.realtime:
            return
        now = time.perf_counter()
        if now > self.next_t:
            self.overruns += 1
            self.next_t = now + self.period
            return
        time.sleep(self.next_t - now)
        self.next_t += self.period


def build_context(robot: str, camera: CameraInfo, config: MissionConfig, target_class: str,
                  start_pose: tuple[float, float, float], detector: Any = None,
                  tracker_factory: Callable[[], Any] | None = None,
                  cameras: dict[str, CameraInfo] | None = None) -> MissionContext:
    """Every component of one robot, built before the first tick (a missing model fails here).

    ``config`` is this robot's (``MissionConfig.for_robot``); ``cameras`` all of its cameras by name.
    """
    d, t = config.detector, config.tracking
    if detector is None:
        model = PLUGIN_DEFAULT_MODELS.get(d.plugin, d.model) if d.model == DetectorConfig.model else d.model
        offered = {"model_path": resolve_model_path(model), "conf_threshold": d.conf_threshold,
                   "iou_threshold": d.iou_threshold, "threads": d.threads, "providers": list(d.providers)}
        accepted = set(detector_options(d.plugin))
        detector = create_detector(d.plugin, **{k: v for k, v in offered.items() if k in accepted})
    return MissionContext(
        robot=robot, camera=camera, config=config, detector=detector,
        tracker_factory=tracker_factory or (lambda: create_tracker(t.tracker, **_tracker_options(t))),
        verifier=TrackVerifier(VerifierConfig(hamming_max=t.hamming_max, iou_min=t.iou_min, fail_limit=t.fail_limit,
                                              period=t.verify_period)),
        appearance=AppearanceModel(threshold=t.appearance_min),
        localiser=Localiser(start_pose, LocaliserConfig()),
        target_filter=TargetFilter(TargetFilterConfig()),
        obstacle_config=ObstacleConfig(), obstacle_memory=ObstacleMemory(),
        target_class=target_class, target_radius_m=TARGET_RADIUS_M.get(target_class, 0.15),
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
PLUGIN_DEFAULT_MODELS = {"cascade": "models/person_lbp_cascade.xml"}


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
    ctx.transport = FleetLink(transport)
    ctx.fleet_clock = clock
    ctx.fleet = FleetFusion(mode=fc.fusion, max_age_s=fc.max_age_s, bearing_sigma_deg=fc.bearing_sigma_deg,
                            max_gap_m=fc.max_gap_m, gate_m=fc.gate_m, switch_penalty_m=fc.switch_penalty_m)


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
    })
    return out


def _ray_dict(robot: str, ray: Any) -> dict[str, Any]:
    return {"robot": robot, "origin": [round(float(v), 4) for v in ray.origin],
            "direction": [round(float(v), 5) for v in ray.direction]}


def _truth_fields(line: dict[str, Any], bundle: FrameBundle, camera: str) -> None:
    truth = bundle.truth
    if truth is None:
        return
    tgt = truth.actors.get("target")
    line["target_gt"] = None if tgt is None else [tgt.x, tgt.y]
    line["robot_pose_gt"] = list(truth.robot_pose)
    line["collision"] = truth.collision
    line["collisions"] = list(truth.collisions)
    boxes = {b.actor: b for b in truth.boxes.get(camera, [])}
    tb = boxes.get("target")
    line["target_visible"] = bool(tb is not None and tb.box is not None and tb.visible_fraction >= 0.3)
    line["target_box_gt"] = None if tb is None or tb.box is None else list(tb.box)
    line["others_gt"] = {k: [v.x, v.y] for k, v in truth.actors.items() if k != "target"}


def summarise(lines: list[dict[str, Any]], loop_ms: list[float], wall_s: float, overruns: int,
              counters: dict[str, Any]) -> dict[str, Any]:
    """The report: Luo eq. 7 RMSE over ticks with an estimate, coverage, reacquisition times, collisions."""
    with_est = [ln for ln in lines if ln["target_est"] is not None and ln.get("target_gt") is not None]
    err = [math.dist(ln["target_est"], ln["target_gt"]) for ln in with_est]
    on_target = [ln for ln in with_est if _on_target(ln)]
    collision_ticks = sum(bool(ln.get("collision")) for ln in lines)
    events = sum(1 for a, b in zip([False] + lines[:-1], lines, strict=False)
                 if b.get("collision") and not (a and a.get("collision")))
    dt = (lines[1]["t"] - lines[0]["t"]) if len(lines) > 1 else 0.0
    return {
        "ticks": len(lines),
        "rmse_m": float(np.sqrt(np.mean(np.square(err)))) if err else None,
        "max_error_m": float(max(err)) if err else None,
        "estimate_coverage": len(with_est) / len(lines) if lines else 0.0,
        "on_target_share": len(on_target) / len(with_est) if with_est else None,
        "reacquisitions": counters.get("reacquisitions", 0),
        "reacquisition_delays_s": _reacquisition_delays(lines),
        "time_without_target_s": sum(ln["target_box"] is None for ln in lines if ln.get("target_visible")) * dt,
        "time_lost_s": sum(ln["mode"] == "lost" for ln in lines) * dt,
        "modes_s": {m: sum(ln["mode"] == m for ln in lines) * dt for m in sorted({ln["mode"] for ln in lines})},
        "collisions": events, "collision_ticks": collision_ticks,
        "loop_hz": 1000.0 / float(np.median(loop_ms)) if loop_ms else None,
        "loop_ms_median": float(np.median(loop_ms)) if loop_ms else None,
        "loop_ms_p95": float(np.percentile(loop_ms, 95)) if loop_ms else None,
        "stage_ms_mean": _stage_means(lines),
        "overruns": overruns, "wall_s": wall_s, "counters": counters,
        "nees": _nees(lines, "target_est", "target_cov"),
        **_fleet_summary(lines),
    }


def _nees(lines: list[dict[str, Any]], est_key: str, cov_key: str) -> dict[str, Any] | None:
    """Mean NEES of an estimate against the simulator's truth, with its 95 % band: is the covariance honest?"""
    rows = [ln for ln in lines if ln.get(est_key) is not None and ln.get(cov_key) is not None
            and ln.get("target_gt") is not None]
    if not rows:
        return None
    err = np.array([np.subtract(ln[est_key], ln["target_gt"]) for ln in rows])
    covs = np.array([ln[cov_key] for ln in rows], float)
    lo, hi = nees_bounds(len(rows))
    value = mean_nees(err, covs)
    # consecutive ticks are correlated, so the band (for independent samples) is optimistic: shown as a guide
    return {"mean": value, "n": len(rows), "band95": [lo, hi], "honest": bool(lo <= value <= hi)}


def _fleet_summary(lines: list[dict[str, Any]]) -> dict[str, Any]:
    if not any("fleet_est" in ln for ln in lines):
        return {}
    with_est = [ln for ln in lines if ln.get("fleet_est") is not None and ln.get("target_gt") is not None]
    err = [math.dist(ln["fleet_est"], ln["target_gt"]) for ln in with_est]
    # the agreed state while the robot heard its peers (after a peer stops, a robot is on its own)
    last = next((ln for ln in reversed(lines) if ln.get("fleet_est") is not None and ln.get("fleet_peers")), None)
    return {"fleet": {
        "rmse_m": float(np.sqrt(np.mean(np.square(err)))) if err else None,
        "coverage": len(with_est) / len(lines) if lines else 0.0,
        "nees": _nees(lines, "fleet_est", "fleet_cov"),
        "following_fleet_s": sum(ln["mode"] == "following_fleet" for ln in lines) * (
            (lines[1]["t"] - lines[0]["t"]) if len(lines) > 1 else 0.0),
        "final_estimate": None if last is None else last["fleet_est"],
        "final_assignment": None if last is None else last["fleet_assignment"],
    }}


def _on_target(line: dict[str, Any]) -> bool:
    est, gt = line["target_est"], line["target_gt"]
    d_target = math.dist(est, gt)
    others = [math.dist(est, p) for p in line.get("others_gt", {}).values()]
    return d_target < 0.6 and all(d_target < o for o in others)


def _reacquisition_delays(lines: list[dict[str, Any]]) -> list[float]:
    """For each stretch without the target: time from its return into view to the tree having it again."""
    delays, waiting_since, gone = [], None, False
    for ln in lines:
        has = ln["target_box"] is not None
        if not has and not ln.get("target_visible", False):
            gone, waiting_since = True, None
        elif gone and not has and ln.get("target_visible", False) and waiting_since is None:
            waiting_since = ln["t"]
        if gone and has:
            if waiting_since is not None:
                delays.append(round(ln["t"] - waiting_since, 3))
            elif ln.get("target_visible", False):
                delays.append(0.0)
            gone, waiting_since = False, None
    return delays


def _stage_means(lines: list[dict[str, Any]]) -> dict[str, float]:
    keys = sorted({k for ln in lines for k in ln.get("stage_ms", {})})
    return {k: float(np.mean([ln["stage_ms"].get(k, 0.0) for ln in lines])) for k in keys}


def target_class_of(scenario: Scenario, config: MissionConfig) -> str:
    if config.detector.target_class:
        return config.detector.target_class
    return "person" if scenario.target.kind == "human" else "robot"


def run_mission(scenario: Scenario, config: MissionConfig, *, max_ticks: int | None = None,
                trace: Path | None = None, report: Path | None = None, progress: bool = False,
                realtime: bool = False, source: Iterator[dict[str, FrameBundle]] | None = None,
                cameras: dict[str, dict[str, CameraInfo]] | None = None,
                detector_factory: Callable[[str], Any] | None = None,
                tracker_factory: Callable[[str], Callable[[], Any]] | None = None,
                on_tick: Callable[[dict[str, Any], dict[str, FrameBundle]], None] | None = None,
                before_tick: Callable[[str, FrameBundle], None] | None = None,
                observers: Sequence[MissionObserver] = (), robots: Sequence[str] | None = None,
                transport_factory: Callable[[str, Callable[[], float]], Any] | None = None) -> dict[str, Any]:
    """Run every robot's tree over the scenario; write the trace (JSON lines) and the report (JSON).

    ``robots``: the robots this process runs (default: all; the others stand still, or follow their
    scripted commands). ``transport_factory(robot, clock)``: each robot's fleet transport; by default,
    with several robots and ``fleet.enabled``, they share an in-process bus on the simulation clock.
    ``observers`` (e.g. the rerun recorder) see every robot's run before the first tick, each tick's
    trace lines and bundles, and the final report.
    """
    py_trees.blackboard.Blackboard.clear()
    sim = None if source is not None else Simulator(scenario)
    infos = sim.camera_infos() if sim else cameras
    if infos is None:
        raise ValueError("a source other than the simulator needs the robots' camera calibrations (cameras=...)")
    n = scenario.n_ticks if max_ticks is None else min(max_ticks, scenario.n_ticks)
    runs: dict[str, RobotRun] = {}
    bundles = sim.reset() if source is None else next(source)
    chosen = list(bundles) if robots is None else list(robots)
    unknown = sorted(set(chosen) - set(bundles)) + sorted(set(config.robots) - set(bundles))
    if unknown:
        raise ConfigError([f"no robot {r!r} in scenario {scenario.name!r} (robots: {', '.join(bundles)})"
                           for r in unknown], "robots")
    clock_t = [bundles[chosen[0]].t if chosen else 0.0]
    fleet_on = config.fleet.enabled and (transport_factory is not None or len(chosen) > 1)
    if fleet_on and transport_factory is None:
        bus = InProcessBus()

        def transport_factory(robot: str, clock: Callable[[], float]) -> Any:
            fc = config.for_robot(robot).fleet
            return InProcessTransport(robot, bus, clock=clock, lease_s=fc.lease_s)
    transports = []
    for name in chosen:
        rc = config.for_robot(name)
        cams = infos.get(name, {})
        if rc.calibration:
            cams = calibrated_cameras(cams, rc)
        if rc.camera not in cams:
            raise ConfigError([f"robot {name!r} has no camera {rc.camera!r} (has: {', '.join(sorted(cams))}); "
                               f"set camera in [mission.robots.{name}]"], "camera")
        spec = scenario.robot(name)
        det = detector_factory(name) if detector_factory else None
        trk = tracker_factory(name) if tracker_factory else None
        ctx = build_context(name, cams[rc.camera], rc, target_class_of(scenario, rc), spec.start_pose, det, trk,
                            cameras=cams)
        if fleet_on:
            transports.append(transport_factory(name, lambda: clock_t[0]))
            attach_fleet(ctx, transports[-1], getattr(transports[-1], "clock", lambda: clock_t[0]))
        runs[name] = make_robot_run(ctx)
    for obs in observers:
        obs.start(scenario, runs, infos)
    lines: list[dict[str, Any]] = []
    loop_ms: list[float] = []
    rate = RateKeeper(config.rate_hz, realtime)
    trace_f = trace.open("w") if trace else None
    lines_by_robot: dict[str, dict[str, Any]] = {}
    start = time.perf_counter()
    bar = tqdm(total=n, desc=f"mission {scenario.name}", unit="tick", disable=not progress)
    try:
        for k in range(n):
            if k > 0:
                cmds = {name: tuple(line["cmd"]) for name, line in lines_by_robot.items()}
                if sim is not None:
                    bundles = sim.step(cmds)
                else:
                    try:
                        bundles = next(source)
                    except StopIteration:
                        break
            lines_by_robot = {}
            t0 = time.perf_counter()
            for name, run in runs.items():
                b = bundles.get(name)
                if b is None:
                    continue
                clock_t[0] = b.t
                if before_tick:
                    before_tick(name, b)
                line = tick_robot(run, b)
                _truth_fields(line, b, run.ctx.config.camera)
                lines_by_robot[name] = line
            loop_ms.append(1000.0 * (time.perf_counter() - t0))
            for line in lines_by_robot.values():
                lines.append(line)
                if trace_f:
                    trace_f.write(json.dumps(line) + "\n")
            if on_tick:
                on_tick(lines_by_robot, bundles)
            for obs in observers:
                obs.tick(lines_by_robot, bundles, runs)
            bar.update(1)
            rate.wait()
    finally:
        bar.close()
        if trace_f:
            trace_f.close()
        for t in transports:
            t.close()
    counters = {name: vars(r.ctx.counters) for name, r in runs.items()}
    for name, r in runs.items():
        if r.ctx.transport is not None:
            counters[name] = {**counters[name], "transport": r.ctx.transport.stats.as_dict()}
    per_robot = {}
    for name in runs:
        robot_lines = [ln for ln in lines if ln["robot"] == name]
        per_robot[name] = summarise(robot_lines, loop_ms, time.perf_counter() - start, rate.overruns, counters[name])
    first = next(iter(per_robot.values()))
    out = {"scenario": scenario.name, "seed": scenario.seed, **first, "robots": per_robot,
           "config": _config_dict(config)}
    for obs in observers:
        obs.close(out)
    if report:
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(json.dumps(out, indent=2) + "\n")
    return out


def _config_dict(config: MissionConfig) -> dict[str, Any]:
    import dataclasses

    return dataclasses.asdict(config)
