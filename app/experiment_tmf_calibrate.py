"""Calibration of the TMF estimators' noise models: ``target-tracker experiment tmf --calibrate``.

The covariances that MAP fuses are models: disparity and pixel noise propagated to the ground plane, plus, for
stereo, the offset between the body part its features sit on and the body's centre. Their free parameters
(:class:`app.experiment_tmf.NoiseModel`) are fitted here once against the simulator's truth so that each
estimator's claimed covariance is honest (mean NEES at its dimension) over drawn stances, as a lab would fit them
with motion capture. The calibration stances are trials 1000-1007 of :mod:`app.experiment_tmf_trials`, which the
evaluation (trials 0 to N-1) never uses, and only the static ranges (the person standing at 762, 1300 and
1701 mm). The fusion itself never sees the truth.

* ``ray_sigma_px``: the O-D fusion's covariance is proportional to the pixel noise squared, so the NEES at 1 px
  gives it in closed form: ``sqrt(mean NEES_1px / 2)``.
* ``stereo_body_depth_m`` / ``stereo_body_lateral_m``: per axis of the left camera (along and across the line of
  sight), the ``b`` with ``mean(e^2 / (v + b^2)) = 1``, where ``e`` is the stereo error on that axis and ``v`` the
  features' own variance (:func:`app.experiment_tmf._stereo_parts`); 0 when the features' own variance is honest
  already.

One model serves every range. Fitted per range the offset is a close-range effect (16 / 45 mm there, where the
camera sees the body from the hips down; 0 at medium and long range, where the features' own spread covers it);
the report shows those per-range fits too.
"""

from __future__ import annotations

import json
import math
import time
from typing import Any

import numpy as np
from scipy import optimize

CALIBRATION_TRIALS = tuple(range(1000, 1008))
CALIBRATION_TICKS = 170  # the three static ranges; the occlusion comes after


def fit_body_offset(errors, own_variances) -> float:
    """The ``b >= 0`` that makes ``mean(e^2 / (v + b^2))`` equal 1 (one axis); 0 when it is at most 1 already."""
    e2 = np.square(np.asarray(errors, float))
    v = np.asarray(own_variances, float)
    if e2.shape != v.shape or e2.size == 0:
        raise ValueError(f"need as many errors as variances, and at least one: {e2.shape} vs {v.shape}")
    if not (np.all(np.isfinite(e2)) and np.all(np.isfinite(v)) and np.all(v > 0)):
        raise ValueError("errors must be finite and variances finite and > 0")

    def excess(b: float) -> float:
        return float(np.mean(e2 / (v + b * b))) - 1.0

    if excess(0.0) <= 0.0:
        return 0.0
    hi = math.sqrt(float(e2.max())) * 2.0 + 1e-9  # at b^2 > 4 max(e^2) the mean is below 1/4
    return float(optimize.brentq(excess, 0.0, hi, xtol=1e-7))


def fit_ray_sigma(nees_at_1px) -> float:
    """The pixel noise that makes the mean NEES of the O-D fusion 2, from its NEES computed at 1 px."""
    n = np.asarray(nees_at_1px, float)
    if n.size == 0 or not np.all(np.isfinite(n)) or np.any(n < 0):
        raise ValueError("need at least one finite, non-negative NEES")
    return float(math.sqrt(max(float(n.mean()), 1e-12) / 2.0))


def _calibration_trial(k: int, stance_sd_deg: float, max_ticks: int) -> list[dict[str, Any]]:
    from app.experiment_tmf import SCENARIO, NoiseModel, run_experiment
    from app.experiment_tmf_trials import trial_scenario
    from sim_fixtures.scenario import load_scenario

    scenario = trial_scenario(load_scenario(SCENARIO), k, stance_sd_deg)
    out = run_experiment(max_ticks=max_ticks, progress=False, scenario=scenario,
                         noise=NoiseModel(ray_sigma_px=1.0), keep_rows=True)
    return [{"range": r["range"], **r["cal"]} for r in out["rows"]
            if r["range"] is not None and "stereo" in r["cal"] and "od_fusion" in r["cal"]]


