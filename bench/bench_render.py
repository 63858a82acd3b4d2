"""Rendering benchmark: simulator tick cost, its growth with obstacles, and a naive ray-cast baseline.

Run from the repository root::

    python -m bench.bench_render [--ticks N] [--frames F] [--json FILE]

1. ``square`` (one robot, stereo RGB left + right + depth at 640x480): median and p95 ms per full
   ``sim.step()``, the share of each stage, and the real-time factor against the 66.7 ms budget of
   a 15 Hz loop (aim: 3x real time, i.e. at most 22.2 ms per tick).
2. ``tmf_two_robots`` (thermal stereo ir_left + ir_right, and the omni ring): the same figures.
3. ``square`` with 0, 5, 10, 20, 40 extra obstacles (boxes and cylinders of 0.3-0.6 m on a grid,
   clear of the robot and of the target's path): median ms per tick, and the slope per obstacle.
4. Baseline, measured in the same run: a naive per-pixel 3-D ray cast against every primitive
   (:mod:`bench.naive_raycast`) of the left camera on the square scene, against the fast
   renderer's geometry pass (``GridRenderer.render``) on the same frames; speed-up and the share
   of pixels whose object id agrees.

The machine this runs on may be shared and noisy, so every figure is a median over repeats and
every comparison is a ratio against a baseline measured in the same process. Scenes are
deterministic (scenario seeds, a fixed obstacle layout).
"""

from __future__ import annotations

import argparse
import copy
import gc
import math
import os
import platform
import sys
import time
from collections import defaultdict
from pathlib import Path

import cv2
import numpy as np

from bench.naive_raycast import camera_position, naive_render_camera
from bench.results import write_json
from sim_fixtures.scenario import Scenario, load_scenario, scenario_from_dict, with_column_supersample
from sim_fixtures.simulator import Simulator

BUDGET_MS = 1000.0 / 15.0  # one tick of a 15 Hz loop
AIM_RTF = 3.0  # aim: three times real time
WARMUP_TICKS = 3
GROWTH_COUNTS = (0, 5, 10, 20, 40)
STAGES = ("geometry", "shading", "depth", "boxes", "other")
STAGE_NOTES = {
    "geometry": "GridRenderer.render: ray/primitive intersection, depth test (R, OBJ, S, SH buffers)",
    "shading": "texture lookup, lighting, noise, blur; omni: thermal shading, ring remap, box remaps",
    "depth": "stereo depth map: noise, edge invalidation, quantisation (left camera only)",
    "boxes": "ground-truth boxes from the rendered ids (pinhole cameras)",
    "other": "kinematics, actors, scene primitives, frame bundles",
}


# ------------------------------------------------------------------------------------------ statistics


def _stats(ms: list[float]) -> dict[str, float]:
    a = np.asarray(ms, dtype=float)
    med = float(np.median(a))
    return {"median_ms": med, "p95_ms": float(np.percentile(a, 95)), "mean_ms": float(a.mean()),
            "min_ms": float(a.min()), "max_ms": float(a.max()), "n": int(a.size),
            "rtf": BUDGET_MS / med, "meets_aim": bool(BUDGET_MS / med >= AIM_RTF)}


# --------------------------------------------------------------------------------------- instrumentation


class StageTimer:
    """Times the stages of every camera of a simulator by wrapping bound methods on the instances.

    Nothing in ``sim_fixtures`` is modified: the wrappers are instance attributes that shadow the
    class methods (two ``perf_counter`` calls each, well under a microsecond per call).
    """

    def __init__(self, sim: Simulator) -> None:
        self.acc: dict[str, float] = defaultdict(float)
        for robot in sim.robots.values():
            for cam in robot.cameras:
                self._wrap(cam.renderer, "render", "geometry")
                self._wrap(cam, "_depth", "depth")
                self._wrap(cam, "_boxes", "boxes")
                self._wrap(cam, "render", "camera")

    def _wrap(self, obj, name: str, stage: str) -> None:
        fn = getattr(obj, name)
        acc = self.acc

        def timed(*args, **kwargs):
            t0 = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                acc[stage] += time.perf_counter() - t0

        setattr(obj, name, timed)

    def take(self, tick_s: float) -> dict[str, float]:
        """Per-stage ms of the tick just run, and reset."""
        a = self.acc
        cam = a.get("camera", 0.0)
        geo, dep, box = a.get("geometry", 0.0), a.get("depth", 0.0), a.get("boxes", 0.0)
        out = {"geometry": geo, "shading": cam - geo - dep - box, "depth": dep, "boxes": box,
               "other": tick_s - cam}
        a.clear()
        return {k: v * 1e3 for k, v in out.items()}


