"""Mapping update cost per laser scan and per thermal frame, against naive Python loops measured in the same run.

    python -m bench.bench_mapping [--ticks 80] [--repeats 3] [--json FILE]

Frames: the ``warehouse`` scenario's mapping robot driving its route (1081-beam scans, 320x240 thermal
images), recorded once, then each update timed on every frame:

- scan: :meth:`OccupancyGrid.update_scan` (all beams drawn by ``cv2.polylines``, two array updates)
  against a per-beam, per-cell Python Bresenham loop with the same sensor model; and, for scale, the
  simulator's ray cast of the scan itself and the scan matcher;
- thermal frame: :meth:`Mapper.integrate_thermal` (temperatures of every return, layer, hot spots)
  against a Python loop projecting each return's strip samples one by one.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np

from bench.results import write_json
from perception.mapping import Mapper, MapperConfig, OccupancyGrid, beam_ends
from sim_fixtures.scenario import load_scenario
from sim_fixtures.simulator import Simulator


def naive_scan_update(grid: OccupancyGrid, origin_xy, ends: np.ndarray, hit: np.ndarray) -> None:
    """Per beam, per cell (integer Bresenham); each cell updated once per scan, hits win, margin before hits."""
    res, (ox, oy) = grid.resolution, grid.config.origin_m
    margin = grid.config.hit_free_margin_m
    rows, cols = grid.shape
    free_cells, hit_cells = set(), set()
    x0, y0 = int(math.floor((origin_xy[0] - ox) / res)), int(math.floor((origin_xy[1] - oy) / res))
    for (ex, ey), h in zip(ends.tolist(), hit.tolist(), strict=True):
        if h:
            hit_cells.add((int(math.floor((ex - ox) / res)), int(math.floor((ey - oy) / res))))
            d = math.hypot(ex - origin_xy[0], ey - origin_xy[1])
            k = max(d - margin, 0.0) / d if d > 0 else 0.0
            ex, ey = origin_xy[0] + k * (ex - origin_xy[0]), origin_xy[1] + k * (ey - origin_xy[1])
        x1, y1 = int(math.floor((ex - ox) / res)), int(math.floor((ey - oy) / res))
        dx, dy = abs(x1 - x0), -abs(y1 - y0)
        sx, sy = (1 if x0 < x1 else -1), (1 if y0 < y1 else -1)
        err, x, y = dx + dy, x0, y0
        while True:
            free_cells.add((x, y))
            if x == x1 and y == y1:
                break
            e2 = 2 * err
            if e2 >= dy:
                err += dy
                x += sx
            if e2 <= dx:
                err += dx
                y += sy
    lo = grid.log_odds
    for c, r in free_cells - hit_cells:
        if 0 <= c < cols and 0 <= r < rows:
            lo[r, c] = min(max(lo[r, c] + grid.l_miss, grid.l_min), grid.l_max)
    for c, r in hit_cells:
        if 0 <= c < cols and 0 <= r < rows:
            lo[r, c] = min(max(lo[r, c] + grid.l_hit, grid.l_min), grid.l_max)


def naive_thermal(mapper: Mapper, image: np.ndarray, scan, pose) -> list[float]:
    """Each return's strip samples projected and read one at a time (the same model as surface_temperatures)."""
    cfg, cam, ex = mapper.config, mapper.camera, mapper.extrinsics
    r, t = np.asarray(ex.rotation).tolist(), np.asarray(ex.translation).tolist()
    lz = float(mapper.laser.mount_m[2])
    heights = np.linspace(cfg.band_m[0], cfg.band_m[1], cfg.band_samples).tolist()
    h, w = image.shape
    out = []
    for px, py in scan.points().tolist():
        vals = []
        for hz in heights:
            p = (px, py, hz - lz)
            x = r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + t[0]
            y = r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + t[1]
            z = r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + t[2]
            if z <= 0.4:
                continue
            u, v = round(cam.fx * x / z + cam.cx), round(cam.fy * y / z + cam.cy)
            if 0 <= u < w and 0 <= v < h:
                vals.append(mapper.radiometry.coldest_c + float(image[v, u]) * mapper.radiometry.c_per_level)
        out.append(float(np.median(vals)) if vals else float("nan"))
    return out


