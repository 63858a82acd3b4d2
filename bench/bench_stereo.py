"""Stereo IR per frame: the paper's features alone against the features plus the legs' midpoint
(``StereoConfig(centre="legs")``), on simulated thermal pairs of a person at the TMF ranges, in the same run.

    python -m bench.bench_stereo [--repeats 30] [--json FILE]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from bench.results import median_ms, write_json
from perception.stereo_thermal import StereoConfig, locate_person

RANGES_M = (0.762, 1.3, 1.701, 3.0)
ROBOT = (1.0, 2.9, 0.0)  # the stereo_ir left camera at world (1.05, 3.0), looking along +x
BASELINE_M = 0.2


def _frame(range_m: float):
    from sim_fixtures.builder import build_scenario, human, tracker
    from sim_fixtures.simulator import Simulator

    sc = build_scenario(target=human([(1.05 + range_m, 3.0)], speed=0.4),
                        robots=[tracker(ROBOT, sensors=("stereo_ir",))], duration_s=1.0, seed=0)
    sim = Simulator(sc)
    b = sim.reset()["tracker"]
    info = sim.camera_infos()["tracker"]["ir_left"]
    box = next(t for t in b.truth.boxes["ir_left"] if t.actor == "target").box
    return b.images["ir_left"], b.images["ir_right"], box, info


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=30)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    features, legs = StereoConfig(centre="features"), StereoConfig(centre="legs")
    rows = {}
    print(f"stereo benchmark: one 640x480 thermal pair per range, median of {args.repeats} runs")
    for r in RANGES_M:
        pair = _frame(r)
        res = locate_person(*pair, BASELINE_M, legs)
        f_ms = median_ms(lambda p=pair: locate_person(*p, BASELINE_M, features), args.repeats)
        l_ms = median_ms(lambda p=pair: locate_person(*p, BASELINE_M, legs), args.repeats)
        rows[f"{r:g}"] = {"features_ms": f_ms, "legs_ms": l_ms, "ratio": l_ms / f_ms, "centre": res.centre_method}
        print(f"  {r:5.3f} m: features {f_ms:6.2f} ms, features + legs {l_ms:6.2f} ms ({l_ms / f_ms:.2f}x; "
              f"centre from the {res.centre_method})")
    write_json(args.json, {"repeats": args.repeats, "ranges": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
