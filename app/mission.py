"""The mission runner: sources, one behaviour tree per robot, the tick loop, the trace and the report.

``run_mission`` drives the simulator (commands go back to the simulated robots) or a recorded
fixture stream (commands are computed and logged but the recorded robot moves as it did). One
trace line per robot per tick (see DESIGN.md) and a report with the Luo paper's RMSE (eq. 7).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import py_trees
from tqdm import tqdm

from app.config import MissionConfig
from behaviours.context import (
    CLOCK,
    CMD_VELOCITY,
    DETECTIONS,
    FRAME,
    MODE,
    ROBOT_POSE,
    TARGET_BOX,
    TARGET_ESTIMATE,
    TARGET_SOURCE,
    TARGET_STATUS,
    VERIFY,
    MissionContext,
)
from behaviours.tree import build_mission_tree
from perception.detectors.registry import create_detector, detector_options
from perception.frames import CameraInfo, FrameBundle
from perception.localisation import Localiser, LocaliserConfig
from perception.obstacles import ObstacleConfig, ObstacleMemory
from perception.target_filter import TargetFilter, TargetFilterConfig
from perception.trackers.registry import create_tracker
from perception.verification import AppearanceModel, TrackVerifier, VerifierConfig
from sim_fixtures.scenario import Scenario
from sim_fixtures.simulator import Simulator

TARGET_RADIUS_M = {"robot": 0.19, "person": 0.13}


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
                  tracker_factory: Callable[[], Any] | None = None) -> MissionContext:
    """Every component of one robot, built before the first tick (a missing model fails here)."""
    d, t = config.detector, config.tracking
    if detector is None:
        offered = {"model_path": d.model, "conf_threshold": d.conf_threshold, "iou_threshold": d.iou_threshold,
                   "threads": d.threads, "providers": list(d.providers)}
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
    )


def _tracker_options(t: Any) -> dict[str, Any]:
    return {"desc_pca": "gray", "compressed_size": 1} if t.tracker == "kcf" and t.kcf_grey_features else {}


@dataclass
class RobotRun:
    ctx: MissionContext
    tree: py_trees.trees.BehaviourTree
    reader: Any  # blackboard client reading the robot's outputs
    snapshot: py_trees.visitors.SnapshotVisitor = field(default_factory=py_trees.visitors.SnapshotVisitor)


def _reader(ctx: MissionContext) -> Any:
    client = py_trees.blackboard.Client(name=f"{ctx.robot}/runner", namespace=ctx.namespace)
    for key in (FRAME, CLOCK):
        client.register_key(key=key, access=py_trees.common.Access.WRITE)
    for key in (CMD_VELOCITY, MODE, TARGET_BOX, TARGET_ESTIMATE, TARGET_SOURCE, TARGET_STATUS, ROBOT_POSE,
                VERIFY, DETECTIONS):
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
    }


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
    }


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
                before_tick: Callable[[str, FrameBundle], None] | None = None) -> dict[str, Any]:
    """Run every robot's tree over the scenario; write the trace (JSON lines) and the report (JSON)."""
    py_trees.blackboard.Blackboard.clear()
    sim = None if source is not None else Simulator(scenario)
    infos = sim.camera_infos() if sim else cameras
    if infos is None:
        raise ValueError("a source other than the simulator needs the robots' camera calibrations (cameras=...)")
    target_class = target_class_of(scenario, config)
    n = scenario.n_ticks if max_ticks is None else min(max_ticks, scenario.n_ticks)
    runs: dict[str, RobotRun] = {}
    bundles = sim.reset() if source is None else next(source)
    for name in bundles:
        cams = infos.get(name, {})
        if config.camera not in cams:
            raise ValueError(f"robot {name!r} has no camera {config.camera!r} (has: {sorted(cams)})")
        spec = scenario.robot(name)
        det = detector_factory(name) if detector_factory else None
        trk = tracker_factory(name) if tracker_factory else None
        runs[name] = make_robot_run(build_context(name, cams[config.camera], config, target_class,
                                                  spec.start_pose, det, trk))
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
                if before_tick:
                    before_tick(name, b)
                line = tick_robot(run, b)
                _truth_fields(line, b, config.camera)
                lines_by_robot[name] = line
            loop_ms.append(1000.0 * (time.perf_counter() - t0))
            for line in lines_by_robot.values():
                lines.append(line)
                if trace_f:
                    trace_f.write(json.dumps(line) + "\n")
            if on_tick:
                on_tick(lines_by_robot, bundles)
            bar.update(1)
            rate.wait()
    finally:
        bar.close()
        if trace_f:
            trace_f.close()
    counters = {name: vars(r.ctx.counters) for name, r in runs.items()}
    per_robot = {}
    for name in runs:
        robot_lines = [ln for ln in lines if ln["robot"] == name]
        per_robot[name] = summarise(robot_lines, loop_ms, time.perf_counter() - start, rate.overruns, counters[name])
    first = next(iter(per_robot.values()))
    out = {"scenario": scenario.name, "seed": scenario.seed, **first, "robots": per_robot,
           "config": _config_dict(config)}
    if report:
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(json.dumps(out, indent=2) + "\n")
    return out


def _config_dict(config: MissionConfig) -> dict[str, Any]:
    import dataclasses

    return dataclasses.asdict(config)
