"""What the rerun recording costs: loop time of the simulated mission on ``square`` with and without the
recorder at its default settings, interleaved in one run, and the size of a one-minute recording.

The loop time is the wall time from one tick to the next (simulator, tree and any observer), so the
recorder's flushes and its JPEG thread count. The process's CPU time (every thread: the recorder's JPEG
worker and rerun's own threads included) is reported beside it: on a shared machine it moves less with
what else is running. The aim (issue 6): overhead at most 20 % of the loop time
and at most 50 MB for the one-minute scenario. The recorder's own time per tick is also compared with
the tree's tick alone, which is what a robot without a simulator would pay.

    python -m bench.bench_recording [--ticks 300] [--repeats 3] [--json FILE] [--no-size]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.config import mission_config
from app.mission import run_mission
from app.rerun_recorder import RecorderOptions, RerunRecorder
from bench.results import write_json
from sim_fixtures.scenario import load_scenario


def _run(scenario: Any, ticks: int, recorder: RerunRecorder | None) -> dict[str, Any]:
    stamps: list[float] = []
    t0, c0 = time.perf_counter(), time.process_time()
    out = run_mission(scenario, mission_config(scenario.mission), max_ticks=ticks,
                      observers=[recorder] if recorder else [],
                      on_tick=lambda lines, b: stamps.append(time.perf_counter()))
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    period = np.diff(stamps) * 1000.0
    return {"wall_s": wall, "cpu_ms_per_tick": 1000.0 * cpu / ticks,
            "period_ms_mean": float(period.mean()), "period_ms_median": float(np.median(period)),
            "tree_ms_median": float(out["loop_ms_median"]),
            "recorder_ms": None if recorder is None else list(recorder.cost_ms)}


def _summary(runs: list[dict[str, Any]]) -> dict[str, float]:
    return {"period_ms_mean": float(np.mean([r["period_ms_mean"] for r in runs])),
            "cpu_ms_per_tick": float(np.mean([r["cpu_ms_per_tick"] for r in runs])),
            "period_ms_median": float(np.median([r["period_ms_median"] for r in runs])),
            "tree_ms_median": float(np.median([r["tree_ms_median"] for r in runs]))}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default="square")
    p.add_argument("--ticks", type=int, default=300)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--no-size", action="store_true", help="skip the one-minute recording")
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    sc = load_scenario(args.scenario)
    tmp = Path(tempfile.mkdtemp(prefix="bench_recording_"))
    plain, recorded = [], []
    for k in range(args.repeats):  # interleaved, alternating which goes first
        order = (False, True) if k % 2 == 0 else (True, False)
        for with_rec in order:
            rec = RerunRecorder(RecorderOptions(path=tmp / f"run{k}.rrd")) if with_rec else None
            (recorded if with_rec else plain).append(_run(sc, args.ticks, rec))
    a, b = _summary(plain), _summary(recorded)
    own = np.concatenate([r["recorder_ms"] for r in recorded])
    overhead = b["period_ms_mean"] / a["period_ms_mean"] - 1.0
    cpu_overhead = b["cpu_ms_per_tick"] / a["cpu_ms_per_tick"] - 1.0
    out: dict[str, Any] = {
        "scenario": sc.name, "ticks": args.ticks, "repeats": args.repeats, "cpu_count": os.cpu_count(),
        "load_average": os.getloadavg(), "python": platform.python_version(),
        "defaults": {k: v for k, v in vars(RecorderOptions(path=Path("x.rrd"))).items() if k != "path"},
        "without": a, "with": b, "overhead_of_loop": overhead, "cpu_overhead": cpu_overhead,
        "recorder_ms": {"mean": float(own.mean()), "median": float(np.median(own)),
                        "p95": float(np.percentile(own, 95)), "max": float(own.max())},
        "recorder_vs_tree_tick": float(own.mean()) / a["tree_ms_median"],
    }
    print(f"recording benchmark: {sc.name}, {args.ticks} ticks x {args.repeats} repeats per mode, interleaved "
          f"(load average {out['load_average'][0]:.1f} on {os.cpu_count()} cores)")
    print(f"  loop time, mean ms/tick:   without {a['period_ms_mean']:6.2f}   with {b['period_ms_mean']:6.2f}   "
          f"overhead {100 * overhead:+.1f}% (aim: at most 20%)")
    print(f"  loop time, median ms/tick: without {a['period_ms_median']:6.2f}   with {b['period_ms_median']:6.2f}")
    print(f"  CPU time, all threads, ms/tick: without {a['cpu_ms_per_tick']:6.2f}   with {b['cpu_ms_per_tick']:6.2f} "
          f"overhead {100 * cpu_overhead:+.1f}%")
    r = out["recorder_ms"]
    print(f"  recorder's own time per tick: mean {r['mean']:.2f} ms, median {r['median']:.2f}, p95 {r['p95']:.2f}, "
          f"max {r['max']:.1f} (flushes); {100 * out['recorder_vs_tree_tick']:.0f}% of the tree's tick "
          f"({a['tree_ms_median']:.2f} ms median)")
    if not args.no_size:
        path = tmp / "minute.rrd"
        t0 = time.perf_counter()
        run_mission(sc, mission_config(sc.mission), observers=[RerunRecorder(RecorderOptions(path=path))])
        out["minute"] = {"ticks": sc.n_ticks, "duration_s": sc.duration_s, "size_mb": path.stat().st_size / 1e6,
                         "wall_s": time.perf_counter() - t0}
        print(f"  one-minute recording ({sc.duration_s:.0f} s, {sc.n_ticks} ticks, defaults): "
              f"{out['minute']['size_mb']:.1f} MB (aim: at most 50 MB)")
    for f in tmp.iterdir():
        f.unlink()
    tmp.rmdir()
    write_json(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
