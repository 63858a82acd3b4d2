"""Run metrics: the report over a run's trace lines. The ground-truth figures (the Luo paper's RMSE, eq. 7,
NEES, on-target share, reacquisition delays, collisions) are computed only when the source provided truth;
loop timing and counters always.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from perception.frames import FrameBundle
from perception.fusion import mean_nees, nees_bounds


def truth_fields(line: dict[str, Any], bundle: FrameBundle, camera: str) -> None:
    """Add the bundle's ground truth to a trace line (nothing when the source has none)."""
    truth = bundle.truth
    if truth is None:
        return
    tgt = truth.actors.get("target")
    line["target_gt"] = None if tgt is None else [tgt.x, tgt.y]
    line["robot_pose_gt"] = list(truth.robot_pose)
    line["collision"] = truth.collision
    line["collisions"] = list(truth.collisions)
    boxes = {b.actor: b for b in truth.boxes.get(camera, [])}
    tb = boxes.get("target")
    line["target_visible"] = bool(tb is not None and tb.box is not None and tb.visible_fraction >= 0.3)
    line["target_box_gt"] = None if tb is None or tb.box is None else list(tb.box)
    line["others_gt"] = {k: [v.x, v.y] for k, v in truth.actors.items() if k != "target"}


def summarise(lines: list[dict[str, Any]], loop_ms: list[float], wall_s: float, overruns: int,
              counters: dict[str, Any], has_truth: bool = True) -> dict[str, Any]:
    """The report over a list of trace lines (see :class:`RunSummary`, which the mission loop streams into)."""
    acc = RunSummary(has_truth)
    for ln in lines:
        acc.add(ln)
    return acc.report(loop_ms, wall_s, overruns, counters)


class RunSummary:
    """The report, kept up line by line: a run of any length holds a few numbers per mode and stage, not its
    lines (an 8-hour run at 15 Hz would otherwise keep 2.6 GB of trace in memory for its final summary).

    The report: coverage, modes, loop timing and counters; with truth also the Luo eq. 7 RMSE, NEES,
    reacquisition delays and collisions."""

    def __init__(self, has_truth: bool = True) -> None:
        self.has_truth = has_truth
        self.n = 0
        self.t0: float | None = None
        self.dt: float | None = None
        self.with_est = self.on_target = self.unseen = 0
        self.sq_err, self.max_err = 0.0, -math.inf
        self.collision_events = self.collision_ticks = 0
        self.prev_collision = False
        self.modes: dict[str, int] = {}
        self.stage_sums: dict[str, float] = {}
        self.nees = _NeesSum()
        self.reacq = _Reacquisitions()
        self.fleet_seen = False
        self.fleet_with_est = self.following_fleet = 0
        self.fleet_sq_err = 0.0
        self.fleet_nees = _NeesSum()
        self.fleet_last: dict[str, Any] | None = None

    def add(self, ln: dict[str, Any]) -> None:
        if self.n == 0:
            self.t0 = ln["t"]
        elif self.n == 1:
            self.dt = ln["t"] - self.t0
        self.n += 1
        truth = self.has_truth
        mode = ln["mode"]
        self.modes[mode] = self.modes.get(mode, 0) + 1
        for k, v in (ln.get("stage_ms") or {}).items():
            self.stage_sums[k] = self.stage_sums.get(k, 0.0) + float(v)
        est = ln["target_est"]
        if est is not None and (not truth or ln.get("target_gt") is not None):
            self.with_est += 1
            if truth:
                err = math.dist(est, ln["target_gt"])
                self.sq_err += err * err
                self.max_err = max(self.max_err, err)
                self.on_target += _on_target(ln)
        if truth:
            if ln.get("target_visible") and ln["target_box"] is None:
                self.unseen += 1
            hit = bool(ln.get("collision"))
            self.collision_events += hit and not self.prev_collision
            self.collision_ticks += hit
            self.prev_collision = hit
            self.reacq.add(ln)
            self.nees.add(ln, "target_est", "target_cov")
        if "fleet_est" in ln:
            self.fleet_seen = True
        fe = ln.get("fleet_est")
        if fe is not None and (not truth or ln.get("target_gt") is not None):
            self.fleet_with_est += 1
            if truth:
                self.fleet_sq_err += math.dist(fe, ln["target_gt"]) ** 2
        if truth:
            self.fleet_nees.add(ln, "fleet_est", "fleet_cov")
        self.following_fleet += mode == "following_fleet"
        if fe is not None and ln.get("fleet_peers"):
            self.fleet_last = {"final_estimate": fe, "final_assignment": ln.get("fleet_assignment")}

    def report(self, loop_ms, wall_s: float, overruns: int, counters: dict[str, Any]) -> dict[str, Any]:
        n, dt = self.n, self.dt or 0.0
        loop = np.asarray(loop_ms, dtype=float)
        out: dict[str, Any] = {"ticks": n}
        if self.has_truth:
            out.update({
                "rmse_m": math.sqrt(self.sq_err / self.with_est) if self.with_est else None,
                "max_error_m": float(self.max_err) if self.with_est else None,
                "on_target_share": self.on_target / self.with_est if self.with_est else None,
                "reacquisition_delays_s": list(self.reacq.delays),
                "time_without_target_s": self.unseen * dt,
                "collisions": self.collision_events, "collision_ticks": self.collision_ticks,
            })
        out.update({
            "estimate_coverage": self.with_est / n if n else 0.0,
            "reacquisitions": counters.get("reacquisitions", 0),
            "time_lost_s": self.modes.get("lost", 0) * dt,
            "modes_s": {m: self.modes[m] * dt for m in sorted(self.modes)},
            "loop_hz": 1000.0 / float(np.median(loop)) if loop.size else None,
            "loop_ms_median": float(np.median(loop)) if loop.size else None,
            "loop_ms_p95": float(np.percentile(loop, 95)) if loop.size else None,
            "stage_ms_mean": {k: self.stage_sums[k] / n for k in sorted(self.stage_sums)},
            "overruns": overruns, "wall_s": wall_s, "counters": counters,
        })
        if self.has_truth:
            out["nees"] = self.nees.report()
        if self.fleet_seen:
            fleet: dict[str, Any] = {}
            if self.has_truth:
                fleet["rmse_m"] = math.sqrt(self.fleet_sq_err / self.fleet_with_est) if self.fleet_with_est \
                    else None
            fleet["coverage"] = self.fleet_with_est / n if n else 0.0
            if self.has_truth:
                fleet["nees"] = self.fleet_nees.report()
            last = self.fleet_last or {"final_estimate": None, "final_assignment": None}
            fleet.update({"following_fleet_s": self.following_fleet * dt, **last})
            out["fleet"] = fleet
        return out


