"""``target-tracker map SCENARIO --out DIR``: drive a mapping robot through a scenario and write its rich 2-D map.

    target-tracker map warehouse --out runs/map [--max-ticks N] [--robot NAME] [--resolution M]
                                  [--no-scan-matching] [--no-detector] [--quiet] [--json]

The mapping robot is the scenario's first robot with a ``laser`` (or ``--robot``). It follows its
``waypoints_m`` with a simple holonomic waypoint follower steered by its *own* pose estimate (the
mapper's localised, scan-matched pose), or its scripted ``commands`` when it has no waypoints. The
:class:`perception.mapping.Mapper` builds the map from the robot's frame stream only. The
simulator's truth is used afterwards, to score the map (:mod:`sim_fixtures.truth_map`,
:func:`perception.mapping.map_accuracy`) and the poses.

Written to ``DIR``: ``map.pgm`` + ``map.yaml`` (ROS map_server), ``temperature.png`` +
``temperature_latest.png`` + ``temperature.yaml``, ``objects.json``, ``overview.png`` and
``summary.json`` (the figures printed).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from app import strict_json
from app.cli_args import positive_int
from perception.detectors.base import DetectorError
from perception.mapping import GridConfig, Mapper, MapperConfig, map_accuracy
from perception.mapping.io import write_occupancy, write_temperature
from sim_fixtures.scenario import Scenario, ScenarioError, load_scenario
from sim_fixtures.simulator import Simulator
from sim_fixtures.truth_map import rasterise_truth

MODEL_PATH = "models/thermal_detector.onnx"
RGB_MODEL_PATH = "models/rgb_detector.onnx"  # used when the mapping robot also has an "rgb" camera
MIN_OBJECT_COUNT = 2  # objects.json and the overview keep objects seen at least this often (one-off detections out)


@dataclass
class WaypointFollower:
    """Drive a holonomic base through waypoints ``[x, y]`` (face the way it drives) or ``[x, y, theta]`` (turn to
    theta on the way); body-frame velocity commands from a world-frame pose estimate."""

    waypoints: list[tuple[float, ...]]
    speed_mps: float = 0.3
    max_turn_rps: float = 0.6
    reach_m: float = 0.12
    reach_rad: float = 0.08
    gain: float = 1.2
    index: int = 0

    @property
    def done(self) -> bool:
        return self.index >= len(self.waypoints)

    def command(self, pose) -> tuple[float, float, float]:
        x, y, th = (float(v) for v in pose)
        while not self.done:
            w = self.waypoints[self.index]
            dx, dy = w[0] - x, w[1] - y
            d = math.hypot(dx, dy)
            want = w[2] if len(w) > 2 else (math.atan2(dy, dx) if d > 0.3 else th)
            dth = math.remainder(want - th, 2 * math.pi)
            if d < self.reach_m and (len(w) < 3 or abs(dth) < self.reach_rad):
                self.index += 1
                continue
            v = min(self.speed_mps, self.gain * d)
            if len(w) < 3 and abs(dth) > 1.0:  # turn towards the next leg before driving off sideways
                v *= 0.3
            vwx, vwy = (v * dx / d, v * dy / d) if d > 1e-9 else (0.0, 0.0)
            c, s = math.cos(th), math.sin(th)
            wz = max(-self.max_turn_rps, min(self.max_turn_rps, 1.5 * dth))
            return c * vwx + s * vwy, -s * vwx + c * vwy, wz
        return 0.0, 0.0, 0.0


def default_grid(scenario: Scenario, resolution_m: float = 0.05, margin_m: float = 1.0) -> GridConfig:
    """A grid over the room plus a margin, its origin offset by half a cell so that walls on whole multiples of the
    resolution run through cell centres (a surface on a cell border splits its returns over two cells)."""
    sx, sy = scenario.world.size_m
    g = GridConfig.covering(0.0, 0.0, sx, sy, resolution_m, margin_m)
    return replace(g, origin_m=(g.origin_m[0] - resolution_m / 2, g.origin_m[1] - resolution_m / 2),
                   size_m=(g.size_m[0] + resolution_m, g.size_m[1] + resolution_m))


def _mapping_robot(scenario: Scenario, name: str | None) -> str:
    if name is not None:
        robot = scenario.robot(name)
        if robot.laser is None:
            raise ValueError(f"robot {name!r} has no laser (its sensors: {list(robot.sensors)}); add \"laser\"")
        return name
    for r in scenario.robots:
        if r.laser is not None:
            return r.name
    raise ValueError(f"scenario {scenario.name!r} has no robot with a laser; list \"laser\" in a robot's sensors")


def _pose_errors(est: list[np.ndarray], truth: list[tuple[float, float, float]]) -> dict[str, float]:
    e = np.array(est)
    t = np.array(truth)
    d = np.hypot(e[:, 0] - t[:, 0], e[:, 1] - t[:, 1])
    a = np.abs(np.remainder(e[:, 2] - t[:, 2] + np.pi, 2 * np.pi) - np.pi)
    return {"mean_m": float(d.mean()), "p95_m": float(np.percentile(d, 95)), "max_m": float(d.max()),
            "heading_mean_deg": float(np.degrees(a.mean())), "heading_max_deg": float(np.degrees(a.max()))}


def build_map(scenario: Scenario, robot: str | None = None, max_ticks: int | None = None, progress: bool = True,
              config: MapperConfig | None = None, detector: Any = "default", stop_when_done: bool = True,
              on_tick: Any = None) -> dict[str, Any]:
    """Run the scenario with the mapping robot; returns the mapper, the truth map and the figures."""
    name = _mapping_robot(scenario, robot)
    spec = scenario.robot(name)
    sim = Simulator(scenario)
    laser = sim.laser_infos()[name]["laser"]
    thermal = sim.camera_infos()[name].get("thermal")
    rgb = sim.camera_infos()[name].get("rgb")
    if config is None:
        config = MapperConfig(grid=default_grid(scenario))
    rgb_detector = None
    if detector == "default":
        from app.robot_runner import resolve_model_path
        from perception.detectors.registry import create_detector

        detector = create_detector("yolo_onnx", model_path=resolve_model_path(MODEL_PATH), threads=1) \
            if thermal is not None else None
        rgb_detector = create_detector("yolo_onnx", model_path=resolve_model_path(RGB_MODEL_PATH), threads=1) \
            if rgb is not None else None
    mapper = Mapper(spec.start_pose, laser, thermal, detector, config, rgb=rgb, rgb_detector=rgb_detector)
    follower = (WaypointFollower(list(spec.waypoints_m), spec.waypoint_speed_mps) if spec.waypoints_m else None)
    n = scenario.n_ticks if max_ticks is None else max(1, min(max_ticks, scenario.n_ticks))
    est, loc_est, truth = [], [], []
    tick_ms = []
    t_start = time.perf_counter()
    bundles = sim.reset()
    ticks = collisions = 0
    bar = tqdm(total=n, desc=f"map {scenario.name}", unit="tick", disable=not progress)
    try:
        while True:
            t0 = time.perf_counter()
            b = bundles[name]
            pose = mapper.update(b)
            tick_ms.append(1000.0 * (time.perf_counter() - t0))
            est.append(pose)
            loc_est.append(mapper.localiser.pose)
            truth.append(b.truth.robot_pose)
            collisions += bool(b.truth.collisions)
            if on_tick is not None:
                on_tick(ticks, b, mapper, pose)
            ticks += 1
            bar.update(1)
            if ticks >= n or (stop_when_done and follower is not None and follower.done):
                break
            cmd = {name: follower.command(pose)} if follower is not None else None
            bundles = sim.step(cmd)
    finally:
        bar.close()
    wall = time.perf_counter() - t_start
    final = bundles[name].truth
    actors = {k: (a.x, a.y) for k, a in final.actors.items()}
    truth_map = rasterise_truth(scenario, config.grid, float(laser.mount_m[2]), actors)
    acc = map_accuracy(mapper.grid.classes(), truth_map.surface, truth_map.free, truth_map.dont_care)
    tm = mapper.timings

    def stats(v: list[float]) -> dict[str, float | None]:
        return {"median_ms": float(np.median(v)) if v else None, "p95_ms": float(np.percentile(v, 95)) if v else None,
                "n": len(v)}

    summary = {
        "scenario": scenario.name, "robot": name, "ticks": ticks, "sim_time_s": ticks * scenario.dt_s,
        "wall_s": wall, "route_done": bool(follower.done) if follower else None,
        "resolution_m": config.grid.resolution_m, "scan_matching": config.scan_matching,
        "accuracy": acc.as_dict(),
        "pose_error_mapped": _pose_errors(est, truth), "pose_error_localiser": _pose_errors(loc_est, truth),
        "scan_match": ({"accepted": mapper.matcher.accepted, "rejected": mapper.matcher.rejected}
                       if mapper.matcher else None),
        "collision_ticks": collisions,
        "timing": {"tick": stats(tick_ms), "scan_update": stats(tm.scan_ms), "scan_match": stats(tm.match_ms),
                   "thermal_update": stats(tm.thermal_ms), "detector": stats(tm.detect_ms)},
        "objects": _objects_summary(mapper, final, scenario),
        "temperature": _temperature_summary(mapper, scenario, config.grid),
    }
    return {"mapper": mapper, "truth": truth_map, "summary": summary, "scenario": scenario}


def _objects_summary(mapper: Mapper, final_truth, scenario: Scenario) -> dict[str, Any]:
    """The objects kept (seen at least MIN_OBJECT_COUNT times): per true person / robot the distance to the nearest
    mapped object of its class, and the objects that match nothing true (within 1 m; hot spots: of a hot obstacle)."""
    kept = [o for o in mapper.objects.objects if o.key is None and o.count >= MIN_OBJECT_COUNT]
    by_label: dict[str, int] = {}
    for o in kept:
        by_label[o.label] = by_label.get(o.label, 0) + 1
    truths = [("person" if a.kind == "human" else "robot", (a.x, a.y), 1.0) for a in final_truth.actors.values()]
    truths += [("hot_spot", ob.center_m, ob.footprint_radius_m + 1.0) for ob in scenario.world.obstacles
               if ob.temperature_c is not None and ob.temperature_c >= mapper.config.hot_spot_c]
    errors = {}
    for name, a in final_truth.actors.items():
        label = "person" if a.kind == "human" else "robot"
        near = [o for o in kept if o.label == label and math.hypot(o.x - a.x, o.y - a.y) <= 1.0]
        errors[name] = None if not near else round(min(math.hypot(o.x - a.x, o.y - a.y) for o in near), 3)
    false = [f"{o.label} at ({o.x:.2f}, {o.y:.2f}) seen {o.count}x" for o in kept
             if not any(lab == o.label and math.hypot(o.x - xy[0], o.y - xy[1]) <= r for lab, xy, r in truths)]
    return {"count": len(kept), "by_label": by_label, "actor_error_m": errors, "false_objects": false}


def _temperature_summary(mapper: Mapper, scenario: Scenario, grid: GridConfig) -> dict[str, Any]:
    hot = {}
    for i, ob in enumerate(scenario.world.obstacles):
        if ob.temperature_c is None:
            continue
        cands = mapper.objects.near(ob.center_m, ob.footprint_radius_m + 1.0, "hot_spot")
        layer_max = _layer_max_near(mapper, ob.center_m, ob.footprint_radius_m + 0.15)
        hot[ob.name or f"obstacle{i}"] = {
            "true_c": ob.temperature_c, "layer_max_c": layer_max,
            "hot_spot_object": (None if not cands else
                                {"distance_m": round(math.hypot(cands[0].x - ob.center_m[0],
                                                                cands[0].y - ob.center_m[1]), 3),
                                 "temperature_c": cands[0].temperature_c}),
        }
    seen = np.isfinite(mapper.temperature.highest)
    return {"cells_with_temperature": int(np.count_nonzero(seen)), "hot_obstacles": hot}


def _layer_max_near(mapper: Mapper, xy, radius: float) -> float | None:
    g = mapper.grid
    c, r = g.to_cell(xy)
    k = int(math.ceil(radius / g.resolution))
    rows, cols = g.shape
    win = mapper.temperature.highest[max(r - k, 0):min(r + k + 1, rows), max(c - k, 0):min(c + k + 1, cols)]
    return float(np.nanmax(win)) if np.isfinite(win).any() else None


def write_outputs(result: dict[str, Any], out_dir: Path) -> dict[str, str]:
    from app.viz.map_overview import render_overview

    mapper = result["mapper"]
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pgm, yml = write_occupancy(mapper.grid, out_dir)
    t_hi, t_latest, t_yml = write_temperature(mapper.temperature, out_dir)
    objects = out_dir / "objects.json"
    objects.write_text(mapper.objects.dumps(min_count=MIN_OBJECT_COUNT))
    overview = out_dir / "overview.png"
    s = result["summary"]
    acc = s["accuracy"]
    title = (f"{s['scenario']}: {s['ticks']} ticks, cell accuracy {100 * acc['cell_accuracy']:.1f}%, "
             f"occupied IoU {acc['occupied_iou']:.2f}, coverage {100 * acc['coverage']:.0f}%")
    img = render_overview(mapper.grid, mapper.temperature, mapper.objects, [p[1:3] for p in mapper.path], title=title,
                          min_count=MIN_OBJECT_COUNT)
    if not cv2.imwrite(str(overview), img):
        raise OSError(f"could not write {overview}")
    files = {"map_pgm": pgm, "map_yaml": yml, "temperature_png": t_hi, "temperature_latest_png": t_latest,
             "temperature_yaml": t_yml, "objects_json": objects, "overview_png": overview}
    s["files"] = {k: str(v) for k, v in files.items()}
    (out_dir / "summary.json").write_text(strict_json.dumps(s, indent=2) + "\n")
    return s["files"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scenario", help="scenario file or shipped name (e.g. warehouse)")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="directory for the map files")
    p.add_argument("--max-ticks", type=positive_int, metavar="N",
                   help="stop after N ticks (default: when the route is done, or at the scenario's end)")
    p.add_argument("--robot", metavar="NAME", help="the mapping robot (default: the first robot with a laser)")
    p.add_argument("--resolution", type=float, default=0.05, metavar="M", help="cell size in metres (default 0.05)")
    p.add_argument("--no-scan-matching", action="store_true", help="map with the localisation filter's poses only")
    p.add_argument("--no-detector", action="store_true", help="objects from hot spots only (no thermal detector)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--record", type=Path, metavar="FILE.rrd",
                   help="a rerun recording of the map growing: occupancy, temperature, objects, path, thermal view")


def run(args: argparse.Namespace) -> int:
    if args.max_ticks is not None and args.max_ticks < 1:
        print("map: --max-ticks must be at least 1", file=sys.stderr)
        return 2
    if not args.resolution > 0 or args.resolution > 1.0:
        print(f"map: --resolution must be in (0, 1] metres (got {args.resolution})", file=sys.stderr)
        return 2
    try:
        scenario = load_scenario(args.scenario)
        config = MapperConfig(grid=default_grid(scenario, args.resolution), scan_matching=not args.no_scan_matching)
        recorder = None
        if args.record is not None:
            from app.viz.map_recording import MapRecording

            recorder = MapRecording(args.record, scenario)
        try:
            result = build_map(scenario, args.robot, args.max_ticks, progress=not args.quiet, config=config,
                               detector=None if args.no_detector else "default", on_tick=recorder)
        finally:
            if recorder is not None:
                recorder.close()
        write_outputs(result, args.out)
    except ScenarioError as exc:
        for line in exc.problems:
            print(f"{exc.source}: {line}", file=sys.stderr)
        return 2
    except (ValueError, KeyError, DetectorError, OSError) as exc:
        print(f"map: {exc}", file=sys.stderr)
        return 2
    s = result["summary"]
    if args.json:
        print(strict_json.dumps(s))
        return 0
    acc, pe, pl = s["accuracy"], s["pose_error_mapped"], s["pose_error_localiser"]
    tm = s["timing"]
    print(f"{s['scenario']}: robot {s['robot']}, {s['ticks']} ticks ({s['sim_time_s']:.0f} s simulated) in "
          f"{s['wall_s']:.1f} s, route {'done' if s['route_done'] else 'not finished'}")
    print(f"  map: cell accuracy {100 * acc['cell_accuracy']:.1f}% (free {100 * acc['free_accuracy']:.1f}%, "
          f"walls {100 * acc['occupied_accuracy']:.1f}%), coverage {100 * acc['coverage']:.1f}%, occupied IoU "
          f"{acc['occupied_iou']:.3f}, within one cell: precision {100 * acc['occupied_precision_1cell']:.1f}% "
          f"recall {100 * acc['occupied_recall_1cell']:.1f}%")
    print(f"  poses: mapped {100 * pe['mean_m']:.1f} cm mean / {100 * pe['max_m']:.1f} cm max, localiser alone "
          f"{100 * pl['mean_m']:.1f} / {100 * pl['max_m']:.1f} cm"
          + (f"; scan matches accepted {s['scan_match']['accepted']}, refused {s['scan_match']['rejected']}"
             if s["scan_match"] else ""))
    print(f"  cost: scan update {tm['scan_update']['median_ms']:.2f} ms median, thermal frame "
          f"{(tm['thermal_update']['median_ms'] or 0):.2f} ms, scan match "
          f"{(tm['scan_match']['median_ms'] or 0):.2f} ms, whole mapping tick {tm['tick']['median_ms']:.1f} ms")
    objs = s["objects"]
    print(f"  objects: {objs['count']} ({', '.join(f'{k} {v}' for k, v in sorted(objs['by_label'].items()))}); "
          f"position error of each person/robot: {json.dumps(objs['actor_error_m'])}; false: "
          f"{'; '.join(objs['false_objects']) or 'none'}")
    for name, h in s["temperature"]["hot_obstacles"].items():
        spot = h["hot_spot_object"]
        where = "none" if spot is None else f"{spot['distance_m']:.2f} m from its centre"
        layer = "n/a" if h["layer_max_c"] is None else f"{h['layer_max_c']:.1f}"
        print(f"  hot {name}: true {h['true_c']:.0f} degC, layer max {layer} degC, hot-spot object {where}")
    print(f"  wrote {args.out}/: map.pgm, map.yaml, temperature.png, temperature.yaml, objects.json, overview.png")
    return 0
