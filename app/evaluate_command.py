"""``target-tracker evaluate DIR_OR_FILES...``: the mission on many scenarios, measured against issue 21's goals.

    target-tracker scenario generate --family crowd --n 40 --seed 2027 --out runs/eval/crowd
    target-tracker evaluate runs/eval/* --jobs 2 --plot runs/eval/families.png
    target-tracker evaluate runs/eval/open --json --max-ticks 150 > open.json

Each scenario runs headless with the default mission config (its own ``[mission]`` table, if any, over it; or
``--config``), no trace or recording; the rows come back in the order given, the same whatever ``--jobs`` is
(every run is deterministic given its seed, each in a process of its own). The family is the one a generated
scenario's name says (``crowd_s2027_03``), else ``other``.

Per scenario, from the run's report and its per-tick trace lines (simulator truth included):

    coverage          share of ticks with a target estimate (the report's estimate_coverage)
    rmse_m            the estimate's RMSE against the truth (Luo eq. 7, the report's)
    collisions        contacts begun (walls, obstacles, people, robots: the report's), and with what;
                      walked_into: contacts with a body that closed on the robot faster than the robot on it (over
                      the 0.2 s before), as scripted bystanders do, who never step aside; robot_collisions the rest
    time_lost_s       seconds in the recovery modes: going_to_last_known, searching, lost
    reacq_max_s       the longest reacquisition delay: the target back in view until tracked (the report's)
    avoid_free_s      seconds in mode "avoiding" while the corridor was free (below), each tick judged on its own;
                      avoid_free_stop_s the part of it stopped, backing off or turning away (the escalation), not
                      only slowing and steering; avoid_free_starts the avoidance spells that began with it free
    standoff_share    share of ticks the true range to the target lies within follow.standoff_m +- STANDOFF_BAND_M
    unseen_in_view_s  seconds the target was in view (truth: >= 30 % of it visible) but not tracked
                      (target_status neither tracking nor reacquiring)
    on_true_target    of the ticks with an estimate, the share nearer the target's truth than every other body's
                      (None without bystanders); the crowd goal pools these ticks over the family

The corridor: the area the robot's disc (radius_m) sweeps driving straight ahead (along its camera axis, the
only way the mission drives forward) over its braking distance from follow.max_speed_mps: one tick at that speed
plus v^2 / (2 a), with a the simulated drive's acceleration limit (sim_fixtures.kinematics). It is free when no
wall, obstacle footprint or other body (target, bystanders, robots; the simulator's radii) comes within
FREE_MARGIN_M (0.5 m) of it, all from the simulator's truth (``robot_pose_gt``, ``target_gt``, ``others_gt``).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from app import strict_json
from app.cli_args import positive_int
from sim_fixtures.scenario import Scenario, ScenarioError, load_scenario, resolve_scenario_path
from sim_fixtures.scenario_families import FAMILIES, family_of, footprint_distance, segment_points, wall_distance

# issue 21's goals, over 40 generated scenarios per family
COVERAGE_GOAL = 0.9  # estimate coverage at least this ...
COVERAGE_SHARE_GOAL = 0.9  # ... on at least this share of the scenarios
RMSE_MEDIAN_GOAL_M = 0.08
ON_TARGET_GOAL = 0.95  # crowd: the estimate on the true target on this share of the ticks with an estimate
FREE_MARGIN_M = 0.5  # "nothing within 0.5 m of the robot's corridor"
STANDOFF_BAND_M = 0.4  # the Follow behaviour calls a target beyond standoff_m + 0.4 "approaching"
LOST_MODES = ("going_to_last_known", "searching", "lost")
TRACKED = ("tracking", "reacquiring")
COLLISION_GOAL_COUNTS_WALKED_INTO = True  # the issue's "no collision": also where a scripted body walked into it
METRICS = ("coverage", "rmse_m", "collisions", "robot_collisions", "time_lost_s", "reacq_max_s", "avoid_free_s",
           "avoid_free_stop_s", "avoid_free_starts", "standoff_share", "unseen_in_view_s", "on_true_target")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("inputs", nargs="+", metavar="DIR_OR_FILE",
                        help="scenario files, shipped names, or folders of *.toml (every file in them)")
    parser.add_argument("--jobs", type=int, default=1, metavar="N", help="scenarios at a time, in processes")
    parser.add_argument("--json", action="store_true", help="print one JSON object (rows, families, goals) only")
    parser.add_argument("--plot", type=Path, metavar="FILE.png", help="box and strip plots per family")
    parser.add_argument("--max-ticks", type=positive_int, metavar="N", help="stop each run after N ticks")
    parser.add_argument("--config", type=Path, metavar="FILE", help="mission config TOML over each scenario's own")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


# ---------------------------------------------------------------------------------------------- one scenario


def braking_distance(config: Any, dt_s: float) -> float:
    """How far the robot goes from its top follow speed before it stands: one tick, then v^2 / (2 a)."""
    from sim_fixtures.kinematics import HolonomicGeometry

    v, a = config.follow.max_speed_mps, HolonomicGeometry().max_accel_mps2
    return v * dt_s + v * v / (2.0 * a)


def _radii(scenario: Scenario) -> dict[str, float]:
    from sim_fixtures.world import HUMAN_RADIUS_M, ROBOT_TARGET_RADIUS_M

    def radius(kind: str) -> float:
        return HUMAN_RADIUS_M if kind == "human" else ROBOT_TARGET_RADIUS_M

    out = {"target": radius(scenario.target.kind)}
    out.update({b.name or f"bystander{i}": radius(b.kind) for i, b in enumerate(scenario.bystanders)})
    out.update({r.name: r.radius_m for r in scenario.robots})
    return out


def corridor_free(pose: Sequence[float], length: float, radius: float, scenario: Scenario,
                  bodies: dict[str, Sequence[float]], radii: dict[str, float]) -> bool:
    """Whether nothing comes within FREE_MARGIN_M of the disc swept from ``pose`` straight ahead over ``length``."""
    x, y, th = (float(v) for v in pose[:3])
    pts = segment_points((x, y), (x + length * math.cos(th), y + length * math.sin(th)), 0.02)
    reach = radius + FREE_MARGIN_M
    if np.min(wall_distance(pts, scenario.world.size_m)) <= reach:
        return False
    for ob in scenario.raw.get("world", {}).get("obstacles", []):
        if np.min(footprint_distance(pts, ob)) <= reach:
            return False
    for name, (bx, by) in bodies.items():
        if np.min(np.hypot(pts[:, 0] - bx, pts[:, 1] - by)) - radii.get(name, 0.25) <= reach:
            return False
    return True


class _Lines:
    """A mission observer keeping the trace fields the metrics need, and the avoidance stage from the tree log
    (which logs changes only)."""

    KEEP = ("t", "mode", "target_est", "target_gt", "target_visible", "target_status", "robot_pose_gt",
            "others_gt", "collisions")

    def __init__(self) -> None:
        self.lines: list[dict[str, Any]] = []
        self.avoid_feedback = ""

    def start(self, world: Any, runs: Any, cameras: Any) -> None:
        self.robot = next(iter(runs))

    def tick(self, lines: dict[str, dict[str, Any]], bundles: Any, runs: Any) -> None:
        line = lines.get(self.robot)
        if line is None:
            return
        for change in line.get("tree") or []:
            if change.get("path", "").endswith("AvoidObstacles"):
                self.avoid_feedback = str(change.get("feedback", ""))
        self.lines.append({**{k: line.get(k) for k in self.KEEP}, "avoid": self.avoid_feedback})

    def close(self, report: dict[str, Any]) -> None:
        pass


def contacts(lines: list[dict[str, Any]], window: int = 3) -> tuple[int, int]:
    """Contacts begun with each thing, and how many of them a body made, closing on the robot faster than the robot
    closed on it over the ``window`` ticks before."""
    begun = walked = 0
    for i, ln in enumerate(lines):
        before = set(lines[i - 1].get("collisions") or []) if i else set()
        for name in sorted(set(ln.get("collisions") or []) - before):
            begun += 1
            j = max(0, i - window)

            def body(line: dict[str, Any], name: str = name) -> Any:
                return line.get("target_gt") if name == "target" else \
                    (line.get("others_gt") or {}).get(name.removeprefix("robot:"))

            b1, b0, r1, r0 = body(ln), body(lines[j]), ln.get("robot_pose_gt"), lines[j].get("robot_pose_gt")
            span = ln["t"] - lines[j]["t"]
            if None in (b1, b0, r1, r0) or span <= 0:
                continue
            u = np.subtract(b1, r1[:2])
            u = u / max(float(np.hypot(*u)), 1e-9)
            robot_in = float(np.subtract(r1[:2], r0[:2]) @ u) / span
            body_in = -float(np.subtract(b1, b0) @ u) / span
            walked += body_in > robot_in
    return begun, walked


def evaluate_file(path: str, max_ticks: int | None = None, config_path: str | None = None) -> dict[str, Any]:
    """Run the mission on one scenario file and measure it: a row (see the module's docstring)."""
    import time

    from app.config import load_mission_config
    from app.mission import run_mission

    scenario = load_scenario(path)
    family = family_of(scenario.name) or "other"
    row: dict[str, Any] = {"scenario": scenario.name, "family": family, "file": str(path)}
    t0 = time.perf_counter()
    try:
        config = load_mission_config(config_path, scenario.mission)
        keep = _Lines()
        report = run_mission(scenario, config, max_ticks=max_ticks, observers=[keep])
    except Exception as exc:  # a crashed run is a result too: it fails every goal
        row.update({"error": f"{type(exc).__name__}: {exc}", "wall_s": time.perf_counter() - t0})
        return row
    row.update(measure(scenario, config, report, keep.lines))
    row["wall_s"] = round(time.perf_counter() - t0, 2)
    return row


def measure(scenario: Scenario, config: Any, report: dict[str, Any], lines: list[dict[str, Any]]) -> dict[str, Any]:
    """The metrics of one run from its report and its kept trace lines."""
    dt = scenario.dt_s
    robot = scenario.robots[0]
    rc = config.for_robot(robot.name)
    length, radii = braking_distance(rc, dt), _radii(scenario)
    avoid_free = avoid_free_stop = standoff = unseen = 0
    free_ticks: set[int] = set()
    on_target = with_est = 0
    crowd = bool(scenario.bystanders)
    for i, ln in enumerate(lines):
        pose, gt = ln.get("robot_pose_gt"), ln.get("target_gt")
        if ln["mode"] == "avoiding" and pose is not None:
            bodies = {**(ln.get("others_gt") or {}), **({"target": gt} if gt is not None else {})}
            if corridor_free(pose, length, robot.radius_m, scenario, bodies, radii):
                avoid_free += 1
                free_ticks.add(i)
                avoid_free_stop += ln["avoid"].startswith("avoiding:")
        if pose is not None and gt is not None and abs(math.dist(pose[:2], gt) - rc.follow.standoff_m) \
                <= STANDOFF_BAND_M:
            standoff += 1
        unseen += bool(ln.get("target_visible")) and ln.get("target_status") not in TRACKED
        est = ln.get("target_est")
        if crowd and est is not None and gt is not None:
            with_est += 1
            d = math.dist(est, gt)
            on_target += all(d < math.dist(est, p) for p in (ln.get("others_gt") or {}).values())
    n = len(lines)
    starts = sum(1 for i, ln in enumerate(lines) if ln["mode"] == "avoiding"
                 and (i == 0 or lines[i - 1]["mode"] != "avoiding") and i in free_ticks)
    begun, walked = contacts(lines)
    delays = report.get("reacquisition_delays_s") or []
    hit = sorted({c for ln in lines for c in (ln.get("collisions") or [])})
    return {
        "ticks": n,
        "coverage": round(float(report["estimate_coverage"]), 4),
        "rmse_m": None if report.get("rmse_m") is None else round(float(report["rmse_m"]), 4),
        "collisions": int(report.get("collisions", 0)), "collided_with": hit,
        "robot_collisions": begun - walked, "walked_into": walked,
        "time_lost_s": round(sum(ln["mode"] in LOST_MODES for ln in lines) * dt, 3),
        "reacquisitions": len(delays), "reacq_max_s": round(max(delays), 3) if delays else None,
        "avoiding_s": round(sum(ln["mode"] == "avoiding" for ln in lines) * dt, 3),
        "avoid_free_s": round(avoid_free * dt, 3), "avoid_free_stop_s": round(avoid_free_stop * dt, 3),
        "avoid_free_starts": starts,
        "standoff_share": round(standoff / n, 4) if n else None,
        "unseen_in_view_s": round(unseen * dt, 3),
        "on_true_target": round(on_target / with_est, 4) if with_est else None, "on_true_target_n": with_est,
        "modes_s": {k: round(v, 3) for k, v in report.get("modes_s", {}).items()},
    }


# ------------------------------------------------------------------------------------------------- goals


def row_goals(row: dict[str, Any]) -> dict[str, bool | None]:
    """The per-scenario goals: True, False, or None where one does not apply."""
    if "error" in row:
        return {"coverage": False, "collisions": False, "avoid_free": False, "on_target": False}
    ot = row.get("on_true_target")
    hits = row["collisions"] if COLLISION_GOAL_COUNTS_WALKED_INTO else row["robot_collisions"]
    return {"coverage": row["coverage"] >= COVERAGE_GOAL, "collisions": hits == 0,
            "avoid_free": row["avoid_free_s"] == 0,
            "on_target": None if row["family"] != "crowd" or ot is None else ot >= ON_TARGET_GOAL}


def _dist(values: list[float]) -> dict[str, float] | None:
    if not values:
        return None
    a = np.asarray(values, float)
    return {"median": round(float(np.median(a)), 4), "p10": round(float(np.percentile(a, 10)), 4),
            "p90": round(float(np.percentile(a, 90)), 4)}


def summarise_family(rows: list[dict[str, Any]], family: str) -> dict[str, Any]:
    """A family's distributions, and its goals met or not (``pass``)."""
    ok = [r for r in rows if "error" not in r]
    out: dict[str, Any] = {"n": len(rows), "errors": len(rows) - len(ok)}
    out["dist"] = {m: _dist([r[m] for r in ok if r.get(m) is not None]) for m in METRICS}
    rmse = out["dist"]["rmse_m"]
    pooled_n = sum(r.get("on_true_target_n", 0) for r in ok)
    pooled = sum(r["on_true_target"] * r["on_true_target_n"] for r in ok if r.get("on_true_target") is not None)
    goals: dict[str, Any] = {
        "coverage_share": sum(r["coverage"] >= COVERAGE_GOAL for r in ok) / len(rows) if rows else None,
        "rmse_median_m": None if rmse is None else rmse["median"],
        "with_collisions": len(rows) - sum(bool(row_goals(r)["collisions"]) for r in rows),
        "with_robot_collisions": sum(r.get("robot_collisions", 1) > 0 for r in rows),
        "with_avoid_free": len(rows) - sum(bool(row_goals(r)["avoid_free"]) for r in rows),
        "on_true_target_pooled": round(pooled / pooled_n, 4) if pooled_n else None,
    }
    passed = {
        "coverage": goals["coverage_share"] is not None and goals["coverage_share"] >= COVERAGE_SHARE_GOAL,
        "rmse": goals["rmse_median_m"] is not None and goals["rmse_median_m"] <= RMSE_MEDIAN_GOAL_M,
        "collisions": goals["with_collisions"] == 0, "avoid_free": goals["with_avoid_free"] == 0,
        "on_target": (None if family != "crowd" else
                      goals["on_true_target_pooled"] is not None and goals["on_true_target_pooled"] >= ON_TARGET_GOAL),
    }
    out.update({"goals": goals, "passed": passed, "pass": all(v is not False for v in passed.values())})
    return out


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The whole evaluation: rows (with their goals), families in FAMILIES order (then others), and the goals."""
    for r in rows:
        r["goals"] = row_goals(r)
        r["pass"] = all(v is not False for v in r["goals"].values())
    names = [f for f in FAMILIES if any(r["family"] == f for r in rows)]
    names += sorted({r["family"] for r in rows} - set(names))
    return {
        "goals": {"coverage": COVERAGE_GOAL, "coverage_share": COVERAGE_SHARE_GOAL,
                  "rmse_median_m": RMSE_MEDIAN_GOAL_M, "collisions": 0, "avoid_free_s": 0,
                  "collisions_count_walked_into": COLLISION_GOAL_COUNTS_WALKED_INTO,
                  "crowd_on_true_target": ON_TARGET_GOAL, "free_margin_m": FREE_MARGIN_M,
                  "standoff_band_m": STANDOFF_BAND_M},
        "scenarios": rows,
        "families": {f: summarise_family([r for r in rows if r["family"] == f], f) for f in names},
    }


# --------------------------------------------------------------------------------------------------- runs


def scenario_files(inputs: Sequence[str]) -> list[Path]:
    """Files as given; a folder gives its *.toml in name order; a shipped name its file."""
    out: list[Path] = []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            found = sorted(p.glob("*.toml"))
            if not found:
                raise ScenarioError([f"no *.toml scenario files in {p}"], str(p))
            out += found
        else:
            out.append(resolve_scenario_path(item))
    return out


def evaluate(files: Sequence[Path], jobs: int = 1, max_ticks: int | None = None, config: Path | None = None,
             progress: bool = True) -> list[dict[str, Any]]:
    """One row per file, in order; ``jobs`` > 1 runs them in that many worker processes."""
    from tqdm import tqdm

    args = [(str(f), max_ticks, None if config is None else str(config)) for f in files]
    rows: list[dict[str, Any] | None] = [None] * len(args)
    bar = tqdm(total=len(args), desc="evaluate", unit="scenario", disable=not progress)
    try:
        if jobs <= 1:
            for i, a in enumerate(args):
                rows[i] = evaluate_file(*a)
                bar.update(1)
        else:
            import multiprocessing
            from concurrent.futures import ProcessPoolExecutor, as_completed

            # spawned workers: each starts from a clean interpreter, so no run inherits another's state
            with ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
                futures = {pool.submit(evaluate_file, *a): i for i, a in enumerate(args)}
                for fut in as_completed(futures):
                    rows[futures[fut]] = fut.result()
                    bar.update(1)
    finally:
        bar.close()
    return [r for r in rows if r is not None]


# ---------------------------------------------------------------------------------------------- printing


def _f(v: Any, spec: str = ".2f") -> str:
    return "-" if v is None else format(v, spec)


def _yes(v: bool | None) -> str:
    return "-" if v is None else ("yes" if v else "NO")


def print_table(result: dict[str, Any]) -> None:
    head = (f"{'scenario':24s} {'cover':>5s} {'rmse':>6s} {'coll':>4s} {'walk':>4s} {'lost_s':>6s} {'reacq':>5s} "
            f"{'avfree':>6s} {'stop':>5s} {'start':>5s} {'band':>5s} {'unseen':>6s} {'ontgt':>5s} pass")
    print(head)
    for r in result["scenarios"]:
        if "error" in r:
            print(f"{r['scenario']:24s} ERROR {r['error']}")
            continue
        print(f"{r['scenario']:24s} {r['coverage']:5.2f} {_f(r['rmse_m'], '6.3f'):>6s} {r['collisions']:4d} "
              f"{r['walked_into']:4d} {r['time_lost_s']:6.1f} {_f(r['reacq_max_s'], '5.1f'):>5s} "
              f"{r['avoid_free_s']:6.1f} {r['avoid_free_stop_s']:5.1f} {r['avoid_free_starts']:5d} "
              f"{r['standoff_share']:5.2f} {r['unseen_in_view_s']:6.1f} "
              f"{_f(r['on_true_target'], '5.2f'):>5s} {'yes' if r['pass'] else 'NO'}")
    labels = {"coverage": "coverage", "rmse_m": "RMSE m", "time_lost_s": "lost s", "reacq_max_s": "reacq max s",
              "avoid_free_s": "avoid free s", "standoff_share": "in band", "unseen_in_view_s": "unseen s",
              "on_true_target": "on target"}
    for fam, s in result["families"].items():
        g, p = s["goals"], s["passed"]
        errors = f", {s['errors']} errors" if s["errors"] else ""
        print(f"\n{fam}: {s['n']} scenarios{errors} -- {'meets the goals' if s['pass'] else 'misses goals'}")
        dists = []
        for m, label in labels.items():
            d = s["dist"].get(m)
            if d is not None:
                dists.append(f"{label} {d['median']:.3g} [{d['p10']:.3g}, {d['p90']:.3g}]")
        print("  median [p10, p90]: " + "; ".join(dists))
        cs = "-" if g["coverage_share"] is None else f"{100 * g['coverage_share']:.0f}%"
        print(f"  coverage >= {COVERAGE_GOAL} on {cs} of scenarios (goal {100 * COVERAGE_SHARE_GOAL:.0f}%): "
              f"{_yes(p['coverage'])}; median RMSE {_f(g['rmse_median_m'], '.3f')} m (goal "
              f"{RMSE_MEDIAN_GOAL_M}): {_yes(p['rmse'])}; with collisions {g['with_collisions']} "
              f"({g['with_robot_collisions']} not only walked into): "
              f"{_yes(p['collisions'])}; avoiding with a free corridor {g['with_avoid_free']}: {_yes(p['avoid_free'])}"
              + ("" if p["on_target"] is None else
                 f"; on the true target {_f(g['on_true_target_pooled'], '.3f')} (goal {ON_TARGET_GOAL}): "
                 f"{_yes(p['on_target'])}"))


def plot(result: dict[str, Any], out: Path) -> None:
    """Box plots of each metric per family, with every scenario as a dot, and the goals as dashed lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [("coverage", "estimate coverage", COVERAGE_GOAL), ("rmse_m", "RMSE (m)", RMSE_MEDIAN_GOAL_M),
              ("time_lost_s", "time lost (s)", None), ("reacq_max_s", "longest reacquisition (s)", None),
              ("avoid_free_s", "avoiding, corridor free (s)", 0.0), ("standoff_share", "share in standoff band", None),
              ("unseen_in_view_s", "in view, not tracked (s)", None), ("on_true_target", "on the true target", 0.95)]
    fams = list(result["families"])
    fig, axes = plt.subplots(2, 4, figsize=(16, 7.5))
    for ax, (key, title, goal) in zip(axes.flat, panels, strict=True):
        data = [[r[key] for r in result["scenarios"] if r["family"] == f and r.get(key) is not None] for f in fams]
        pos = [i + 1 for i, d in enumerate(data) if d]
        if pos:
            ax.boxplot([d for d in data if d], positions=pos, widths=0.5, showfliers=False)
        for i, d in enumerate(data):  # strip: evenly spread, so the picture is the same on every run
            if d:
                ax.scatter(i + 1 + np.linspace(-0.18, 0.18, len(d)), d, s=9, alpha=0.6, color="tab:blue")
        if goal is not None:
            ax.axhline(goal, color="tab:red", linestyle="--", linewidth=1)
        ax.set_xticks(range(1, len(fams) + 1), fams, rotation=30)
        ax.set_title(title, fontsize=10)
    fig.suptitle("target-tracker evaluate: per family (dashed: the goal)")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    if args.max_ticks is not None and args.max_ticks < 1:
        print("evaluate: --max-ticks must be at least 1", file=sys.stderr)
        return 2
    if args.plot is not None and args.plot.suffix.lower() != ".png":
        print(f"evaluate: --plot {args.plot}: the picture must end in .png", file=sys.stderr)
        return 2
    files = scenario_files(args.inputs)
    for f in files:  # refuse a bad file before anything runs
        load_scenario(f)
    rows = evaluate(files, jobs=args.jobs, max_ticks=args.max_ticks, config=args.config, progress=not args.quiet)
    result = summarise(rows)
    if args.plot is not None:
        plot(result, args.plot)
    if args.json:
        print(strict_json.dumps(result))
    else:
        print_table(result)
        if args.plot is not None:
            print(f"\nwrote {args.plot}")
    return 0
