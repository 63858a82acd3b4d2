"""Fusion of many robots' estimates: MAP (product of Gaussians), MapFuser (learnt variances, prior),
covariance intersection, and Hungarian assignment, against a plain average in the same run.

    python -m bench.bench_fusion [--robots 100] [--repeats 300] [--json FILE]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from bench.results import median_ms, write_json
from perception.assignment import Assigner
from perception.fusion import MapFuser, SensorEstimate, covariance_intersection, map_fuse


def _estimates(rng: np.random.Generator, k: int) -> list[SensorEstimate]:
    out = []
    for i in range(k):
        a = rng.normal(size=(2, 2)) * 0.05
        cov = a @ a.T + np.eye(2) * 0.01
        out.append(SensorEstimate(f"robot{i}", "stereo_ir", rng.normal([3.0, 2.0], 0.1), cov, 0.0))
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--robots", type=int, default=100)
    p.add_argument("--repeats", type=int, default=300)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    rng = np.random.default_rng(0)
    est = _estimates(rng, args.robots)
    fuser = MapFuser()
    robots = {f"robot{i}": rng.uniform(0, 10, 2) for i in range(args.robots)}
    targets = {f"person{j}": rng.uniform(0, 10, 2) for j in range(10)}
    assigner = Assigner(gate_m=8.0, switch_penalty_m=0.5)
    res = {
        "average_ms": median_ms(lambda: np.mean([e.xy for e in est], axis=0), args.repeats),
        "map_fuse_ms": median_ms(lambda: map_fuse(est), args.repeats),
        "map_fuser_ms": median_ms(lambda: fuser.fuse(est), args.repeats),
        "covariance_intersection_ms": median_ms(lambda: covariance_intersection(est), max(args.repeats // 10, 5)),
        "hungarian_ms": median_ms(lambda: assigner.assign(robots, targets), args.repeats),
    }
    print(f"fusion benchmark: {args.robots} robots' estimates, median of {args.repeats} runs")
    for k, v in res.items():
        print(f"  {k:28s} {v:8.3f} ms   ({v / res['average_ms']:.1f}x the plain average)")
    print(f"  MAP fusion of {args.robots} estimates under 1 ms: {'yes' if res['map_fuser_ms'] < 1.0 else 'NO'}")
    write_json(args.json, {"robots": args.robots, **res})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