def calibrate(trials=CALIBRATION_TRIALS, stance_sd_deg: float | None = None, jobs: int | None = None,
              max_ticks: int = CALIBRATION_TICKS, progress: bool = True) -> dict[str, Any]:
    """Fit :class:`app.experiment_tmf.NoiseModel` on the static ranges of ``trials``; returns the fit and the
    NEES before (the current defaults) and after."""
    from app.experiment_tmf import NoiseModel
    from app.experiment_tmf_trials import DEFAULT_STANCE_SD_DEG, map_trials

    sd = DEFAULT_STANCE_SD_DEG if stance_sd_deg is None else float(stance_sd_deg)
    t0 = time.perf_counter()
    per_trial = map_trials(_calibration_trial, trials, (sd, max_ticks), jobs, progress)
    ticks = [t for p in per_trial for t in p]
    if not ticks:
        raise ValueError("no calibration tick had both a stereo and an O-D fusion estimate")
    st = np.array([t["stereo"] for t in ticks], float)  # (n, 4): e_depth, e_lateral, v_depth, v_lateral
    od = np.array([t["od_fusion"] for t in ticks], float)
    fit = NoiseModel(ray_sigma_px=fit_ray_sigma(od),
                     stereo_body_depth_m=fit_body_offset(st[:, 0], st[:, 2]),
                     stereo_body_lateral_m=fit_body_offset(st[:, 1], st[:, 3]))

    def nees_of(model: NoiseModel) -> dict[str, float]:
        vd = st[:, 2] + model.stereo_body_depth_m**2
        vl = st[:, 3] + model.stereo_body_lateral_m**2
        return {"stereo": float(np.mean(st[:, 0] ** 2 / vd + st[:, 1] ** 2 / vl)),
                "od_fusion": float(np.mean(od) / model.ray_sigma_px**2)}

    ranges = {}
    for name in ("close", "medium", "long"):
        sel = [i for i, t in enumerate(ticks) if t["range"] == name]
        ranges[name] = {"n": len(sel),
                        "stereo_rms_depth_mm": float(np.sqrt(np.mean(st[sel, 0] ** 2)) * 1e3) if sel else None,
                        "stereo_rms_lateral_mm": float(np.sqrt(np.mean(st[sel, 1] ** 2)) * 1e3) if sel else None,
                        "stereo_body_depth_m": fit_body_offset(st[sel, 0], st[sel, 2]) if sel else None,
                        "stereo_body_lateral_m": fit_body_offset(st[sel, 1], st[sel, 3]) if sel else None,
                        "ray_sigma_px": fit_ray_sigma(od[sel]) if sel else None}
    return {
        "trials": list(trials), "stance_sd_deg": sd, "max_ticks": max_ticks, "n_ticks": len(ticks),
        "fit": {"ray_sigma_px": fit.ray_sigma_px, "stereo_body_depth_m": fit.stereo_body_depth_m,
                "stereo_body_lateral_m": fit.stereo_body_lateral_m},
        "mean_nees_current": nees_of(NoiseModel()), "mean_nees_fit": nees_of(fit), "ranges": ranges,
        "wall_s": time.perf_counter() - t0,
    }


def format_calibration(out: dict[str, Any]) -> str:
    f = out["fit"]
    cur, new = out["mean_nees_current"], out["mean_nees_fit"]
    lines = [
        f"TMF noise-model calibration: {len(out['trials'])} stances (trials {out['trials'][0]}-{out['trials'][-1]}), "
        f"{out['n_ticks']} static-range ticks, against the simulator's truth",
        f"  ray_sigma_px          = {f['ray_sigma_px']:.3f}",
        f"  stereo_body_depth_m   = {f['stereo_body_depth_m']:.4f}",
        f"  stereo_body_lateral_m = {f['stereo_body_lateral_m']:.4f}",
        f"mean NEES (2 when honest): stereo {cur['stereo']:.2f} -> {new['stereo']:.2f}, "
        f"O-D fusion {cur['od_fusion']:.2f} -> {new['od_fusion']:.2f} (current defaults -> fit)",
    ]
    for name, r in out["ranges"].items():
        if r["n"]:
            bd, bl = r["stereo_body_depth_m"] * 1e3, r["stereo_body_lateral_m"] * 1e3
            lines.append(f"  {name:6s} {r['n']:4d} ticks: stereo rms error {r['stereo_rms_depth_mm']:.1f} mm along the "
                         f"line of sight, {r['stereo_rms_lateral_mm']:.1f} mm across; fitted on this range alone: "
                         f"body offset {bd:.1f} / {bl:.1f} mm, ray {r['ray_sigma_px']:.2f} px")
    lines.append("the defaults live in app/experiment_tmf.py (NoiseModel)")
    return "\n".join(lines)


def to_json(out: dict[str, Any]) -> str:
    return json.dumps(out)