def camera_summary(sim: Simulator) -> list[dict]:
    out = []
    for rname, robot in sim.robots.items():
        for cam in robot.cameras:
            g = cam.renderer.grid
            out.append({"robot": rname, "camera": cam.info.name, "model": cam.info.model,
                        "modality": cam.info.modality, "image": [cam.info.width, cam.info.height],
                        "render_grid": [g.W, g.H], "depth": bool(cam.info.has_depth)})
    return out


def time_ticks(scenario: Scenario, n_ticks: int) -> dict:
    """Median / p95 ms per ``sim.step()`` over ``n_ticks`` ticks after a warm-up, with stage breakdown."""
    sim = Simulator(scenario)
    timer = StageTimer(sim)
    sim.reset()
    for _ in range(WARMUP_TICKS):
        sim.step()
    timer.acc.clear()
    tick_ms, stages = [], defaultdict(list)
    gc.collect()
    for _ in range(n_ticks):
        t0 = time.perf_counter()
        sim.step()
        dt = time.perf_counter() - t0
        tick_ms.append(dt * 1e3)
        for k, v in timer.take(dt).items():
            stages[k].append(v)
    res = _stats(tick_ms)
    total = sum(tick_ms)
    res["stages"] = {k: {"median_ms": float(np.median(stages[k])), "share": float(sum(stages[k]) / total)}
                     for k in STAGES}
    res["cameras"] = camera_summary(sim)
    res["n_prims"] = len(sim.scene_prims())
    res["scenario"] = scenario.name
    return res


# ------------------------------------------------------------------------------------ obstacle growth


def _seg_dist(px: float, py: float, a: tuple[float, float], b: tuple[float, float]) -> float:
    vx, vy = b[0] - a[0], b[1] - a[1]
    t = min(1.0, max(0.0, ((px - a[0]) * vx + (py - a[1]) * vy) / (vx * vx + vy * vy)))
    return math.hypot(px - a[0] - t * vx, py - a[1] - t * vy)


def extra_obstacles(raw: dict, n: int, spacing: float = 0.7, seed: int = 0) -> list[dict]:
    """``n`` obstacles (alternating boxes and cylinders, 0.3-0.6 m across) on a fixed grid.

    Grid cells are visited in a fixed pseudo-random order so every prefix is spread over the room; a
    cell is kept when the obstacle fits inside the room, stays clear of every robot's start, of the
    target's path (robot radius + 0.1 m) and of the obstacles already there. The list for ``n`` is a
    prefix of the list for any larger ``n``.
    """
    sx, sy = raw["world"]["size_m"]
    wps = [tuple(w) for w in raw["target"]["waypoints_m"]]
    segs = list(zip(wps, wps[1:] + (wps[:1] if raw["target"].get("loop", True) else []), strict=False))
    starts = [(r["start_pose"][0], r["start_pose"][1], r.get("radius_m", 0.19)) for r in raw["robots"]]
    placed = []  # (x, y, footprint radius)
    for o in raw["world"].get("obstacles", []):
        size = o["size_m"]
        ext = size[0] if o["kind"] == "cylinder" else 0.5 * math.hypot(size[0], size[1])
        placed.append((o["center_m"][0], o["center_m"][1], ext))
    xs = np.arange(0.5, sx - 0.5 + 1e-9, spacing)
    ys = np.arange(0.5, sy - 0.5 + 1e-9, spacing)
    cells = [(float(x), float(y)) for x in xs for y in ys]
    out: list[dict] = []
    for i in np.random.default_rng(seed).permutation(len(cells)):
        if len(out) >= n:
            break
        x, y = cells[i]
        k = len(out)
        f1, f2 = (k * 0.618034) % 1.0, (k * 0.381966 + 0.5) % 1.0  # deterministic, well spread
        height = round(0.5 + 0.9 * f2, 3)
        if k % 2 == 0:
            size = [round(0.3 + 0.3 * f1, 3), round(0.3 + 0.3 * f2, 3), height]
            ob = {"kind": "box", "center_m": [x, y], "size_m": size, "yaw_deg": float((k * 37) % 90)}
            ext = 0.5 * math.hypot(size[0], size[1])
        else:
            radius = round(0.15 + 0.15 * f1, 3)
            ob = {"kind": "cylinder", "center_m": [x, y], "size_m": [radius, height]}
            ext = radius
        if not (ext + 0.05 <= x <= sx - ext - 0.05 and ext + 0.05 <= y <= sy - ext - 0.05):
            continue
        if any(math.hypot(x - rx, y - ry) < rr + ext + 0.4 for rx, ry, rr in starts):
            continue
        if segs and min(_seg_dist(x, y, a, b) for a, b in segs) < 0.19 + ext + 0.1:
            continue
        if any(math.hypot(x - px, y - py) < pe + ext + 0.05 for px, py, pe in placed):
            continue
        ob["name"] = f"bench{k}"
        out.append(ob)
        placed.append((x, y, ext))
    if len(out) < n:
        raise RuntimeError(f"only {len(out)} of {n} extra obstacles fit on the grid")
    return out


