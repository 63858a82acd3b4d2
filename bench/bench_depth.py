"""Per-frame depth work: the target's box depth (``box_depth``) and the free space ahead
(``free_space_from_depth``), against full-frame work measured in the same run.

    python -m bench.bench_depth [--repeats 200] [--json FILE]

The frame is the simulator's 640x480 stereo depth of a person 4 m ahead with a box 1.2 m ahead of the robot
(the scenes of tests/test_projection.py and tests/test_obstacles.py). The baseline is one pass over the whole
frame, ``np.nanmedian`` of every pixel. ``box_depth`` reads only the box's inner half (its two-pass front
cluster included): timed on the person's box there and on a 300x400 px box, a person about 1 m away.
``free_space_from_depth`` reads every ``stride``-th pixel of every ``stride``-th row; also timed at stride 1
(every pixel) for scale.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import numpy as np

from bench.results import median_ms, write_json
from perception.obstacles import ObstacleConfig, free_space_from_depth
from perception.projection import box_depth

CLOSE_BOX = (170.0, 40.0, 300.0, 400.0)  # x, y, w, h: the size of a person's box at about 1 m


def _frame():
    from sim_fixtures.builder import box, build_scenario, human, tracker
    from sim_fixtures.simulator import Simulator

    sc = build_scenario(target=human([(5.0, 3.2)]), robots=[tracker((1.0, 3.0, 0.0))],
                        obstacles=[box((2.4, 2.5), (0.4, 0.6, 0.8))], size_m=(8.0, 6.0),
                        world={"lighting": {"variation": 0.0}})
    sim = Simulator(sc)
    b = sim.reset()["tracker"]
    info = sim.camera_infos()["tracker"]["left"]
    person = next(t for t in b.truth.boxes["left"] if t.actor == "target").box
    return b.depth, info, person


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=200)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    depth, info, person = _frame()
    cfg = ObstacleConfig()
    sample = box_depth(depth, person)
    if sample is None:
        raise RuntimeError("the person's box has no depth: the benchmark scene is broken")
    res = {
        "full_frame_nanmedian_ms": median_ms(lambda: np.nanmedian(depth), args.repeats),
        "box_depth_ms": median_ms(lambda: box_depth(depth, person), args.repeats),
        "box_depth_300x400_ms": median_ms(lambda: box_depth(depth, CLOSE_BOX), args.repeats),
        f"free_space_stride{cfg.stride}_ms": median_ms(lambda: free_space_from_depth(depth, info, cfg), args.repeats),
        "free_space_stride1_ms": median_ms(lambda: free_space_from_depth(depth, info, replace(cfg, stride=1)),
                                           max(args.repeats // 10, 5)),
    }
    base = res["full_frame_nanmedian_ms"]
    ratios = {k.removesuffix("_ms") + "_vs_full_frame": v / base for k, v in res.items()
              if k != "full_frame_nanmedian_ms"}
    x, y, w, h = person
    print(f"depth benchmark: one {depth.shape[1]}x{depth.shape[0]} frame, median of {args.repeats} runs; "
          f"person's box {w:.0f}x{h:.0f} px at {sample.depth_m:.2f} m")
    for k, v in res.items():
        ratio = "baseline" if k == "full_frame_nanmedian_ms" else f"{v / base:.3f}x the full-frame pass"
        print(f"  {k:28s} {v:8.3f} ms   ({ratio})")
    write_json(args.json, {"repeats": args.repeats, "box_px": [w, h], "stride": cfg.stride, **res, **ratios})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
