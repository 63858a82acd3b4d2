"""Soak: the whole mission (simulator, tree, trace, report) for a long run, its resident memory sampled as it goes.

An onboard run lasts hours: at 15 Hz, 8 hours is 432,000 ticks. Memory that grows by a few kilobytes a tick
(the loop once kept every trace line for its final summary) adds gigabytes over such a run, so the figure is
the growth of the resident set after warm-up (maps, caches and the ONNX session are built by then), against
the goal of at most 20 MB over 100,000 ticks. The target walks the ``square`` loop for the whole run, so the
tree follows, verifies and re-detects all along; the cameras run at 320x240 so that 100,000 ticks take minutes,
not hours (the loop's memory does not depend on the image size: every image is dropped after its tick).

    python -m bench.soak [--ticks 100000] [--scenario square] [--trace FILE] [--json FILE]
"""

from __future__ import annotations

import argparse
import copy
import os
import platform
import time
from pathlib import Path

from tqdm import tqdm

from app.config import load_mission_config
from app.mission import run_mission
from bench.results import write_json
from sim_fixtures.scenario import load_scenario, scenario_from_dict

GOAL_MB = 20.0


def rss_mb() -> float:
    """This process's resident set size, from /proc (Linux), in MiB."""
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    raise RuntimeError("no VmRSS in /proc/self/status")


def long_scenario(name: str, ticks: int, width: int = 320, height: int = 240):
    """``name`` stretched to ``ticks`` ticks, its target looping its waypoints, its cameras at ``width`` x
    ``height``."""
    base = load_scenario(name)
    raw = copy.deepcopy(base.raw)
    raw["duration_s"] = (ticks + 1) * base.dt_s
    raw["target"]["loop"] = True
    for robot in raw["robots"]:
        for kind in robot.get("sensors", ["stereo"]):
            if kind in ("stereo", "rgbd", "mono"):
                robot.setdefault(kind, {}).update({"width": width, "height": height})
    return scenario_from_dict(raw, f"{name} (soak)")


def soak(ticks: int, scenario_name: str, trace: Path | None, every: int = 1000) -> dict:
    scenario = long_scenario(scenario_name, ticks)
    config = load_mission_config(None, scenario.mission)
    samples: list[tuple[int, float]] = []
    bar = tqdm(total=ticks, desc="soak", unit="tick")
    count = [0]

    def on_tick(lines, bundles) -> None:
        count[0] += 1
        bar.update(1)
        if count[0] % every == 0:
            samples.append((count[0], rss_mb()))
            bar.set_postfix(rss_mb=f"{samples[-1][1]:.0f}")

    t0 = time.perf_counter()
    out = run_mission(scenario, config, max_ticks=ticks, trace=trace, on_tick=on_tick)
    bar.close()
    wall = time.perf_counter() - t0
    warm = next((s for s in samples if s[0] >= max(every, ticks // 10)), samples[0])
    last = samples[-1]
    growth = last[1] - warm[1]
    return {
        "ticks": out["ticks"], "scenario": scenario_name, "wall_s": wall, "ticks_per_s": out["ticks"] / wall,
        "rss_warm_mb": warm[1], "rss_warm_tick": warm[0], "rss_end_mb": last[1],
        "rss_peak_mb": max(s[1] for s in samples),
        "growth_mb": growth, "growth_kb_per_1000_ticks": 1024.0 * growth / max(1, (last[0] - warm[0]) / 1000),
        "goal_mb": GOAL_MB, "pass": growth <= GOAL_MB, "samples": samples,
        "estimate_coverage": out["estimate_coverage"], "rmse_m": out.get("rmse_m"),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ticks", type=int, default=100_000)
    p.add_argument("--scenario", default="square")
    p.add_argument("--trace", type=Path, help="write the trace too (about 1.5 KB a tick)")
    p.add_argument("--json", type=Path)
    args = p.parse_args()
    r = soak(args.ticks, args.scenario, args.trace, every=max(100, args.ticks // 100))
    print(f"soak {r['scenario']}: {r['ticks']} ticks in {r['wall_s']:.0f} s ({r['ticks_per_s']:.0f} ticks/s); "
          f"RSS {r['rss_warm_mb']:.1f} MB at tick {r['rss_warm_tick']} -> {r['rss_end_mb']:.1f} MB at the end "
          f"(peak {r['rss_peak_mb']:.1f}): growth {r['growth_mb']:+.1f} MB (goal <= {GOAL_MB:.0f} MB: "
          f"{'yes' if r['pass'] else 'NO'}); estimate on {100 * r['estimate_coverage']:.1f} % of ticks")
    write_json(args.json, r)
    return 0 if r["pass"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