def square_with_obstacles(n: int) -> Scenario:
    base = load_scenario("square")
    raw = copy.deepcopy(base.raw)
    raw["world"]["obstacles"] = list(raw["world"].get("obstacles", [])) + extra_obstacles(base.raw, n)
    raw["name"] = f"square+{n}"
    return scenario_from_dict(raw, f"square+{n} obstacles")  # validated: raises if the layout is not valid


def growth(n_ticks: int) -> dict:
    rows = []
    for n in GROWTH_COUNTS:
        r = time_ticks(square_with_obstacles(n), n_ticks)
        rows.append({"extra_obstacles": n, "n_prims": r["n_prims"], "median_ms": r["median_ms"], "p95_ms": r["p95_ms"],
                     "geometry_median_ms": r["stages"]["geometry"]["median_ms"], "rtf": r["rtf"],
                     "meets_aim": r["meets_aim"]})
    ns = np.array([r["extra_obstacles"] for r in rows], float)
    med = np.array([r["median_ms"] for r in rows])
    geo = np.array([r["geometry_median_ms"] for r in rows])
    slope, icpt = np.polyfit(ns, med, 1)
    gslope, _ = np.polyfit(ns, geo, 1)
    fit = slope * ns + icpt
    r2 = 1.0 - float(np.sum((med - fit) ** 2) / max(np.sum((med - med.mean()) ** 2), 1e-12))
    return {"rows": rows, "slope_ms_per_obstacle": float(slope), "intercept_ms": float(icpt), "r2": r2,
            "geometry_slope_ms_per_obstacle": float(gslope),
            "obstacles_until_aim_missed": (float((BUDGET_MS / AIM_RTF - icpt) / slope) if slope > 0 else None)}


# ------------------------------------------------------------------------------------- naive baseline


def _frames(scenario: Scenario, robot: str | None, cam_index: int, n: int, first: int, stride: int):
    """Yield (camera, prims, body pose) on ``n`` ticks, advancing the world without rendering in between."""
    sim = Simulator(scenario)
    sim.render_enabled = False  # the fast-forward needs no images; state evolves the same
    sim.reset()
    name = robot or next(iter(sim.robots))
    r = sim.robots[name]
    cam = r.cameras[cam_index]
    own = set(range(*r.body.id_range))  # a camera does not see its own robot (as Simulator._observe)
    for i in range(n):
        for _ in range(first if i == 0 else stride):
            sim.step()
        prims = [p for p in sim.scene_prims() if p.obj not in own]
        yield cam, prims, tuple(float(v) for v in r.drive.pose)


def _compare(fast_buf, naive) -> tuple[int, int, float]:
    same = naive.OBJ == fast_buf.OBJ
    rel = np.abs(naive.R[same] - fast_buf.R[same]) / np.maximum(fast_buf.R[same], 1e-9)
    return int(same.sum()), int(same.size), float(rel.max()) if rel.size else 0.0


def baseline(n_frames: int, fast_repeats: int = 5) -> dict:
    """Naive per-pixel ray cast vs the fast geometry pass, left camera of the square scene, same frames."""
    fast_ms, naive_ms = [], {"sides": [], "solids": []}
    agree = {m: [0, 0, 0.0] for m in naive_ms}
    cam_desc = None
    n_prims = []
    for cam, prims, pose in _frames(load_scenario("square"), None, 0, n_frames, first=5, stride=9):
        cam_desc = cam_desc or {"camera": cam.info.name, "image": [cam.info.width, cam.info.height],
                                "fx": cam.info.fx, "fy": cam.info.fy, "cx": cam.info.cx, "cy": cam.info.cy}
        n_prims.append(len(prims))
        cx, cy, _ = camera_position(cam.info, pose)
        gc.collect()
        reps = []
        for _ in range(fast_repeats):
            t0 = time.perf_counter()
            buf = cam.renderer.render(prims, cx, cy, pose[2])
            reps.append((time.perf_counter() - t0) * 1e3)
        fast_ms.append(float(np.median(reps)))
        for mode, caps in (("sides", False), ("solids", True)):
            t0 = time.perf_counter()
            nf = naive_render_camera(cam, prims, pose, caps=caps)
            naive_ms[mode].append((time.perf_counter() - t0) * 1e3)
            s, tot, rel = _compare(buf, nf)
            a = agree[mode]
            a[0], a[1], a[2] = a[0] + s, a[1] + tot, max(a[2], rel)
    fast_med = float(np.median(fast_ms))
    out = {"scene": "square", **(cam_desc or {}), "frames": n_frames, "prims_per_frame": int(np.median(n_prims)),
           "fast_geometry": {"median_ms": fast_med, "p95_ms": float(np.percentile(fast_ms, 95)),
                             "repeats_per_frame": fast_repeats}}
    for mode in naive_ms:
        med = float(np.median(naive_ms[mode]))
        s, tot, rel = agree[mode]
        out[f"naive_{mode}"] = {"median_ms": med, "p95_ms": float(np.percentile(naive_ms[mode], 95)),
                                "speedup": med / fast_med, "obj_agreement": s / tot,
                                "r_max_rel_diff_where_ids_agree": rel}
    return out


