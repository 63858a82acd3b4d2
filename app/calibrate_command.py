"""``target-tracker calibrate``: thermal camera and camera-to-laser calibration (Haider ch. 4, TMF sec. V).

    target-tracker calibrate intrinsics|stereo|omni|camera-laser [--views N] [--seed S] [--images DIR]
                             [--out FILE] [--json] [--quiet] [--save-views DIR] [--intrinsics FILE]

Without ``--images`` the simulator renders N heated-checkerboard views (the thesis's 9 x 7 board
of 50 mm squares) through the camera's true lens model, and for ``camera-laser`` a 2-D laser
scan of each (``sim_fixtures.calibration_views``); ``--save-views DIR`` writes them in the
layout ``--images`` reads (``perception.calibration.view_files``), with ``truth.json``. Each
kind finds the corners, solves, writes a calibration file (``--out``, default
``runs/calibration/<kind>.yaml``; ``.json`` works too) and prints the result against the
simulator's truth where it is known (a saved folder's ``truth.json``) and the thesis's figures.

- ``intrinsics``: the FLIR-A325-like mapping camera (320 x 240, 25 x 19 degrees): fx, fy, cx, cy,
  k1, k2, p1, p2, the mean reprojection error, leave-two-out standard deviations (Tables 4.1, 4.2).
- ``stereo``: the thermal pair (640 x 480, 50 degrees, 0.20 m): both cameras, R and T.
- ``omni``: the omnidirectional thermal camera (Mei model): K and xi (with ``--omni-distortion``
  also k1, k2, p1, p2).
- ``camera-laser``: Zhang and Pless: linear solution, nearest rotation, LM on point-to-plane
  distances, joint refinement with the reprojection error (eq. 4.13). Intrinsics from the same
  views unless ``--intrinsics FILE`` gives a calibration file.

Bad input (too few views, no board in the images, degenerate poses, malformed files) is refused
with one line naming the problem and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from app import strict_json
from perception.calibration import CalibrationError
from perception.calibration.board import THESIS_BOARD, Board
from perception.calibration.calibration_file import (
    CalibrationFile,
    CameraCalibration,
    CameraLaserExtrinsics,
    StereoExtrinsics,
    load_calibration,
    write_calibration,
)
from perception.calibration.camera_laser import MIN_VIEWS as CL_MIN_VIEWS
from perception.calibration.camera_laser import (
    calibrate_camera_laser,
    find_board_segment,
    rotation_angle_deg,
)
from perception.calibration.corners import detect_corners
from perception.calibration.intrinsics import MIN_VIEWS as INTR_MIN_VIEWS
from perception.calibration.intrinsics import PARAM_NAMES, calibrate_intrinsics, check_view_count, param_dict
from perception.calibration.omni import MIN_VIEWS as OMNI_MIN_VIEWS
from perception.calibration.omni import calibrate_omni, omni_project
from perception.calibration.stereo import calibrate_stereo
from perception.calibration.view_files import ViewInput, read_views, write_views
from perception.cameras import OmniCamera

KINDS = ("intrinsics", "stereo", "omni", "camera-laser")
DEFAULT_VIEWS = 25
MIN_VIEWS = {"intrinsics": INTR_MIN_VIEWS, "stereo": INTR_MIN_VIEWS, "omni": OMNI_MIN_VIEWS,
             "camera-laser": max(CL_MIN_VIEWS, INTR_MIN_VIEWS)}
CAMERA_NAMES = {"intrinsics": "thermal", "omni": "omni", "camera-laser": "thermal"}

# Haider, Tables 4.1 and 4.2 (value, sigma) and sec. 4.3; FLIR A325 at 320 x 240, 20 views, Bouguet's toolbox
THESIS = {
    "table_4_1_initial": {"fx": (726.34, 2.66), "fy": (726.07, 2.62), "cx": (146.23, 1.74), "cy": (154.83, 1.23)},
    "table_4_1_final": {"fx": (726.17, 2.59), "fy": (726.20, 2.17), "cx": (145.90, 1.60), "cy": (154.09, 1.14)},
    "table_4_2": {"k1": (-0.0089, 0.02532), "k2": (0.0021, 0.04671), "p1": (0.0012, 0.00006),
                  "p2": (0.0015, 0.00003)},
    "max_reprojection_px": 0.4,
    "point_plane_mm": (20.0, 30.0),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("kind", choices=KINDS, help="what to calibrate")
    parser.add_argument("--views", type=int, default=DEFAULT_VIEWS, metavar="N",
                        help=f"simulated views to render (default {DEFAULT_VIEWS})")
    parser.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the simulated views (default 0)")
    parser.add_argument("--images", type=Path, metavar="DIR",
                        help="calibrate from a folder of images (and scans.json for camera-laser) instead")
    parser.add_argument("--out", type=Path, metavar="FILE",
                        help="calibration file to write (.yaml or .json; default runs/calibration/<kind>.yaml)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the report")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.add_argument("--save-views", type=Path, metavar="DIR",
                        help="also write the simulated views (and truth.json) to DIR in the --images layout")
    parser.add_argument("--intrinsics", type=Path, metavar="FILE",
                        help="camera-laser: take the camera's intrinsics from this calibration file")
    parser.add_argument("--omni-distortion", action="store_true",
                        help="omni: also fit k1, k2, p1, p2 (OmniCamera cannot use them; off by default)")


# -------------------------------------------------------------------------------------------- inputs
def load_views(kind: str, images: Path | None, n_views: int, seed: int, progress: bool) -> ViewInput:
    if images is not None:
        return read_views(images, kind)
    if n_views < MIN_VIEWS[kind]:
        raise CalibrationError(f"--views {n_views}: {kind} needs at least {MIN_VIEWS[kind]} views")
    from sim_fixtures.calibration_views import RENDERERS

    views = RENDERERS[kind](n_views, seed, progress=progress)
    return views.as_input(source=f"simulator, {n_views} views, seed {seed}")


def find_corners(images: list[np.ndarray], names: list[str], board: Board, progress: bool, desc: str
                 ) -> tuple[list[np.ndarray | None], Counter]:
    out: list[np.ndarray | None] = []
    used: Counter = Counter()
    for img in tqdm(images, desc=desc, unit="img", disable=not progress, leave=False, file=sys.stderr):
        c, how = detect_corners(img, board)
        out.append(c)
        used[how or "none"] += 1
    return out, used


def _missing(names: list[str], corners: list[np.ndarray | None]) -> list[str]:
    return [n for n, c in zip(names, corners, strict=True) if c is None]


# -------------------------------------------------------------------------------------------- truth
def _truth_camera(truth: dict | None, name: str) -> dict | None:
    if not truth or name not in truth.get("cameras", {}):
        return None
    c = truth["cameras"][name]
    return {"K": np.array(c["K"], float), "dist": np.array(c["dist"], float), "xi": float(c.get("xi", 0.0)),
            "model": c["model"], "ring_px": c.get("ring_px"), "width": c["width"], "height": c["height"]}


def _pixel_grid(width: int, height: int, step: int, ring: list[float] | None, cx: float, cy: float) -> np.ndarray:
    yy, xx = np.mgrid[0:height:step, 0:width:step].astype(np.float64)
    uv = np.stack([xx.ravel(), yy.ravel()], axis=1)
    if ring is not None:
        r = np.hypot(uv[:, 0] - cx, uv[:, 1] - cy)
        uv = uv[(r >= ring[0]) & (r <= ring[1])]
    return uv


def field_error_px(truth: dict, K: np.ndarray, dist: np.ndarray, xi: float = 0.0) -> dict[str, float] | None:
    """How far the estimated model puts the true rays of a pixel grid: mean and max pixels over the image
    (over the ring for the omni camera). Parameter errors trade off against each other; this does not."""
    uv = _pixel_grid(truth["width"], truth["height"], 8, truth["ring_px"], truth["K"][0, 2], truth["K"][1, 2])
    if truth["model"] == "omni":
        if np.any(truth["dist"] != 0):
            return None
        Kt = truth["K"]
        rays = OmniCamera(truth["width"], truth["height"], Kt[0, 0], Kt[1, 1], Kt[0, 2], Kt[1, 2], truth["xi"]).lift(uv)
        proj = omni_project(rays, np.zeros(3), np.zeros(3), K, xi, dist)
    else:
        crit = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-10)
        xy = cv2.undistortPoints(uv.reshape(-1, 1, 2), truth["K"], truth["dist"], criteria=crit).reshape(-1, 2)
        rays = np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
        proj = cv2.projectPoints(rays, np.zeros(3), np.zeros(3), K, dist)[0].reshape(-1, 2)
    e = np.linalg.norm(proj - uv, axis=1)
    return {"mean": float(e.mean()), "max": float(e.max())}


def _compare(est: dict[str, float], truth: dict | None, extra: dict[str, float] | None = None) -> dict[str, Any]:
    if truth is None:
        return {"truth": None, "error": None}
    t = param_dict(truth["K"], truth["dist"])
    if extra:
        t.update(extra)
    return {"truth": t, "error": {k: est[k] - t[k] for k in est if k in t}}


# -------------------------------------------------------------------------------------------- the four kinds
def run_intrinsics(v: ViewInput, board: Board, progress: bool) -> tuple[dict[str, Any], CalibrationFile]:
    corners, used = find_corners(v.images, v.names, board, progress, "corners")
    missing = _missing(v.names, corners)
    good = [(n, c) for n, c in zip(v.names, corners, strict=True) if c is not None]
    check_view_count(len(good), len(v.names), MIN_VIEWS["intrinsics"], missing, "intrinsics")
    res = calibrate_intrinsics([c for _, c in good], board, v.image_size, [n for n, _ in good])
    name = CAMERA_NAMES["intrinsics"]
    truth = _truth_camera(v.truth, name)
    out: dict[str, Any] = {
        "camera": name, "image_size": list(v.image_size), "views_used": len(good), "boards_not_found": missing,
        "detector": dict(used), "reprojection_px": res.reprojection_px, "rms_px": res.rms_px,
        "max_view_reprojection_px": max(res.per_view_px), "estimate": res.params(),
        "std_leave_two_out": res.std, "stderr_jackknife": res.stderr, **_compare(res.params(), truth),
        "field_error_px": None if truth is None else field_error_px(truth, res.K, res.dist),
    }
    cam = CameraCalibration(name, "pinhole", *v.image_size, res.K, res.dist, 0.0, res.reprojection_px, res.rms_px,
                            len(good))
    return out, CalibrationFile("intrinsics", {name: cam}, metrics=_metrics(out))


def run_stereo(v: ViewInput, board: Board, progress: bool) -> tuple[dict[str, Any], CalibrationFile]:
    assert v.right_images is not None
    cl, used_l = find_corners(v.images, v.names, board, progress, "corners left")
    cr, used_r = find_corners(v.right_images, v.names, board, progress, "corners right")
    missing = [f"left_{n}" for n, c in zip(v.names, cl, strict=True) if c is None]
    missing += [f"right_{n}" for n, c in zip(v.names, cr, strict=True) if c is None]
    good = [(n, a, b) for n, a, b in zip(v.names, cl, cr, strict=True) if a is not None and b is not None]
    check_view_count(len(good), len(v.names), MIN_VIEWS["stereo"], missing, "stereo (pairs with the board in both)")
    res = calibrate_stereo([a for _, a, _ in good], [b for _, _, b in good], board, v.image_size,
                           [n for n, _, _ in good])
    out: dict[str, Any] = {"image_size": list(v.image_size), "views_used": len(good), "boards_not_found": missing,
                           "detector": dict(used_l + used_r), "reprojection_px": res.reprojection_px,
                           "rms_px": res.rms_px, "R": res.R.tolist(), "T": res.T.tolist(),
                           "baseline_m": res.baseline_m}
    for side, K, d in (("left", res.K1, res.d1), ("right", res.K2, res.d2)):
        truth = _truth_camera(v.truth, side)
        out[side] = {"estimate": param_dict(K, d), **_compare(param_dict(K, d), truth),
                     "field_error_px": None if truth is None else field_error_px(truth, K, d)}
    st = (v.truth or {}).get("stereo")
    if st:
        Rt, Tt = np.array(st["R"]), np.array(st["T"])
        out.update({"R_truth": Rt.tolist(), "T_truth": Tt.tolist(), "rotation_err_deg": rotation_angle_deg(res.R, Rt),
                    "T_err_mm": 1000 * float(np.linalg.norm(res.T - Tt)),
                    "baseline_err_mm": 1000 * (res.baseline_m - float(np.linalg.norm(Tt)))})
    cams = {"left": CameraCalibration("left", "pinhole", *v.image_size, res.K1, res.d1, 0.0, res.reprojection_px,
                                      res.rms_px, len(good)),
            "right": CameraCalibration("right", "pinhole", *v.image_size, res.K2, res.d2, 0.0, res.reprojection_px,
                                       res.rms_px, len(good))}
    return out, CalibrationFile("stereo", cams, stereo=StereoExtrinsics(res.R, res.T, res.E, res.F),
                                metrics=_metrics(out))


def run_omni(v: ViewInput, board: Board, progress: bool, distortion: bool) -> tuple[dict[str, Any], CalibrationFile]:
    corners, used = find_corners(v.images, v.names, board, progress, "corners")
    missing = _missing(v.names, corners)
    good = [(n, c) for n, c in zip(v.names, corners, strict=True) if c is not None]
    check_view_count(len(good), len(v.names), MIN_VIEWS["omni"], missing, "omni")
    res = calibrate_omni([c for _, c in good], board, v.image_size, [n for n, _ in good], distortion=distortion)
    name = CAMERA_NAMES["omni"]
    truth = _truth_camera(v.truth, name)
    est = {**param_dict(res.K, res.dist), "xi": res.xi}
    out: dict[str, Any] = {
        "camera": name, "image_size": list(v.image_size), "views_used": len(res.names), "boards_not_found": missing,
        "views_dropped_by_initialisation": res.dropped, "detector": dict(used), "distortion_fitted": distortion,
        "reprojection_px": res.reprojection_px, "rms_px": res.rms_px, "estimate": est,
        **_compare(est, truth, None if truth is None else {"xi": truth["xi"]}),
        "field_error_px": None if truth is None else field_error_px(truth, res.K, res.dist, res.xi),
    }
    cam = CameraCalibration(name, "omni", *v.image_size, res.K, res.dist, res.xi, res.reprojection_px, res.rms_px,
                            len(res.names))
    return out, CalibrationFile("omni", {name: cam}, metrics=_metrics(out))


def run_camera_laser(v: ViewInput, board: Board, progress: bool, intrinsics: Path | None
                     ) -> tuple[dict[str, Any], CalibrationFile]:
    assert v.scans is not None and v.scan_geometry is not None
    geom = v.scan_geometry
    corners, used = find_corners(v.images, v.names, board, progress, "corners")
    missing = _missing(v.names, corners)
    windows = v.windows or [None] * len(v.names)
    segments = [find_board_segment(s, geom, board, w) for s, w in zip(v.scans, windows, strict=True)]
    no_laser = [n for n, s in zip(v.names, segments, strict=True) if s is None]
    name = CAMERA_NAMES["camera-laser"]
    if intrinsics is not None:
        cal = load_calibration(intrinsics)
        cam_cal = cal.camera(name if name in cal.cameras else None)
        if cam_cal.model != "pinhole" or (cam_cal.width, cam_cal.height) != v.image_size:
            raise CalibrationError(f"{intrinsics}: camera {cam_cal.name!r} is a {cam_cal.width}x{cam_cal.height} "
                                   f"{cam_cal.model} camera; the views are {v.image_size[0]}x{v.image_size[1]} pinhole")
        K0, d0, sigma_px = cam_cal.K, cam_cal.dist, float(cam_cal.rms_px or 0.1)
        intr_source = str(intrinsics)
    else:
        good_c = [(n, c) for n, c in zip(v.names, corners, strict=True) if c is not None]
        check_view_count(len(good_c), len(v.names), MIN_VIEWS["camera-laser"], missing, "camera-laser (intrinsics)")
        ires = calibrate_intrinsics([c for _, c in good_c], board, v.image_size, [n for n, _ in good_c], spread=False,
                                    what="camera-laser (intrinsics)")
        K0, d0, sigma_px = ires.K, ires.dist, ires.rms_px
        intr_source = "the same views"
    both = [(n, c, geom.points(s, idx)) for n, c, s, idx in zip(v.names, corners, v.scans, segments, strict=True)
            if c is not None and idx is not None]
    if len(both) < CL_MIN_VIEWS:
        raise CalibrationError(
            f"camera-laser: {len(both)} of {len(v.names)} views have both the board's corners and its laser points; "
            f"at least {CL_MIN_VIEWS} are needed"
            + (f"; no board in the images: {', '.join(missing)}" if missing else "")
            + (f"; no board in the scans: {', '.join(no_laser)}" if no_laser else ""))
    res = calibrate_camera_laser([c for _, c, _ in both], [p for _, _, p in both], board, K0, d0,
                                 [n for n, _, _ in both], sigma_px, geom.range_noise_m,
                                 refine_intrinsics=intrinsics is None)
    truth = _truth_camera(v.truth, name)
    ext = (v.truth or {}).get("camera_to_laser")
    phi_t = None if not ext else np.array(ext["phi"])
    delta_t = None if not ext else np.array(ext["delta"])

    def errs(phi: np.ndarray, delta: np.ndarray) -> dict[str, float | None]:
        if phi_t is None:
            return {"rotation_err_deg": None, "translation_err_mm": None}
        return {"rotation_err_deg": rotation_angle_deg(phi, phi_t),
                "translation_err_mm": 1000 * float(np.linalg.norm(delta - delta_t))}

    out: dict[str, Any] = {
        "camera": name, "image_size": list(v.image_size), "views_used": len(both), "boards_not_found": missing,
        "boards_not_in_scan": no_laser, "detector": dict(used), "laser_points": res.n_points,
        "intrinsics_from": intr_source, "intrinsics_refined": intrinsics is None, **errs(res.phi, res.delta),
        "point_plane_mm": res.point_plane_mm,
        "point_plane_rms_mm": res.point_plane_rms_mm, "reprojection_px": res.reprojection_px,
        "phi": res.phi.tolist(), "delta": res.delta.tolist(),
        "phi_truth": None if phi_t is None else phi_t.tolist(), "delta_truth": None if delta_t is None else
        delta_t.tolist(), "normal_spread": res.normal_spread, "alpha_m2_per_px2": res.alpha,
        "stages": [{"stage": s.name, **errs(s.phi, s.delta), "point_plane_mm": s.point_plane_mm} for s in res.stages],
        "intrinsics_initial": {"estimate": param_dict(res.K_initial, res.dist_initial),
                               **_compare(param_dict(res.K_initial, res.dist_initial), truth)},
        "intrinsics_final": {"estimate": param_dict(res.K, res.dist), **_compare(param_dict(res.K, res.dist), truth)},
    }
    cam = CameraCalibration(name, "pinhole", *v.image_size, res.K, res.dist, 0.0, res.reprojection_px, None,
                            len(both))
    return out, CalibrationFile("camera-laser", {name: cam},
                                camera_to_laser=CameraLaserExtrinsics(name, res.phi, res.delta, res.point_plane_mm),
                                metrics=_metrics(out))


def _metrics(out: dict[str, Any]) -> dict[str, float]:
    keys = ("reprojection_px", "rms_px", "rotation_err_deg", "translation_err_mm", "point_plane_mm", "T_err_mm",
            "baseline_err_mm", "views_used")
    return {k: float(out[k]) for k in keys if out.get(k) is not None}


def calibrate(kind: str, views: ViewInput, board: Board = THESIS_BOARD, progress: bool = False,
              intrinsics: Path | None = None, omni_distortion: bool = False) -> tuple[dict[str, Any], CalibrationFile]:
    """One calibration on ready views: the JSON-ready summary and the calibration file's content."""
    if not views.names:
        raise CalibrationError(f"{kind}: no views")
    if kind == "intrinsics":
        out, cal = run_intrinsics(views, board, progress)
    elif kind == "stereo":
        out, cal = run_stereo(views, board, progress)
    elif kind == "omni":
        out, cal = run_omni(views, board, progress, omni_distortion)
    elif kind == "camera-laser":
        out, cal = run_camera_laser(views, board, progress, intrinsics)
    else:
        raise CalibrationError(f"unknown calibration {kind!r}; one of {', '.join(KINDS)}")
    cal.source = views.source
    return {"kind": kind, "source": views.source, "views": len(views.names), **out}, cal


