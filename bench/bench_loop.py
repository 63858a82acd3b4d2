"""Loop rate of the full mission tick (tracking, verification, projection, localisation, obstacles, tree)
at 640x480 without rendering, against a baseline that runs the detector on every frame, in the same run.

Frames are rendered once up front (the simulator driven by the mission itself), then the tree is
ticked over the same frames in each mode with OpenCV and onnxruntime on one thread. The tracking mode runs
as a live robot does: the detector on its worker thread, its result read as soon as it is done
(perception.detectors.background), so that a tick that confirms the lock does not wait for the network; the
aim is a tick p95 at most 2x the median. The baseline runs the detector in the tick, every tick.

    python -m bench.bench_loop [--ticks 150] [--scenario square] [--json FILE]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import cv2
import numpy as np
import py_trees

from app.config import mission_config
from app.mission import run_mission
from app.mission_loop import target_class_for
from app.robot_runner import build_context, make_robot_run, tick_robot
from bench.results import write_json
from sim_fixtures.robot_io import scenario_target_class
from sim_fixtures.scenario import load_scenario
from sim_fixtures.simulator import Simulator


def _frames(scenario, config, ticks: int) -> tuple[list, dict]:
    frames = []
    run_mission(scenario, config, max_ticks=ticks, on_tick=lambda lines, bundles: frames.append(bundles))
    return frames, Simulator(scenario).camera_infos()


def _time_mode(scenario, config, frames, infos, repeats: int, live: bool) -> dict:
    name = next(iter(frames[0]))
    per_tick, stages = [], {}
    for _ in range(repeats):
        py_trees.blackboard.Blackboard.clear()
        target = target_class_for(config, scenario_target_class(scenario))
        ctx = build_context(name, infos[name][config.camera], config, target, scenario.robot(name).start_pose,
                            live=live)
        run = make_robot_run(ctx)
        for bundles in frames:
            t0 = time.perf_counter()
            line = tick_robot(run, bundles[name])
            per_tick.append(1000 * (time.perf_counter() - t0))
            for k, v in line["stage_ms"].items():
                stages.setdefault(k, []).append(v)
        if ctx.background_detector is not None:
            ctx.background_detector.close()
    ms = np.array(per_tick[len(frames) // 10:])  # drop the lock-on ticks at the start of each repeat
    return {"median_ms": float(np.median(ms)), "p95_ms": float(np.percentile(ms, 95)),
            "p95_over_median": float(np.percentile(ms, 95) / np.median(ms)), "hz": 1000.0 / float(np.median(ms)),
            "stages_mean_ms": {k: float(np.mean(v)) for k, v in sorted(stages.items())}}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="square")
    p.add_argument("--ticks", type=int, default=150)
    p.add_argument("--repeats", type=int, default=2)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    cv2.setNumThreads(1)
    sc = load_scenario(args.scenario)
    tracking = mission_config({**sc.mission, "detector": {"threads": 1}})
    baseline = mission_config({**sc.mission, "detector": {"threads": 1, "latency_ticks": 0},
                               "tracking": {"confirm_every": 1}})
    t0 = time.perf_counter()
    frames, infos = _frames(sc, tracking, args.ticks)
    render_s = time.perf_counter() - t0
    res_t = _time_mode(sc, tracking, frames, infos, args.repeats, live=True)
    in_tick = mission_config({**sc.mission, "detector": {"threads": 1, "latency_ticks": 0}})
    res_s = _time_mode(sc, in_tick, frames, infos, args.repeats, live=False)
    res_b = _time_mode(sc, baseline, frames, infos, args.repeats, live=False)
    ratio = res_b["median_ms"] / res_t["median_ms"]
    out = {"scenario": sc.name, "ticks": len(frames), "cpu_count": os.cpu_count(), "python": platform.python_version(),
           "opencv_threads": cv2.getNumThreads(), "tracking": res_t, "tracking_detector_in_tick": res_s,
           "detect_every_frame": res_b,
           "speedup_tracking_vs_baseline": ratio, "frames_render_s": render_s}
    print(f"mission loop benchmark: {sc.name}, {len(frames)} frames at 640x480, one thread, {args.repeats} repeats")
    print(f"  {'mode':28s} {'median ms':>10s} {'p95 ms':>8s} {'Hz':>7s}")
    for label, r in (("tracking (detector every N)", res_t), ("  ... the detector in the tick", res_s),
                     ("detector on every frame", res_b)):
        print(f"  {label:28s} {r['median_ms']:10.2f} {r['p95_ms']:8.2f} {r['hz']:7.0f}")
    print(f"  tracking is {ratio:.2f}x the baseline's rate (aim: at least 3x, and above 100 Hz)")
    print(f"  tracking tick p95 is {res_t['p95_over_median']:.2f}x its median (aim: at most 2x; the detector runs "
          f"beside the loop), against {res_s['p95_over_median']:.2f}x with the detector in the tick")
    print("  mean per-stage ms per tick (tracking | baseline):")
    for k in sorted(set(res_t["stages_mean_ms"]) | set(res_b["stages_mean_ms"])):
        print(f"    {k:12s} {res_t['stages_mean_ms'].get(k, 0):7.2f} | {res_b['stages_mean_ms'].get(k, 0):7.2f}")
    write_json(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