def agreement_checks(n_frames: int = 3) -> list[dict]:
    """Object-id agreement (no timing) on scenes the square baseline lacks: a person (sphere head), thermal
    stereo, many obstacles."""
    tmf = with_column_supersample(load_scenario("tmf_two_robots"), 1)  # the naive cast: one ray per pixel
    cases = [("tmf_two_robots ir_left", tmf, "stereo_ir", 0, 60, 60),
             ("square+40 left", square_with_obstacles(40), None, 0, 5, 30)]
    out = []
    for label, sc, robot, ci, first, stride in cases:
        res = {m: [0, 0] for m in ("sides", "solids")}
        for cam, prims, pose in _frames(sc, robot, ci, n_frames, first, stride):
            cx, cy, _ = camera_position(cam.info, pose)
            buf = cam.renderer.render(prims, cx, cy, pose[2])
            for mode, caps in (("sides", False), ("solids", True)):
                s, tot, _ = _compare(buf, naive_render_camera(cam, prims, pose, caps=caps))
                res[mode][0] += s
                res[mode][1] += tot
        out.append({"case": label, "frames": n_frames,
                    **{f"obj_agreement_{m}": v[0] / v[1] for m, v in res.items()}})
    return out


# ------------------------------------------------------------------------------------------- reporting


def machine() -> dict:
    try:
        affinity = len(os.sched_getaffinity(0))
    except AttributeError:
        affinity = None
    return {"cpu_count": os.cpu_count(), "cpu_affinity": affinity, "numpy": np.__version__, "opencv": cv2.__version__,
            "python": platform.python_version(), "platform": platform.platform(),
            "processor": platform.processor() or platform.machine(),
            "loadavg_1m": os.getloadavg()[0] if hasattr(os, "getloadavg") else None}


def _yes(b: bool) -> str:
    return "yes" if b else "NO"


