"""The O-D bearing: what the cylinder fit costs and gains over the middle of the legs' azimuth range, and what the
ring camera's azimuth supersampling costs per frame, on the TMF scenario's ring images, in the same run.

    python -m bench.bench_ring_centre [--repeats 10] [--json FILE]

1. Ring centre per frame (``experiments.tmf.experiment.person_centre``): ``TmfSettings.ring_centre`` ``legs_range``
   (the baseline) against ``cylinders`` (:func:`experiments.tmf.omni_legs.fit_ring_legs` on top of it): median ms,
   the ratio, and each one's bearing error against the simulator's truth, at the three static ranges as written and
   turned by 30 degrees.
2. Rendering the ring camera (``Simulator.render_view`` of the O-D robot's frame) with 1 and 4 panorama samples per
   azimuth column: median ms and the ratio.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from bench.results import median_ms, write_json

PLACES = {"close": (1.812, 3.0), "medium": (2.35, 3.0), "long": (2.751, 3.0)}
TURNS_DEG = (0.0, 30.0)


def _simulator(supersample: int):
    from experiments.tmf.experiment import SCENARIO
    from sim_fixtures.scenario import load_scenario, with_column_supersample
    from sim_fixtures.simulator import Simulator

    return Simulator(with_column_supersample(load_scenario(SCENARIO), supersample))


def _bearing_error_deg(u: float, v: float, info, pose, x: float, y: float) -> float:
    from perception.cameras import project_world

    uv, _ = project_world(np.array([[x, y, 0.5]]), pose, info)
    true = math.atan2(uv[0, 1] - info.cy, uv[0, 0] - info.cx)
    return math.degrees(math.remainder(math.atan2(v - info.cy, u - info.cx) - true, 2 * math.pi))


def main(argv: list[str] | None = None) -> int:
    from experiments.tmf import experiment as tmf

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=10)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    sims = {k: _simulator(k) for k in (1, 4)}
    poses = {name: tuple(r.spec.start_pose) for name, r in sims[4].robots.items()}
    info = sims[4].camera_infos()["omni_ir"]["omni"]
    print(f"ring centre benchmark: one 640x480 ring image per stance, median of {args.repeats} runs")
    rows: dict[str, dict] = {}
    for name, (x, y) in PLACES.items():
        for turn in TURNS_DEG:
            state = {"target": (x, y, math.pi + math.radians(turn), False, 0.0)}
            frame = sims[4].render_view(poses, state)["omni_ir"]
            image, pose = frame.images["omni"], frame.truth.robot_pose
            box = next(b for b in frame.truth.boxes["omni"] if b.actor == "target").box
            row = {}
            for m in ("legs_range", "cylinders"):
                st = dataclasses.replace(tmf.TmfSettings(), ring_centre=m)
                u, v = tmf.person_centre(image, box, info, st)
                row[f"{m}_ms"] = median_ms(lambda im=image, b=box, st=st: tmf.person_centre(im, b, info, st),
                                           args.repeats)
                row[f"{m}_error_deg"] = _bearing_error_deg(u, v, info, pose, x, y)
            row["ratio"] = row["cylinders_ms"] / row["legs_range_ms"]
            rows[f"{name}_{turn:g}"] = row
            print(f"  {name:6s} turned {turn:4.0f} deg: legs range {row['legs_range_ms']:5.2f} ms "
                  f"({row['legs_range_error_deg']:+.3f} deg), cylinders {row['cylinders_ms']:5.2f} ms "
                  f"({row['cylinders_error_deg']:+.3f} deg), {row['ratio']:.1f}x")
    render = {}
    state = {"target": (*PLACES["medium"], math.pi, False, 0.0)}
    for k, sim in sims.items():
        render[f"samples_{k}_ms"] = median_ms(lambda s=sim: s.render_view(poses, state), args.repeats)
    render["ratio"] = render["samples_4_ms"] / render["samples_1_ms"]
    print(f"  render both robots' cameras: 1 sample per column {render['samples_1_ms']:.1f} ms, 4 samples "
          f"{render['samples_4_ms']:.1f} ms ({render['ratio']:.2f}x)")
    for m in ("legs_range", "cylinders"):
        errs = [abs(r[f"{m}_error_deg"]) for r in rows.values()]
        print(f"  {m}: mean |bearing error| {np.mean(errs):.3f} deg")
    write_json(args.json, {"repeats": args.repeats, "stances": rows, "render": render})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
