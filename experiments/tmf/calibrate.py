"""Calibration of the TMF estimators' noise models: ``target-tracker experiment tmf --calibrate``.

The covariances that MAP fuses are models: disparity and pixel noise propagated to the ground plane, plus, for
stereo, the offset between the body part its features sit on and the body's centre. Their free parameters
(:class:`experiments.tmf.experiment.NoiseModel`) are fitted here once against the simulator's truth so that each
estimator's claimed covariance is honest (mean NEES at its dimension) over drawn stances, as a lab would fit them
with motion capture. The calibration stances are trials 1000-1015 of :mod:`experiments.tmf.trials`, which the
evaluation (trials 0 to N-1) never uses, and only the static ranges (the person standing at 762, 1300 and
1701 mm). The fusion itself never sees the truth.

* ``ray_sigma_px`` / ``ring_sigma_px``: each ray centre's pixel noise, from its errors against the truth (the
  ``ir_left`` pixel's column, the ring pixel's along the circle), the ``sigma`` with ``mean(e^2 / (spread^2 +
  sigma^2)) = 1``, where the spread is the ring centre's own where the farther leg hides
  (:mod:`experiments.tmf.omni_legs`), 0 elsewhere. The O-D fusion's covariance propagates both to the ground plane; its
  NEES is reported, not fitted.
* ``stereo_body_depth_m`` / ``stereo_body_lateral_m`` (the features' median) and ``legs_disparity_px`` /
  ``legs_column_px`` (the legs' midpoint): per axis of the left camera (along and across the line of sight), the
  ``b`` with ``mean(e^2 / (v + (b g)^2)) = 1``, where ``e`` is that stereo point's error on the axis, ``v`` its own
  variance (:func:`experiments.tmf.experiment._stereo_parts`) and ``g`` the metres per unit of ``b``
  (:func:`experiments.tmf.experiment._stereo_model_scale`: 1 for the body offset, ``z^2 / (f B)`` and ``z / f`` for the
  legs' pixels); 0 when the own variance is honest already. Every stereo tick gives a features row; the ticks where
  the legs were found give a legs row too.
* ``legs_width_px``: where stereo ranged both legs, each leg's radius is its range times the sine of its
  left-image half-width; the legs have one radius, so the log of the two radii's ratio is the widths' ratio's error
  (the ranges' own errors are a hundred times smaller), ``legs_width_px`` on each width: :func:`fit_width_px`. It
  needs no truth.

One model serves every range; the report shows the per-range fits too (the features' body offset is a close-range
effect: 16 / 45 mm there, where the camera sees the body from the hips down, 0 at medium and long range).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from typing import Any

import numpy as np
from scipy import optimize

CALIBRATION_TRIALS = tuple(range(1000, 1016))
CALIBRATION_TICKS = 170  # the three static ranges; the occlusion comes after


def fit_body_offset(errors, own_variances, scale=None) -> float:
    """The ``b >= 0`` that makes ``mean(e^2 / (v + (b g)^2))`` equal 1 (one axis; ``g``: ``scale``, default 1);
    0 when it is at most 1 already."""
    e2 = np.square(np.asarray(errors, float))
    v = np.asarray(own_variances, float)
    g2 = np.ones_like(e2) if scale is None else np.square(np.asarray(scale, float))
    if e2.shape != v.shape or e2.shape != g2.shape or e2.size == 0:
        raise ValueError(f"need as many errors as variances and scales, and at least one: {e2.shape} vs {v.shape}"
                         f" vs {g2.shape}")
    if not (np.all(np.isfinite(e2)) and np.all(np.isfinite(v)) and np.all(v > 0)):
        raise ValueError("errors must be finite and variances finite and > 0")
    if not (np.all(np.isfinite(g2)) and np.all(g2 > 0)):
        raise ValueError("scales must be finite and > 0")

    def excess(b: float) -> float:
        return float(np.mean(e2 / (v + b * b * g2))) - 1.0

    if excess(0.0) <= 0.0:
        return 0.0
    hi = math.sqrt(float(np.max(e2 / g2))) * 2.0 + 1e-9  # at b^2 g^2 > 4 e^2 every term is below 1/4
    return float(optimize.brentq(excess, 0.0, hi, xtol=1e-9))


def ray_nees(rows, ring_sigma_px: float, ray_sigma_px: float) -> np.ndarray:
    """Per row ``[e (2), ring pixel's covariance at 1 px (4), the other pixel's (4), ring spread (4)]`` of the O-D
    fusion, its NEES for those pixel noises (:func:`experiments.tmf.experiment._ray_cov_of`)."""
    from experiments.tmf.experiment import _ray_cov_of

    r = np.asarray(rows, float).reshape(-1, 14)
    out = []
    for row in r:
        c = _ray_cov_of(row[2:6].reshape(2, 2), row[6:10].reshape(2, 2), row[10:14].reshape(2, 2), ring_sigma_px,
                        ray_sigma_px)
        out.append(float(row[:2] @ np.linalg.solve(c, row[:2])))
    return np.array(out)


def fit_width_px(rows) -> float:
    """A leg's width noise (pixels) from rows ``[r1, r2, w1, w2]`` of two legs both ranged by stereo (radii, metres;
    left-image widths, pixels): the ``sigma`` with ``mean(log(r1 / r2)^2 / (sigma^2 (1/w1^2 + 1/w2^2))) = 1``,
    floored at 0.001 px."""
    r = np.asarray(rows, float).reshape(-1, 4)
    if r.size == 0 or not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise ValueError(f"need at least one row of two finite, positive radii and widths, got shape {r.shape}")
    g2 = 1.0 / r[:, 2] ** 2 + 1.0 / r[:, 3] ** 2
    return max(float(np.sqrt(np.mean(np.square(np.log(r[:, 0] / r[:, 1])) / g2))), 1e-3)


def fit_pixel_sigma(errors_px, spread_px=None) -> float:
    """A ray centre's pixel noise: the ``sigma`` with ``mean(e^2 / (spread^2 + sigma^2)) = 1`` over its errors
    against the truth (``spread_px``: the centre's own spread where it has one, the ring's hidden leg), floored at
    0.001 px."""
    e = np.asarray(errors_px, float)
    s2 = np.zeros_like(e) if spread_px is None else np.square(np.asarray(spread_px, float))
    return max(fit_body_offset(e, s2 + 1e-12), 1e-3)


def _calibration_trial(k: int, stance_sd_deg: float, max_ticks: int, settings) -> list[dict[str, Any]]:
    from experiments.tmf.experiment import run_experiment
    from experiments.tmf.trials import trial_scenario
    from sim_fixtures.scenario import load_scenario

    scenario = trial_scenario(load_scenario(settings.scenario), k, stance_sd_deg)
    out = run_experiment(max_ticks=max_ticks, progress=False, scenario=scenario, settings=settings, keep_rows=True)
    return [{"range": r["range"], **r["cal"]} for r in out["rows"]
            if r["range"] is not None and "od_fusion" in r["cal"]
            and ("stereo_features" in r["cal"] or "stereo_legs" in r["cal"])]


def calibrate(trials=CALIBRATION_TRIALS, stance_sd_deg: float | None = None, jobs: int | None = None,
              max_ticks: int = CALIBRATION_TICKS, progress: bool = True, settings=None) -> dict[str, Any]:
    """Fit :class:`experiments.tmf.experiment.NoiseModel` on the static ranges of ``trials``; returns the fit and
    the NEES before (``settings.noise``, default the committed :class:`NoiseModel`) and after. ``settings``: the
    experiment's :class:`experiments.tmf.experiment.TmfSettings` for the calibration runs (default
    ``TmfSettings()``)."""
    from experiments.tmf.experiment import DEFAULT_SETTINGS, NoiseModel, TmfSettings
    from experiments.tmf.trials import DEFAULT_STANCE_SD_DEG, map_trials

    settings = DEFAULT_SETTINGS if settings is None else settings
    if not isinstance(settings, TmfSettings):
        raise TypeError(f"settings must be a TmfSettings, got {type(settings).__name__}")
    sd = DEFAULT_STANCE_SD_DEG if stance_sd_deg is None else float(stance_sd_deg)
    t0 = time.perf_counter()
    per_trial = map_trials(_calibration_trial, trials, (sd, max_ticks, settings), jobs, progress)
    ticks = [t for p in per_trial for t in p]
    if not ticks:
        raise ValueError("no calibration tick had both a stereo and an O-D fusion estimate")

    def stereo_rows(method: str, range_name: str | None = None) -> np.ndarray:
        """(n, 6) per tick with that stereo method: e_depth, e_lat, v_depth, v_lat, g_d, g_l."""
        return np.array([t[method] for t in ticks if method in t and range_name in (None, t["range"])],
                        float).reshape(-1, 6)

    st, lg = stereo_rows("stereo_features"), stereo_rows("stereo_legs")
    od = np.array([t["od_fusion"] for t in ticks], float).reshape(-1, 14)
    rays = np.array([t["od_rays"] for t in ticks], float).reshape(-1, 3)  # ring error, ring spread, left error (px)
    radii = np.array([t["legs_radii"] for t in ticks if "legs_radii" in t], float).reshape(-1, 4)
    default = settings.noise

    def fit_axis(rows: np.ndarray, axis: int, fallback: float) -> float:
        return fit_body_offset(rows[:, axis], rows[:, 2 + axis], rows[:, 4 + axis]) if len(rows) else fallback

    fit = NoiseModel(ray_sigma_px=fit_pixel_sigma(rays[:, 2]), ring_sigma_px=fit_pixel_sigma(rays[:, 0], rays[:, 1]),
                     stereo_body_depth_m=fit_axis(st, 0, default.stereo_body_depth_m),
                     stereo_body_lateral_m=fit_axis(st, 1, default.stereo_body_lateral_m),
                     legs_disparity_px=fit_axis(lg, 0, default.legs_disparity_px),
                     legs_column_px=fit_axis(lg, 1, default.legs_column_px),
                     legs_width_px=fit_width_px(radii) if len(radii) else default.legs_width_px)

    def stereo_nees(rows: np.ndarray, b_depth: float, b_lat: float) -> float | None:
        if not len(rows):
            return None
        vd = rows[:, 2] + (b_depth * rows[:, 4]) ** 2
        vl = rows[:, 3] + (b_lat * rows[:, 5]) ** 2
        return float(np.mean(rows[:, 0] ** 2 / vd + rows[:, 1] ** 2 / vl))

    def nees_of(model: NoiseModel) -> dict[str, float | None]:
        return {"stereo_features": stereo_nees(st, model.stereo_body_depth_m, model.stereo_body_lateral_m),
                "stereo_legs": stereo_nees(lg, model.legs_disparity_px, model.legs_column_px),
                "od_fusion": float(np.mean(ray_nees(od, model.ring_sigma_px, model.ray_sigma_px)))}

    def rms_mm(rows: np.ndarray, axis: int) -> float | None:
        return float(np.sqrt(np.mean(rows[:, axis] ** 2)) * 1e3) if len(rows) else None

    ranges = {}
    for name in ("close", "medium", "long"):
        sel = [i for i, t in enumerate(ticks) if t["range"] == name]
        sel_f, sel_l = stereo_rows("stereo_features", name), stereo_rows("stereo_legs", name)
        sel_r = [t["legs_radii"] for t in ticks if t["range"] == name and "legs_radii" in t]
        ranges[name] = {"n": len(sel), "n_legs": len(sel_l), "n_features": len(sel_f),
                        "stereo_rms_depth_mm": rms_mm(sel_f, 0), "stereo_rms_lateral_mm": rms_mm(sel_f, 1),
                        "legs_rms_depth_mm": rms_mm(sel_l, 0), "legs_rms_lateral_mm": rms_mm(sel_l, 1),
                        "stereo_body_depth_m": fit_axis(sel_f, 0, math.nan) if len(sel_f) else None,
                        "stereo_body_lateral_m": fit_axis(sel_f, 1, math.nan) if len(sel_f) else None,
                        "legs_disparity_px": fit_axis(sel_l, 0, math.nan) if len(sel_l) else None,
                        "legs_column_px": fit_axis(sel_l, 1, math.nan) if len(sel_l) else None,
                        "legs_width_px": fit_width_px(sel_r) if sel_r else None,
                        "ray_sigma_px": fit_pixel_sigma(rays[sel, 2]) if sel else None,
                        "ring_sigma_px": fit_pixel_sigma(rays[sel, 0], rays[sel, 1]) if sel else None,
                        "ring_hidden": float(np.mean(rays[sel, 1] > 0)) if sel else None}
    return {
        "trials": list(trials), "stance_sd_deg": sd, "max_ticks": max_ticks, "n_ticks": len(ticks),
        "n_legs_ticks": len(lg),
        "fit": dataclasses.asdict(fit),
        "mean_nees_current": nees_of(settings.noise), "mean_nees_fit": nees_of(fit), "ranges": ranges,
        "wall_s": time.perf_counter() - t0,
    }


def _nees_pair(cur: float | None, new: float | None) -> str:
    return "n/a" if cur is None or new is None else f"{cur:.2f} -> {new:.2f}"


def format_calibration(out: dict[str, Any]) -> str:
    f = out["fit"]
    cur, new = out["mean_nees_current"], out["mean_nees_fit"]
    lines = [
        f"TMF noise-model calibration: {len(out['trials'])} stances (trials {out['trials'][0]}-{out['trials'][-1]}), "
        f"{out['n_ticks']} static-range ticks ({out['n_legs_ticks']} with the legs found), against the simulator's "
        "truth",
        f"  ray_sigma_px          = {f['ray_sigma_px']:.3f}",
        f"  ring_sigma_px         = {f['ring_sigma_px']:.3f}",
        f"  stereo_body_depth_m   = {f['stereo_body_depth_m']:.4f}",
        f"  stereo_body_lateral_m = {f['stereo_body_lateral_m']:.4f}",
        f"  legs_disparity_px     = {f['legs_disparity_px']:.3f}",
        f"  legs_column_px        = {f['legs_column_px']:.3f}",
        f"  legs_width_px         = {f['legs_width_px']:.3f}",
        "mean NEES (2 when honest; current defaults -> fit): stereo features "
        f"{_nees_pair(cur['stereo_features'], new['stereo_features'])}, stereo legs "
        f"{_nees_pair(cur['stereo_legs'], new['stereo_legs'])}, "
        f"O-D fusion {_nees_pair(cur['od_fusion'], new['od_fusion'])}",
    ]
    for name, r in out["ranges"].items():
        if r["n"]:
            line = f"  {name:6s} {r['n']:4d} ticks: "
            if r["n_features"]:
                bd, bl = r["stereo_body_depth_m"] * 1e3, r["stereo_body_lateral_m"] * 1e3
                line += (f"features ({r['n_features']} ticks) rms error {r['stereo_rms_depth_mm']:.1f} mm along the "
                         f"line of sight, {r['stereo_rms_lateral_mm']:.1f} mm across (body offset fitted here alone "
                         f"{bd:.1f} / {bl:.1f} mm)")
            if r["n_legs"]:
                line += (f"; legs ({r['n_legs']} ticks) {r['legs_rms_depth_mm']:.1f} / "
                         f"{r['legs_rms_lateral_mm']:.1f} mm ({r['legs_disparity_px']:.2f} / "
                         f"{r['legs_column_px']:.2f} px)")
            lines.append(line + f"; ray {r['ray_sigma_px']:.2f} px, ring {r['ring_sigma_px']:.2f} px (farther leg "
                         f"hidden on {100 * r['ring_hidden']:.0f} %)")
    lines.append("the defaults live in experiments/tmf/experiment.py (NoiseModel)")
    return "\n".join(lines)


def to_json(out: dict[str, Any]) -> str:
    return json.dumps(out)