# -------------------------------------------------------------------------------------------- report
def _param_table(est: dict, truth: dict | None, std: dict | None = None, thesis: dict | None = None,
                 names: tuple[str, ...] = PARAM_NAMES) -> list[str]:
    head = f"  {'':4s} {'estimate':>12s} {'truth':>12s} {'error':>10s}"
    head += f" {'sigma L2O':>10s} {'SE jack.':>9s}" if std else ""
    head += f" {'thesis (sigma)':>20s}" if thesis else ""
    lines = [head]
    for k in names:
        if k not in est:
            continue
        nd = 2 if k in ("fx", "fy", "cx", "cy") else 5
        row = f"  {k:4s} {est[k]:12.{nd}f}"
        if truth and k in truth:
            row += f" {truth[k]:12.{nd}f} {est[k] - truth[k]:+10.{nd}f}"
        else:
            row += f" {'':>12s} {'':>10s}"
        if std:
            row += f" {std[0].get(k, float('nan')):10.{nd}f} {std[1].get(k, float('nan')):9.{nd}f}"
        if thesis and k in thesis:
            row += f" {thesis[k][0]:>11.{nd}f} ({thesis[k][1]:.{nd}f})"
        lines.append(row)
    return lines


def _field(fe: dict | None) -> str:
    return "" if not fe else f"; true rays through the model: {fe['mean']:.3f} px mean, {fe['max']:.3f} px max off"