class _NeesSum:
    """Mean NEES of an estimate against the simulator's truth, with its 95 % band: is the covariance honest?"""

    def __init__(self) -> None:
        self.total, self.n = 0.0, 0

    def add(self, ln: dict[str, Any], est_key: str, cov_key: str) -> None:
        est, cov, gt = ln.get(est_key), ln.get(cov_key), ln.get("target_gt")
        if est is None or cov is None or gt is None:
            return
        self.total += mean_nees(np.subtract(est, gt)[None, :], np.asarray(cov, float)[None, :, :])
        self.n += 1

    def report(self) -> dict[str, Any] | None:
        if not self.n:
            return None
        lo, hi = nees_bounds(self.n)
        value = self.total / self.n
        # consecutive ticks are correlated, so the band (for independent samples) is optimistic: shown as a guide
        return {"mean": value, "n": self.n, "band95": [lo, hi], "honest": bool(lo <= value <= hi)}


def _on_target(line: dict[str, Any]) -> bool:
    est, gt = line["target_est"], line["target_gt"]
    d_target = math.dist(est, gt)
    others = [math.dist(est, p) for p in line.get("others_gt", {}).values()]
    return d_target < 0.6 and all(d_target < o for o in others)


class _Reacquisitions:
    """For each stretch without the target: time from its return into view to the tree having it again."""

    def __init__(self) -> None:
        self.delays: list[float] = []
        self.waiting_since: float | None = None
        self.gone = False

    def add(self, ln: dict[str, Any]) -> None:
        has = ln["target_box"] is not None
        if not has and not ln.get("target_visible", False):
            self.gone, self.waiting_since = True, None
        elif self.gone and not has and ln.get("target_visible", False) and self.waiting_since is None:
            self.waiting_since = ln["t"]
        if self.gone and has:
            if self.waiting_since is not None:
                self.delays.append(round(ln["t"] - self.waiting_since, 3))
            elif ln.get("target_visible", False):
                self.delays.append(0.0)
            self.gone, self.waiting_since = False, None