def _record(ticks: int):
    from app.map_command import WaypointFollower, default_grid

    sc = load_scenario("warehouse")
    spec = sc.robot("mapper")
    sim = Simulator(sc)
    follower = WaypointFollower(list(spec.waypoints_m), spec.waypoint_speed_mps)
    frames, bundles = [], sim.reset()
    laser = sim.robots["mapper"].laser
    cast = []
    for _ in range(ticks):
        b = bundles["mapper"]
        prims = [p for p in sim.scene_prims() if p.obj not in set(range(*sim.robots["mapper"].body.id_range))]
        t0 = time.perf_counter()
        laser.true_ranges(prims, b.truth.robot_pose)
        cast.append(1000 * (time.perf_counter() - t0))
        frames.append((b.scans["laser"], b.images["thermal"], b.truth.robot_pose))
        bundles = sim.step({"mapper": follower.command(b.truth.robot_pose)})
    info = sim.laser_infos()["mapper"]["laser"]
    return sc, spec, info, sim.camera_infos()["mapper"]["thermal"], frames, cast, default_grid(sc)


def _stats(ms: list[float]) -> dict[str, float]:
    return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)), "n": len(ms)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ticks", type=int, default=80, help="frames of the warehouse route to time on")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    sc, spec, laser, thermal, frames, cast_ms, grid_cfg = _record(args.ticks)
    cfg = MapperConfig(grid=grid_cfg)
    mapper = Mapper(spec.start_pose, laser, thermal, None, cfg)
    naive_grid = OccupancyGrid(grid_cfg)
    scan_ms, naive_ms, thermal_ms, naive_th_ms, match_ms = [], [], [], [], []
    for _ in range(args.repeats):
        for scan, image, pose in frames:
            sx, sy, sth = mapper.sensor_pose(pose)
            ends, hit = beam_ends((sx, sy), sth + scan.info.angles, scan.ranges, scan.info.range_max,
                                  grid_cfg.max_free_range_m)
            t0 = time.perf_counter()
            mapper.grid.update_scan((sx, sy), ends, hit)
            scan_ms.append(1000 * (time.perf_counter() - t0))
            t0 = time.perf_counter()
            naive_scan_update(naive_grid, (sx, sy), ends, hit)
            naive_ms.append(1000 * (time.perf_counter() - t0))
            t0 = time.perf_counter()
            mapper.matcher.match(mapper.grid, scan.points(), (*laser.mount_m[:2], laser.yaw_rad), pose,
                                 np.diag([1e-4, 1e-4, 1e-4]))
            match_ms.append(1000 * (time.perf_counter() - t0))
            t0 = time.perf_counter()
            mapper.integrate_thermal(image, scan, pose, 0.0)
            thermal_ms.append(1000 * (time.perf_counter() - t0))
            t0 = time.perf_counter()
            naive_thermal(mapper, image, scan, pose)
            naive_th_ms.append(1000 * (time.perf_counter() - t0))
    agree = float(np.mean(mapper.grid.classes() == naive_grid.classes()))
    res = {
        "scenario": sc.name, "frames": len(frames), "repeats": args.repeats, "beams": laser.n_beams,
        "grid_cells": int(np.prod(grid_cfg.shape)),
        "scan_update": _stats(scan_ms), "scan_update_naive": _stats(naive_ms),
        "scan_speedup": float(np.median(naive_ms) / np.median(scan_ms)),
        "scan_ray_cast": _stats(cast_ms), "scan_match": _stats(match_ms),
        "thermal_update": _stats(thermal_ms), "thermal_update_naive": _stats(naive_th_ms),
        "thermal_speedup": float(np.median(naive_th_ms) / np.median(thermal_ms)),
        "cells_agreeing_with_naive": agree,
    }
    print(f"mapping benchmark: {len(frames)} warehouse frames x {args.repeats}, {laser.n_beams} beams, "
          f"{res['grid_cells']} cells")
    for key in ("scan_update", "scan_update_naive", "scan_ray_cast", "scan_match", "thermal_update",
                "thermal_update_naive"):
        print(f"  {key:22s} median {res[key]['median_ms']:8.3f} ms   p95 {res[key]['p95_ms']:8.3f} ms")
    print(f"  scan update {res['scan_speedup']:.0f}x faster than the per-beam Python loop "
          f"({100 * agree:.2f}% of cells classified alike); thermal frame {res['thermal_speedup']:.0f}x faster "
          f"than the per-return loop; scan update / ray cast of the scan = "
          f"{res['scan_update']['median_ms'] / res['scan_ray_cast']['median_ms']:.2f}")
    write_json(args.json, res)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
