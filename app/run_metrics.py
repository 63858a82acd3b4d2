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
    """The report: coverage, modes, loop timing and counters; with truth also the Luo eq. 7 RMSE, NEES,
    reacquisition delays and collisions."""
    dt = (lines[1]["t"] - lines[0]["t"]) if len(lines) > 1 else 0.0
    with_est = [ln for ln in lines
                if ln["target_est"] is not None and (not has_truth or ln.get("target_gt") is not None)]
    out: dict[str, Any] = {"ticks": len(lines)}
    if has_truth:
        out.update(_truth_summary(lines, with_est, dt))
    out.update({
        "estimate_coverage": len(with_est) / len(lines) if lines else 0.0,
        "reacquisitions": counters.get("reacquisitions", 0),
        "time_lost_s": sum(ln["mode"] == "lost" for ln in lines) * dt,
        "modes_s": {m: sum(ln["mode"] == m for ln in lines) * dt for m in sorted({ln["mode"] for ln in lines})},
        "loop_hz": 1000.0 / float(np.median(loop_ms)) if loop_ms else None,
        "loop_ms_median": float(np.median(loop_ms)) if loop_ms else None,
        "loop_ms_p95": float(np.percentile(loop_ms, 95)) if loop_ms else None,
        "stage_ms_mean": _stage_means(lines),
        "overruns": overruns, "wall_s": wall_s, "counters": counters,
    })
    if has_truth:
        out["nees"] = _nees(lines, "target_est", "target_cov")
    out.update(_fleet_summary(lines, has_truth))
    return out


def _truth_summary(lines: list[dict[str, Any]], with_est: list[dict[str, Any]], dt: float) -> dict[str, Any]:
    err = [math.dist(ln["target_est"], ln["target_gt"]) for ln in with_est]
    on_target = [ln for ln in with_est if _on_target(ln)]
    events = sum(1 for a, b in zip([False] + lines[:-1], lines, strict=False)
                 if b.get("collision") and not (a and a.get("collision")))
    return {
        "rmse_m": float(np.sqrt(np.mean(np.square(err)))) if err else None,
        "max_error_m": float(max(err)) if err else None,
        "on_target_share": len(on_target) / len(with_est) if with_est else None,
        "reacquisition_delays_s": _reacquisition_delays(lines),
        "time_without_target_s": sum(ln["target_box"] is None for ln in lines if ln.get("target_visible")) * dt,
        "collisions": events, "collision_ticks": sum(bool(ln.get("collision")) for ln in lines),
    }


def _nees(lines: list[dict[str, Any]], est_key: str, cov_key: str) -> dict[str, Any] | None:
    """Mean NEES of an estimate against the simulator's truth, with its 95 % band: is the covariance honest?"""
    rows = [ln for ln in lines if ln.get(est_key) is not None and ln.get(cov_key) is not None
            and ln.get("target_gt") is not None]
    if not rows:
        return None
    err = np.array([np.subtract(ln[est_key], ln["target_gt"]) for ln in rows])
    covs = np.array([ln[cov_key] for ln in rows], float)
    lo, hi = nees_bounds(len(rows))
    value = mean_nees(err, covs)
    # consecutive ticks are correlated, so the band (for independent samples) is optimistic: shown as a guide
    return {"mean": value, "n": len(rows), "band95": [lo, hi], "honest": bool(lo <= value <= hi)}


def _fleet_summary(lines: list[dict[str, Any]], has_truth: bool) -> dict[str, Any]:
    if not any("fleet_est" in ln for ln in lines):
        return {}
    with_est = [ln for ln in lines if ln.get("fleet_est") is not None
                and (not has_truth or ln.get("target_gt") is not None)]
    err = [math.dist(ln["fleet_est"], ln["target_gt"]) for ln in with_est] if has_truth else []
    # the agreed state while the robot heard its peers (after a peer stops, a robot is on its own)
    last = next((ln for ln in reversed(lines) if ln.get("fleet_est") is not None and ln.get("fleet_peers")), None)
    fleet: dict[str, Any] = {}
    if has_truth:
        fleet["rmse_m"] = float(np.sqrt(np.mean(np.square(err)))) if err else None
    fleet["coverage"] = len(with_est) / len(lines) if lines else 0.0
    if has_truth:
        fleet["nees"] = _nees(lines, "fleet_est", "fleet_cov")
    fleet.update({
        "following_fleet_s": sum(ln["mode"] == "following_fleet" for ln in lines) * (
            (lines[1]["t"] - lines[0]["t"]) if len(lines) > 1 else 0.0),
        "final_estimate": None if last is None else last["fleet_est"],
        "final_assignment": None if last is None else last["fleet_assignment"],
    })
    return {"fleet": fleet}


def _on_target(line: dict[str, Any]) -> bool:
    est, gt = line["target_est"], line["target_gt"]
    d_target = math.dist(est, gt)
    others = [math.dist(est, p) for p in line.get("others_gt", {}).values()]
    return d_target < 0.6 and all(d_target < o for o in others)


def _reacquisition_delays(lines: list[dict[str, Any]]) -> list[float]:
    """For each stretch without the target: time from its return into view to the tree having it again."""
    delays, waiting_since, gone = [], None, False
    for ln in lines:
        has = ln["target_box"] is not None
        if not has and not ln.get("target_visible", False):
            gone, waiting_since = True, None
        elif gone and not has and ln.get("target_visible", False) and waiting_since is None:
            waiting_since = ln["t"]
        if gone and has:
            if waiting_since is not None:
                delays.append(round(ln["t"] - waiting_since, 3))
            elif ln.get("target_visible", False):
                delays.append(0.0)
            gone, waiting_since = False, None
    return delays


def _stage_means(lines: list[dict[str, Any]]) -> dict[str, float]:
    keys = sorted({k for ln in lines for k in ln.get("stage_ms", {})})
    return {k: float(np.mean([ln["stage_ms"].get(k, 0.0) for ln in lines])) for k in keys}