def format_report(out: dict[str, Any]) -> str:
    k = out["kind"]
    lines = [f"calibrate {k}: {out['source']}",
             f"  board found in {out['views_used']} of {out['views']} views"
             + (f"; not found in: {', '.join(out['boards_not_found'])}" if out.get("boards_not_found") else "")]
    thesis = {**THESIS["table_4_1_initial"], **THESIS["table_4_2"]}
    if k == "intrinsics":
        lines.append(f"  reprojection: {out['reprojection_px']:.3f} px mean ({out['rms_px']:.3f} px RMS, worst view "
                     f"{out['max_view_reprojection_px']:.3f} px; thesis: at most {THESIS['max_reprojection_px']} px)"
                     + _field(out["field_error_px"]))
        lines += _param_table(out["estimate"], out["truth"], (out["std_leave_two_out"], out["stderr_jackknife"]),
                              thesis)
        lines.append("  sigma L2O: spread of the leave-two-out estimates (the thesis's sigma); SE jack.: grouped "
                     "jackknife standard error")
    elif k == "stereo":
        lines.append(f"  reprojection: {out['reprojection_px']:.3f} px mean ({out['rms_px']:.3f} px RMS)")
        lines.append(f"  baseline {1000 * out['baseline_m']:.2f} mm"
                     + (f" (error {out['baseline_err_mm']:+.2f} mm), T error {out['T_err_mm']:.2f} mm, R error "
                        f"{out['rotation_err_deg']:.4f} deg" if "T_err_mm" in out else ""))
        for side in ("left", "right"):
            lines.append(f"  {side}" + _field(out[side]["field_error_px"]))
            lines += _param_table(out[side]["estimate"], out[side]["truth"])
    elif k == "omni":
        lines.append(f"  reprojection: {out['reprojection_px']:.3f} px mean ({out['rms_px']:.3f} px RMS)"
                     + _field(out["field_error_px"]))
        if out["views_dropped_by_initialisation"]:
            dropped = ", ".join(out["views_dropped_by_initialisation"])
            lines.append(f"  dropped by cv2.omnidir's initialisation: {dropped}")
        names = ("fx", "fy", "cx", "cy", "xi") + (("k1", "k2", "p1", "p2") if out["distortion_fitted"] else ())
        lines += _param_table(out["estimate"], out["truth"], names=names)
    else:
        lines.append(f"  laser points on the board: {out['laser_points']}"
                     + (f"; board not found in the scans of: {', '.join(out['boards_not_in_scan'])}"
                        if out["boards_not_in_scan"] else ""))
        lines.append(f"  intrinsics from {out['intrinsics_from']}"
                     + ("" if out["intrinsics_refined"] else " (held fixed in the joint refinement)"))
        lines.append(f"  {'stage':38s} {'rotation err':>13s} {'transl. err':>12s} {'point-plane':>12s}")
        for s in out["stages"]:
            rot = "n/a" if s["rotation_err_deg"] is None else f"{s['rotation_err_deg']:.3f} deg"
            tr = "n/a" if s["translation_err_mm"] is None else f"{s['translation_err_mm']:.1f} mm"
            lines.append(f"  {s['stage']:38s} {rot:>13s} {tr:>12s} {s['point_plane_mm']:9.1f} mm")
        lo, hi = THESIS["point_plane_mm"]
        lines.append(f"  mean point-to-plane distance {out['point_plane_mm']:.1f} mm "
                     f"(RMS {out['point_plane_rms_mm']:.1f} mm; thesis: {lo / 10:.0f}-{hi / 10:.0f} cm); "
                     f"reprojection {out['reprojection_px']:.3f} px")
        lines.append(f"  Delta (camera centre in the laser frame): {np.round(out['delta'], 4).tolist()} m"
                     + (f", truth {np.round(out['delta_truth'], 4).tolist()}" if out["delta_truth"] else ""))
        lines.append("  intrinsics before / after the joint refinement (thesis Table 4.1 initial / final):")
        ini, fin = out["intrinsics_initial"], out["intrinsics_final"]
        for key in PARAM_NAMES:
            nd = 2 if key in ("fx", "fy", "cx", "cy") else 5
            t = ini["truth"]
            row = f"    {key:4s} {ini['estimate'][key]:12.{nd}f} {fin['estimate'][key]:12.{nd}f}"
            row += f"   truth {t[key]:.{nd}f}" if t else ""
            if key in THESIS["table_4_1_final"]:
                row += (f"   thesis {THESIS['table_4_1_initial'][key][0]:.2f} / "
                        f"{THESIS['table_4_1_final'][key][0]:.2f}")
            lines.append(row)
    lines.append(f"  wrote {out['calibration_file']}")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    progress = not args.quiet
    try:
        t0 = time.perf_counter()
        views = load_views(args.kind, args.images, args.views, args.seed, progress)
        if args.save_views is not None:
            write_views(args.save_views, views)
        out, cal = calibrate(args.kind, views, progress=progress, intrinsics=args.intrinsics,
                             omni_distortion=args.omni_distortion)
        path = args.out or Path("runs/calibration") / f"{args.kind}.yaml"
        out["calibration_file"] = str(write_calibration(path, cal))
        out["elapsed_s"] = time.perf_counter() - t0
    except CalibrationError as exc:
        print(f"calibrate {args.kind}: {exc}", file=sys.stderr)
        return 2
    print(strict_json.dumps(out) if args.json else format_report(out))
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="target-tracker calibrate", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