def print_report(res: dict) -> None:
    m, p = res["machine"], print
    p(f"target-tracker render benchmark   cpu_count={m['cpu_count']} (affinity {m['cpu_affinity']}), "
      f"numpy {m['numpy']}, opencv {m['opencv']}, Python {m['python']}, load {m['loadavg_1m']:.2f}")
    p(f"{res['ticks']} timed ticks per scenario after {WARMUP_TICKS} warm-up; budget {BUDGET_MS:.1f} ms/tick "
      f"(15 Hz), aim {AIM_RTF:g}x real time = median <= {BUDGET_MS / AIM_RTF:.1f} ms")
    p("")
    p("1-2. Full simulator tick (everything sim.step() does)")
    p(f"  {'scenario':<16}{'cameras':<52}{'median ms':>10}{'p95 ms':>9}{'RTF':>8}  aim 3x")
    for key in ("square", "tmf"):
        r = res[key]
        cams = ", ".join(f"{c['camera']}{'+depth' if c['depth'] else ''} {c['render_grid'][0]}x{c['render_grid'][1]}"
                         for c in r["cameras"])
        p(f"  {r['scenario']:<16}{cams:<52}{r['median_ms']:>10.2f}{r['p95_ms']:>9.2f}{r['rtf']:>7.2f}x  "
          f"{_yes(r['meets_aim'])}")
    p("  (render grids: columns x column_supersample; omni: a 1024-column polar panorama, remapped to the ring)")
    p("")
    p("  Stage medians per tick, ms (share of total tick time)")
    p(f"  {'scenario':<16}" + "".join(f"{s:>16}" for s in STAGES))
    for key in ("square", "tmf"):
        r = res[key]
        p(f"  {r['scenario']:<16}" + "".join(
            f"{r['stages'][s]['median_ms']:>8.2f} ({100 * r['stages'][s]['share']:>4.1f}%)" for s in STAGES))
    for s in STAGES:
        p(f"    {s:<9} {STAGE_NOTES[s]}")
    p("")
    g = res["growth"]
    p("3. Growth with extra obstacles (square scenario, stereo left + right + depth)")
    p(f"  {'extra':>6}{'prims':>7}{'median ms':>11}{'p95 ms':>9}{'geometry ms':>13}{'RTF':>8}  aim 3x")
    for row in g["rows"]:
        p(f"  {row['extra_obstacles']:>6}{row['n_prims']:>7}{row['median_ms']:>11.2f}{row['p95_ms']:>9.2f}"
          f"{row['geometry_median_ms']:>13.2f}{row['rtf']:>7.2f}x  {_yes(row['meets_aim'])}")
    until = g["obstacles_until_aim_missed"]
    p(f"  slope {g['slope_ms_per_obstacle']:.3f} ms per added obstacle (least squares on medians, "
      f"intercept {g['intercept_ms']:.2f} ms, R^2 {g['r2']:.2f}); geometry pass alone "
      f"{g['geometry_slope_ms_per_obstacle']:.3f} ms per obstacle")
    if until is not None:
        p(f"  linear extrapolation: the 3x aim is missed at about {until:.0f} extra obstacles")
    p("")
    b = res["baseline"]
    p(f"4. Baseline: naive per-pixel ray cast vs fast geometry pass, camera '{b['camera']}' "
      f"{b['image'][0]}x{b['image'][1]}, square, {b['frames']} frames, {b['prims_per_frame']} prims + floor, "
      f"ceiling, 4 walls")
    p(f"  {'renderer':<58}{'median ms':>10}{'p95 ms':>9}{'speed-up':>10}{'OBJ agree':>11}")
    fg = b["fast_geometry"]
    p(f"  {'fast GridRenderer.render (median of ' + str(fg['repeats_per_frame']) + ' per frame)':<58}"
      f"{fg['median_ms']:>10.2f}{fg['p95_ms']:>9.2f}{'1.0x':>10}{'-':>11}")
    for mode, label in (("sides", "naive, side walls only (the fast renderer's surface model)"),
                        ("solids", "naive, 3-D solids (box slabs, cylinder caps)")):
        n = b[f"naive_{mode}"]
        p(f"  {label:<58}{n['median_ms']:>10.2f}{n['p95_ms']:>9.2f}{n['speedup']:>9.1f}x"
          f"{100 * n['obj_agreement']:>10.3f}%")
    p(f"  horizontal range where ids agree: max relative difference "
      f"{b['naive_sides']['r_max_rel_diff_where_ids_agree']:.1e} (float32 buffers)")
    p("  Object-id agreement on other scenes (not timed):")
    for c in res["agreement_checks"]:
        p(f"    {c['case']:<26} {c['frames']} frames: side walls {100 * c['obj_agreement_sides']:.3f}%, "
          f"3-D solids {100 * c['obj_agreement_solids']:.3f}%")
    p("  (solids differ where a camera looks down on a primitive's top, which the 2.5-D renderer does not draw)")
    p("")
    p(f"total benchmark wall time {res['wall_s']:.1f} s")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.bench_render", description=__doc__.split("\n\n")[0])
    ap.add_argument("--ticks", type=int, default=60, help="timed ticks per scenario (default 60)")
    ap.add_argument("--frames", type=int, default=10, help="frames for the naive baseline (default 10)")
    ap.add_argument("--json", type=Path, help="also write every number to this JSON file")
    args = ap.parse_args(argv)
    if args.ticks < 2 or args.frames < 1:
        ap.error("--ticks must be >= 2 and --frames >= 1")
    t0 = time.perf_counter()
    res = {"machine": machine(), "ticks": args.ticks, "warmup_ticks": WARMUP_TICKS, "budget_ms": BUDGET_MS,
           "aim_rtf": AIM_RTF, "aim_ms": BUDGET_MS / AIM_RTF, "stage_notes": STAGE_NOTES}
    res["square"] = time_ticks(load_scenario("square"), args.ticks)
    res["tmf"] = time_ticks(load_scenario("tmf_two_robots"), args.ticks)
    res["growth"] = growth(args.ticks)
    res["baseline"] = baseline(args.frames)
    res["agreement_checks"] = agreement_checks()
    res["wall_s"] = time.perf_counter() - t0
    print_report(res)
    write_json(args.json, res)
    if args.json:
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
