"""``target-tracker sim``: run a scenario in the simulator alone, optionally recording a fixture stream."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from app import strict_json
from sim_fixtures.recording import Recorder
from sim_fixtures.scenario import Scenario
from sim_fixtures.simulator import Simulator


def run_sim(scenario: Scenario, record: Path | None = None, max_ticks: int | None = None, rgb_format: str = "png",
            report: Path | None = None, progress: bool = True, overwrite: bool = False) -> dict[str, Any]:
    """Step the scenario (robots follow their scripted commands), record it, and summarise what happened."""
    sim = Simulator(scenario)
    n = scenario.n_ticks if max_ticks is None else max(1, min(max_ticks, scenario.n_ticks))
    recorder = (Recorder(record, scenario.raw, sim.camera_infos(), scenario.dt_s, rgb_format=rgb_format,
                         overwrite=overwrite) if record else None)
    tick_ms, write_ms = [], []
    collisions: dict[str, int] = {name: 0 for name in sim.robots}
    seen: dict[str, dict[str, int]] = {name: {} for name in sim.robots}
    fixes = dict.fromkeys(sim.robots, 0)
    start = time.perf_counter()
    bundles = None
    try:
        for _ in tqdm(range(n), desc=f"sim {scenario.name}", unit="tick", disable=not progress):
            t0 = time.perf_counter()
            bundles = sim.reset() if bundles is None else sim.step()
            tick_ms.append(1000 * (time.perf_counter() - t0))
            for name, b in bundles.items():
                collisions[name] += bool(b.truth.collisions)
                fixes[name] += b.marker is not None
                for cam, boxes in b.truth.boxes.items():
                    if any(bx.actor == "target" and bx.box is not None for bx in boxes):
                        seen[name][cam] = seen[name].get(cam, 0) + 1
            if recorder:
                t1 = time.perf_counter()
                recorder.write(bundles)
                write_ms.append(1000 * (time.perf_counter() - t1))
    except BaseException as exc:  # Ctrl-C, SIGTERM, a crash: what was written stays, marked incomplete
        if recorder:
            recorder.__exit__(type(exc), exc, exc.__traceback__)
        raise
    if recorder:
        recorder.close()
    wall = time.perf_counter() - start
    robots = {}
    for name, b in (bundles or {}).items():
        tx, ty, tth = b.truth.robot_pose
        o = b.odometry
        robots[name] = {
            "collision_ticks": collisions[name],
            "marker_fixes": fixes[name],
            "odometry_drift_m": math.hypot(o.x - tx, o.y - ty),
            "odometry_heading_drift_rad": abs(math.remainder(o.theta - tth, 2 * math.pi)),
            "target_visible_share": {cam: k / n for cam, k in seen[name].items()},
        }
    out = {
        "scenario": scenario.name, "seed": scenario.seed, "ticks": n, "dt_s": scenario.dt_s,
        "sim_time_s": n * scenario.dt_s, "wall_s": wall,
        "tick_ms_median": float(np.median(tick_ms)), "tick_ms_p95": float(np.percentile(tick_ms, 95)),
        "realtime_factor": scenario.dt_s * 1000 / float(np.median(tick_ms)),
        "record_ms_median": float(np.median(write_ms)) if write_ms else None,
        "recording": str(record) if record else None, "robots": robots,
    }
    if report:
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(strict_json.dumps(out, indent=2) + "\n")
    return out
