"""Reproduction of the TMF paper's Tables IV, V and VII in simulation (Benli, Spidalieri, Motai).

    target-tracker experiment tmf [--json] [--max-ticks N]

Scenario ``tmf_two_robots``: robot ``stereo_ir`` carries a thermal stereo pair (``ir_left``,
``ir_right``), robot ``omni_ir`` an omnidirectional thermal camera (``omni``). A person stands at
1701, 1300 and 762 mm from the stereo cameras, then walks behind a partition.

Per tick, with the committed thermal YOLO model (``yolo_onnx``, ``models/thermal_detector.onnx``)
on ``ir_left``, ``ir_right`` and the ring image:

1. **stereo IR**: :func:`perception.stereo_thermal.locate_person` on the ``ir_left`` detection box;
2. **O-D + perspective fusion**: the O-D ray through the person's centre in the ring-image box and the
   ``ir_left`` ray through the person's centre in its box (the centre of the warm, Otsu pixels in the
   detection box, see :func:`person_centre`: the ring box's own centre is up to ~4 degrees off the person's
   azimuth, 100 mm at 1.5 m; ``CENTRE_METHOD = "box"`` restores the plain box centres),
   both by :func:`perception.triangulation.pixel_ray`, intersected by
   :func:`perception.triangulation.triangulate`. The paper's distance is planar, and the
   two box centres are not the same body point (the left box is cut by the image top at close range,
   the ring box centre is some height on the body), so both rays are first projected onto the ground
   plane (direction z set to 0, origin at z = 0): their 2-D intersection is the estimate;
3. **average** of the two positions;
4. **MAP**: :class:`perception.fusion.MapFuser` (``mode="map"``, average prior) over the two (with
   ``--od-right``, when ``ir_right`` also detects the person, a third source: the O-D ray with the
   ``ir_right`` ray; off by default, its error is correlated with the O-D fusion's). Each
   source's variance is learnt online by the fuser's ``SensorAccuracy`` from its residual against the
   fused result (never from ground truth); its own covariance is a first-order propagation of an
   assumed pixel noise (disparity for stereo, box-centre noise for the rays), see ``_stereo_cov`` and
   ``_ray_cov``.

Occlusion (Table V): the reliability weights of :class:`perception.reliability.ReliabilityWeights`
(TMF eq. 6) from per-tick feature counts: ``n_stereo = StereoResult.n_inliers`` (0 when stereo gives
nothing) and ``n_od`` = the minimum-eigenvalue features (``cv2.goodFeaturesToTrack``, the same
settings and warm-pixel mask as the stereo module) in the ring-image detection box (0 without one).
The window slides over every tick (15 ticks = 1.5 s), so during the occlusion it holds the occlusion's
own counts.

Geometry: the robots are static, calibrated rigs in the paper, so the simulator's ground-truth
robot poses (``bundle.truth.robot_pose``) place the cameras. The distance is measured on the ground
plane from the ``ir_left`` optical centre (the stereo reference camera; the scenario's 1701 / 1300 / 762
mm are measured from it), truth from ``bundle.truth.actors['target']``.

Phases: a static range is a tick where the person stands still (true speed < 0.05 m/s) within +-50 mm
of 762 (close), 1300 (medium) or 1701 mm (long). The occlusion phase is every later tick (after the
last static pause) where the ``ir_left`` truth box shows less than 90 % of the person, or stereo fails,
while the O-D camera still sees the person (ring truth visible fraction >= 0.3) and at least one of
stereo / O-D fusion gives an estimate.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from typing import Any

import cv2
import numpy as np

from perception.detectors.registry import create_detector
from perception.fusion import MapFuser, SensorAccuracy, SensorEstimate
from perception.reliability import ReliabilityWeights
from perception.stereo_thermal import StereoConfig, locate_person
from perception.triangulation import Ray, pixel_ray, triangulate

SCENARIO = "tmf_two_robots"
MODEL_PATH = "models/thermal_detector.onnx"
RANGES = {"close": 762.0, "medium": 1300.0, "long": 1701.0}
RANGE_TOL_MM = 50.0
STATIC_SPEED_MPS = 0.05
OCCLUSION_VISIBLE = 0.9
OD_SEES_VISIBLE = 0.3
MIN_SCORE = 0.5  # detections below this are ignored (the ring image shows the other robot at ~0.3)
STEREO_DISPARITY_SIGMA_PX = 0.5
RAY_SIGMA_PX = 2.0  # box-centre noise for the ray estimates
RELIABILITY_WINDOW = 15
CENTRE_METHOD = "warm"  # "warm": heat-signature centre in the detection box; "box": the box centre
# MAP may also fuse the O-D ray x ir_right ray when ir_right detects the person. Off by default: it shares the O-D
# ray with the O-D fusion, so its error is correlated with it, while MapFuser assumes independent sensors (with it
# the O-D side is double-counted: close 17.5 mm, long 9.2 mm MAP instead of 13.6 / 5.0 mm on the full run).
USE_OD_RIGHT = False
MAP_BLEND = 0.5  # MapFuser blend (its default): learnt variance share, the rest each estimate's own covariance

# Paper numbers, copied from the text of 000_47c1b75c9cf496a4.txt.
PAPER: dict[str, Any] = {
    "table_iv": {  # O-D IR and Stereo IR multisensor fusion; average error (mm)
        "long": {"distance_mm": 1701, "stereo_mm": 75.89, "od_fusion_mm": 59.70, "estimation_error_pct": 3.98},
        "medium": {"distance_mm": 1300, "stereo_mm": 84.19, "od_fusion_mm": 78.30, "estimation_error_pct": 6.24},
        "close": {"distance_mm": 762, "stereo_mm": 79.00, "od_fusion_mm": 96.25, "estimation_error_pct": 11.49},
        "average": {"distance_mm": None, "stereo_mm": 79.69, "od_fusion_mm": 78.08, "estimation_error_pct": 7.23},
        "note": "the 'Avg. Error' row prints 0.00 in the distance column (garbled; Table VI gives 1254 mm)",
    },
    "table_v": {  # retrieval of occluded trajectory
        "stereo": {"error_mm": 61.42, "avg_features": 10, "retrieved_pct": 2.04},
        "od_fusion": {"error_mm": 42.42, "avg_features": 15, "retrieved_pct": 1.41},
        "weighted": {"error_mm": 42.35, "avg_features": 25, "retrieved_pct": 1.41},
        "note": "the text calls 42.35 mm the O-D IR error and the table gives it to the weighted position "
        "(O-D 42.42 mm): one of the two is garbled; the table's values are used",
    },
    "table_vii": {  # localization by TMF with MAP estimation (mm; last column %)
        "stereo": {"close_mm": 79.0071, "long_mm": 75.8986, "prediction_error_mm": 80.0783, "long_pct": 4.46},
        "od_fusion": {"close_mm": 96.2575, "long_mm": 59.7014, "prediction_error_mm": 83.5565, "long_pct": 3.51},
        "average": {"close_mm": 79.7874, "long_mm": 51.7935, "prediction_error_mm": 73.8225, "long_pct": 3.04},
        "map": {"close_mm": 80.3720, "long_mm": 48.3027, "prediction_error_mm": 67.5892, "long_pct": 2.83},
        "note": "Table VII has no medium-range column; its 'Prediction Error' column (overall) does not match "
        "Table IV's averages (stereo 80.08 vs 79.69 mm)",
    },
}


# -- geometry helpers --------------------------------------------------------------------------------------------
def _world_of_body(pose, p_body) -> np.ndarray:
    x, y, th = (float(v) for v in pose)
    c, s = math.cos(th), math.sin(th)
    return np.array([x + c * p_body[0] - s * p_body[1], y + s * p_body[0] + c * p_body[1]])


def _flat(ray: Ray) -> Ray | None:
    d = np.array([ray.direction[0], ray.direction[1], 0.0])
    if np.linalg.norm(d) < 1e-9:
        return None
    return Ray(np.array([ray.origin[0], ray.origin[1], 0.0]), d)


def _centre(box) -> tuple[float, float]:
    x, y, w, h = box
    return x + w / 2.0, y + h / 2.0


def _warm_pixels(image, box) -> tuple[np.ndarray, np.ndarray] | None:
    """Pixel coordinates of the warm (Otsu) pixels inside ``box``; None when the box is empty."""
    h, w = image.shape[:2]
    x0, y0 = max(int(math.floor(box[0])), 0), max(int(math.floor(box[1])), 0)
    x1, y1 = min(int(math.ceil(box[0] + box[2])), w), min(int(math.ceil(box[1] + box[3])), h)
    if x1 - x0 < 3 or y1 - y0 < 3:
        return None
    _, hot = cv2.threshold(image[y0:y1, x0:x1], 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    ys, xs = np.nonzero(hot)
    if len(xs) == 0:
        return None
    return xs.astype(float) + x0, ys.astype(float) + y0


def person_centre(image, box, info) -> tuple[float, float]:
    """The person's centre inside a detection box: its heat signature's centre, the box centre as a fallback.

    Perspective image: the centroid of the warm pixels. Ring (omni) image: the person is a radial
    wedge, so the axis-aligned box's centre is off its azimuth (by up to ~4 degrees here); the warm
    pixels' median azimuth about the image centre, at their median radius, is used instead.
    """
    if CENTRE_METHOD == "box":
        return _centre(box)
    px = _warm_pixels(image, box)
    if px is None:
        return _centre(box)
    xs, ys = px
    if info.model != "omni":
        return float(xs.mean()), float(ys.mean())
    dx, dy = xs - info.cx, ys - info.cy
    ang = np.arctan2(dy, dx)
    ref = math.atan2(float(dy.mean()), float(dx.mean()))
    a = ref + float(np.median(np.angle(np.exp(1j * (ang - ref)))))
    rad = float(np.median(np.hypot(dx, dy)))
    return info.cx + rad * math.cos(a), info.cy + rad * math.sin(a)


def _intersect(u1, v1, info1, pose1, u2, v2, info2, pose2) -> np.ndarray | None:
    try:
        r1 = _flat(pixel_ray(u1, v1, info1, pose1))
        r2 = _flat(pixel_ray(u2, v2, info2, pose2))
    except ValueError:
        return None
    if r1 is None or r2 is None:
        return None
    tri = triangulate(r1, r2, max_gap_m=0.05)
    return None if not tri.valid else np.asarray(tri.point[:2], float)


def _ray_cov(u1, v1, info1, pose1, u2, v2, info2, pose2, xy) -> np.ndarray | None:
    """First-order covariance of the planar intersection for RAY_SIGMA_PX of noise on each u."""
    cols = []
    h = 1.0
    for k in range(2):
        du1, du2 = (h, 0.0) if k == 0 else (0.0, h)
        p = _intersect(u1 + du1, v1, info1, pose1, u2 + du2, v2, info2, pose2)
        if p is None:
            return None
        cols.append((p - xy) / h)
    j = np.stack(cols, axis=1)
    return j @ j.T * RAY_SIGMA_PX**2 + np.eye(2) * 1e-6


def _stereo_cov(res, info, pose) -> np.ndarray:
    z = float(res.depth_m)
    n = max(res.n_inliers, 1)
    s_depth = math.hypot(
        z * z / (info.fx * 0.2) * STEREO_DISPARITY_SIGMA_PX, (res.depth_spread_m or 0.0) / math.sqrt(n)
    )
    s_lat = z / info.fx * 2.0
    th = float(pose[2]) + float(info.yaw_rad)
    r = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    return r @ np.diag([s_depth**2 + 1e-6, s_lat**2 + 1e-6]) @ r.T


def _best(dets) -> Any:
    good = [d for d in dets if d.score >= MIN_SCORE and d.label in ("person", "human", "target")] or [
        d for d in dets if d.score >= MIN_SCORE
    ]
    return max(good, key=lambda d: d.score) if good else None


def _od_features(image, box, cfg: StereoConfig) -> int:
    h, w = image.shape[:2]
    x0, y0 = max(int(math.floor(box[0])), 0), max(int(math.floor(box[1])), 0)
    x1, y1 = min(int(math.ceil(box[0] + box[2])), w), min(int(math.ceil(box[1] + box[3])), h)
    if x1 - x0 < 3 or y1 - y0 < 3:
        return 0
    mask = np.zeros((h, w), np.uint8)
    _, hot = cv2.threshold(image[y0:y1, x0:x1], 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    k = 2 * cfg.warm_dilate_px + 1
    mask[y0:y1, x0:x1] = cv2.dilate(hot, np.ones((k, k), np.uint8))
    c = cv2.goodFeaturesToTrack(
        image,
        maxCorners=cfg.max_features,
        qualityLevel=cfg.quality_level,
        minDistance=cfg.min_distance_px,
        mask=mask,
        blockSize=cfg.feature_block,
        useHarrisDetector=False,
    )
    return 0 if c is None else int(len(c))


def _truth_vis(truth, cam: str) -> float:
    for b in truth.boxes.get(cam, []):
        if b.actor == "target":
            return float(b.visible_fraction) if b.box is not None else 0.0
    return 0.0


def _mean(xs) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(np.mean(xs)) if xs else None


# -- the experiment ----------------------------------------------------------------------------------------------
def run_experiment(max_ticks: int | None = None, progress: bool = True, od_right: bool | None = None) -> dict:
    use_od_right = USE_OD_RIGHT if od_right is None else bool(od_right)
    from sim_fixtures.scenario import load_scenario
    from sim_fixtures.simulator import Simulator

    scenario = load_scenario(SCENARIO)
    sim = Simulator(scenario)
    infos = sim.camera_infos()
    i_left, i_right = infos["stereo_ir"]["ir_left"], infos["stereo_ir"]["ir_right"]
    i_omni = infos["omni_ir"]["omni"]
    baseline = float(np.linalg.norm(np.subtract(i_left.mount_m, i_right.mount_m)))
    det = create_detector("yolo_onnx", model_path=MODEL_PATH, threads=1)
    cfg = StereoConfig()
    fuser = MapFuser(
        mode="map", prior="average", accuracy=SensorAccuracy(alpha=0.05, initial=0.01, floor=1e-6), blend=MAP_BLEND
    )
    rel = ReliabilityWeights(window=RELIABILITY_WINDOW)

    n_ticks = scenario.n_ticks if max_ticks is None else min(int(max_ticks), scenario.n_ticks)
    rows: list[dict] = []
    last_static_tick = -1
    t0 = time.perf_counter()
    bundles = sim.reset()
    for k in range(n_ticks):
        if k:
            bundles = sim.step()
        bs, bo = bundles["stereo_ir"], bundles["omni_ir"]
        pose_s, pose_o = bs.truth.robot_pose, bo.truth.robot_pose
        tgt = bs.truth.actors["target"]
        cam_xy = _world_of_body(pose_s, i_left.mount_m)
        true_xy = np.array([tgt.x, tgt.y])
        true_d = float(np.linalg.norm(true_xy - cam_xy))

        d_left = _best(det.detect(bs.images["ir_left"]))
        d_right = _best(det.detect(bs.images["ir_right"]))
        d_omni = _best(det.detect(bo.images["omni"]))

        est: dict[str, np.ndarray] = {}
        covs: dict[str, np.ndarray] = {}
        n_stereo = 0
        stereo_ok = False
        if d_left is not None:
            res = locate_person(bs.images["ir_left"], bs.images["ir_right"], d_left.box, i_left, baseline, cfg)
            n_stereo = int(res.n_inliers) if res.valid else 0
            if res.valid:
                stereo_ok = True
                est["stereo"] = _world_of_body(pose_s, res.point_body)
                covs["stereo"] = _stereo_cov(res, i_left, pose_s)
        n_od = 0
        if d_omni is not None:
            n_od = _od_features(bo.images["omni"], d_omni.box, cfg)
            uo, vo = person_centre(bo.images["omni"], d_omni.box, i_omni)
            for name, d, info, img in (
                ("od_fusion", d_left, i_left, "ir_left"),
                ("od_right", d_right, i_right, "ir_right"),
            ):
                if d is None or (name == "od_right" and not use_od_right):
                    continue
                up, vp = person_centre(bs.images[img], d.box, info)
                p = _intersect(uo, vo, i_omni, pose_o, up, vp, info, pose_s)
                if p is None:
                    continue
                c = _ray_cov(uo, vo, i_omni, pose_o, up, vp, info, pose_s, p)
                if c is not None:
                    est[name], covs[name] = p, c
        w_od, w_s = rel.update(n_od, n_stereo)

        row: dict[str, Any] = {
            "tick": k,
            "t": bs.t,
            "true_d_mm": true_d * 1e3,
            "speed": tgt.speed,
            "vis_left": _truth_vis(bs.truth, "ir_left"),
            "vis_omni": _truth_vis(bo.truth, "omni"),
            "stereo_ok": stereo_ok,
            "n_od": n_od,
            "n_stereo": n_stereo,
            "w_od": w_od,
        }
        if "stereo" in est and "od_fusion" in est:
            est["average"] = 0.5 * (est["stereo"] + est["od_fusion"])
        sources = [s for s in ("stereo", "od_fusion", "od_right") if s in est]
        if sources:
            fused = fuser.fuse([SensorEstimate(s, "thermal", est[s], covs[s], bs.t) for s in sources])
            if fused is not None:
                est["map"] = np.asarray(fused.xy, float)
                row["map_weights"] = fused.weights
        if "stereo" in est or "od_fusion" in est:
            est["weighted"] = rel.weighted(est.get("od_fusion"), est.get("stereo"))
        for name, p in est.items():
            row[f"{name}_err_mm"] = abs(float(np.linalg.norm(p - cam_xy)) - true_d) * 1e3
            row[f"{name}_pos_mm"] = float(np.linalg.norm(p - true_xy)) * 1e3

        rng = None
        if tgt.speed < STATIC_SPEED_MPS:
            for name, nominal in RANGES.items():
                if abs(row["true_d_mm"] - nominal) <= RANGE_TOL_MM:
                    rng = name
        row["range"] = rng
        if rng is not None:
            last_static_tick = k
        row["occlusion"] = bool(
            rng is None
            and last_static_tick >= 0
            and any(r["range"] == "close" for r in rows + [row])
            and (row["vis_left"] < OCCLUSION_VISIBLE or not stereo_ok)
            and row["vis_omni"] >= OD_SEES_VISIBLE
            and ("stereo" in est or "od_fusion" in est)
        )
        rows.append(row)
        if progress and (k % 20 == 0 or k == n_ticks - 1):
            print(
                f"\rtmf: tick {k + 1}/{n_ticks} ({time.perf_counter() - t0:.0f} s)", end="", file=sys.stderr, flush=True
            )
    if progress:
        print(file=sys.stderr)
    return _summarise(rows, n_ticks, time.perf_counter() - t0, use_od_right)


def _stat(rows, key) -> float | None:
    return _mean([r.get(key) for r in rows])


def _summarise(rows: list[dict], n_ticks: int, wall_s: float, use_od_right: bool) -> dict:
    ranges: dict[str, dict] = {}
    for name in ("close", "medium", "long"):
        sel = [r for r in rows if r["range"] == name]
        both = [r for r in sel if "stereo_err_mm" in r and "od_fusion_err_mm" in r]
        entry: dict[str, Any] = {"n": len(both), "n_ticks": len(sel)}
        for m in ("stereo", "od_fusion", "average", "map"):
            entry[f"{m}_mm"] = _stat(both, f"{m}_err_mm")
            entry[f"{m}_pos_mm"] = _stat(both, f"{m}_pos_mm")
        entry["n_stereo_only"] = sum(1 for r in sel if "stereo_err_mm" in r)
        entry["n_od_fusion_only"] = sum(1 for r in sel if "od_fusion_err_mm" in r)
        entry["map_uses_od_right"] = sum(1 for r in both if "od_right" in r.get("map_weights", {}))
        ranges[name] = entry
    occ = [r for r in rows if r["occlusion"]]
    occ_both = [r for r in occ if "stereo_err_mm" in r and "od_fusion_err_mm" in r]
    occlusion = {
        "n": len(occ),
        "stereo_mm": _stat(occ, "stereo_err_mm"),
        "od_fusion_mm": _stat(occ, "od_fusion_err_mm"),
        "weighted_mm": _stat(occ, "weighted_err_mm"),
        "n_stereo": sum(1 for r in occ if "stereo_err_mm" in r),
        "n_od_fusion": sum(1 for r in occ if "od_fusion_err_mm" in r),
        "n_weighted": sum(1 for r in occ if "weighted_err_mm" in r),
        "both": {
            "n": len(occ_both),
            "stereo_mm": _stat(occ_both, "stereo_err_mm"),
            "od_fusion_mm": _stat(occ_both, "od_fusion_err_mm"),
            "weighted_mm": _stat(occ_both, "weighted_err_mm"),
        },
        "stereo_pos_mm": _stat(occ, "stereo_pos_mm"),
        "od_fusion_pos_mm": _stat(occ, "od_fusion_pos_mm"),
        "weighted_pos_mm": _stat(occ, "weighted_pos_mm"),
        "avg_features_stereo": _stat(occ, "n_stereo"),
        "avg_features_od": _stat(occ, "n_od"),
        "mean_w_od": _stat(occ, "w_od"),
        "ticks": [r["tick"] for r in occ],
    }
    goals = {}
    for name, e in ranges.items():
        if e["n"]:
            goals[f"map_below_both_{name}"] = bool(e["map_mm"] < min(e["stereo_mm"], e["od_fusion_mm"]))
    if occlusion["n"]:
        singles = [v for v in (occlusion["stereo_mm"], occlusion["od_fusion_mm"]) if v is not None]
        if singles and occlusion["weighted_mm"] is not None:
            goals["weighted_at_or_below_better_single"] = bool(occlusion["weighted_mm"] <= min(singles) + 1e-9)
    return {
        "scenario": SCENARIO,
        "ticks": n_ticks,
        "wall_s": wall_s,
        "ranges": ranges,
        "occlusion": occlusion,
        "goals": goals,
        "paper": PAPER,
        "notes": [
            "robot poses: simulator ground truth (the paper's robots are static and calibrated)",
            "distance: ground-plane distance from the ir_left optical centre; error |est - true| in mm; *_pos_mm is "
            "the 2-D position error",
            "range means over ticks where both stereo and O-D fusion give an estimate (n); occlusion means over each "
            "method's own ticks (n_*), 'both' on the common ticks",
            "O-D fusion: rays projected to the ground plane before triangulate()",
            "MAP: MapFuser(map, average prior, blend 0.5), variances learnt online from residuals to the fused "
            "result (never ground truth)" + ("; third source O-D ray x ir_right ray" if use_od_right else ""),
            "ray centres: warm-pixel (heat signature) centre inside each detection box",
            "n_od: min-eigenvalue features (goodFeaturesToTrack, warm mask) in the ring-image detection box",
        ],
    }


# -- command line ------------------------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the tables")
    parser.add_argument("--max-ticks", type=int, metavar="N", help="stop after N ticks")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.add_argument(
        "--od-right",
        action="store_true",
        help="MAP also fuses the O-D ray with the ir_right ray (correlated with the O-D fusion)",
    )


def _f(v, nd=1) -> str:
    return "   n/a" if v is None else f"{v:6.{nd}f}"


def format_tables(out: dict) -> str:
    p4, p5, p7 = out["paper"]["table_iv"], out["paper"]["table_v"], out["paper"]["table_vii"]
    lines = [
        "TMF Tables IV / VII: mean |distance error| (mm), paper vs this simulation",
        f"{'range':8s} {'n':>4s} | {'stereo':>13s} | {'O-D fusion':>13s} | {'average':>13s} | {'MAP':>13s}",
        f"{'':8s} {'':>4s} | {'paper   sim':>13s} | {'paper   sim':>13s} | {'paper   sim':>13s} | {'paper   sim':>13s}",
    ]
    for name in ("close", "medium", "long"):
        e = out["ranges"][name]
        pav = p7["average"].get(f"{name}_mm")
        pmap = p7["map"].get(f"{name}_mm")
        lines.append(
            f"{name:8s} {e['n']:4d} | {_f(p4[name]['stereo_mm'])} {_f(e['stereo_mm'])} | "
            f"{_f(p4[name]['od_fusion_mm'])} {_f(e['od_fusion_mm'])} | {_f(pav)} {_f(e['average_mm'])} | "
            f"{_f(pmap)} {_f(e['map_mm'])}"
        )
    o = out["occlusion"]
    lines += [
        "",
        "TMF Table V: occlusion, mean |distance error| (mm) over each method's ticks",
        f"{'method':12s} {'paper':>7s} {'sim':>7s} {'n':>4s}  features(paper/sim)",
        f"{'stereo':12s} {_f(p5['stereo']['error_mm']):>7s} {_f(o['stereo_mm']):>7s} {o['n_stereo']:4d}  "
        f"{p5['stereo']['avg_features']}/{_f(o['avg_features_stereo'])}",
        f"{'O-D fusion':12s} {_f(p5['od_fusion']['error_mm']):>7s} {_f(o['od_fusion_mm']):>7s} "
        f"{o['n_od_fusion']:4d}  {p5['od_fusion']['avg_features']}/{_f(o['avg_features_od'])}",
        f"{'weighted':12s} {_f(p5['weighted']['error_mm']):>7s} {_f(o['weighted_mm']):>7s} "
        f"{o['n_weighted']:4d}  (mean w_OD {_f(o['mean_w_od'], 2)})",
        f"occlusion ticks: {o['n']}; on the {o['both']['n']} ticks with both: stereo {_f(o['both']['stereo_mm'])}, "
        f"O-D fusion {_f(o['both']['od_fusion_mm'])}, weighted {_f(o['both']['weighted_mm'])}",
        "",
        "goals: " + (", ".join(f"{k}={'met' if v else 'MISSED'}" for k, v in out["goals"].items()) or "n/a"),
    ]
    lines += [f"note: {n}" for n in out["notes"]]
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    max_ticks = getattr(args, "max_ticks", None)
    if max_ticks is not None and max_ticks < 1:
        print("--max-ticks must be at least 1", file=sys.stderr)
        return 2
    out = run_experiment(
        max_ticks=max_ticks, progress=not getattr(args, "quiet", False), od_right=bool(getattr(args, "od_right", False))
    )
    if getattr(args, "json", False):
        print(json.dumps(out))
    else:
        print(format_tables(out))
    return 0


def main(argv=None) -> int:
    p = argparse.ArgumentParser(
        prog="target-tracker experiment tmf", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
