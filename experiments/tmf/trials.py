"""The TMF experiment over drawn stances: ``target-tracker experiment tmf --trials N``.

One run of ``tmf_two_robots`` is one person standing one way at each range. Every estimator here measures
some body point rather than the body's centre (stereo: the features' median, which at close range sits on the
hip line; the O-D fusion: the legs' silhouette, seen in perspective), so each single run's error is mostly a
fixed, stance-dependent offset, and whether MAP beats both single sensors in that run depends on the signs of
two offsets. Turning the person by 10 degrees at close range moves the stereo error from -2.9 to +13.9 mm.
A claim about the methods is a claim over stances, so ``--trials`` draws them: trial ``k`` turns the person
on the spot at every pause by an angle drawn from N(0, ``stance_sd_deg``) (clipped to two sd) and renders with
scenario seed ``seed + 1 + k`` (clothing texture and noise). Means over trials, with 95 % bootstrap intervals,
are compared; the goals are judged on those means. Trials run in ``jobs`` processes; the result does not
depend on ``jobs``. Every trial runs with one :class:`experiments.tmf.experiment.TmfSettings` (``settings``).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import multiprocessing
import os
import sys
import time
from typing import Any

import numpy as np

RANGE_METHODS = ("stereo_features", "stereo", "od_fusion", "average", "map")  # stereo_features: the paper's stereo
OCCLUSION_METHODS = ("stereo_features", "stereo", "od_fusion", "weighted", "weighted_eq6")
SIDE_METHODS = ("stereo_features",)  # reported beside, not compared by the goals
DEFAULT_STANCE_SD_DEG = 15.0
BOOTSTRAP = 2000


def trial_scenario(scenario, k: int, stance_sd_deg: float = DEFAULT_STANCE_SD_DEG):
    """Trial ``k`` of ``scenario``: the target turned at every waypoint by a drawn angle, the seed moved on."""
    if scenario.target is None:
        raise ValueError(f"scenario {scenario.name!r} has no target to turn")
    rng = np.random.default_rng([int(scenario.seed), 7001, int(k)])
    n = len(scenario.target.waypoints_m)
    turns = np.clip(rng.normal(0.0, stance_sd_deg, n), -2.0 * stance_sd_deg, 2.0 * stance_sd_deg)
    target = dataclasses.replace(scenario.target, pause_turn_deg=tuple(round(float(a), 3) for a in turns))
    return dataclasses.replace(scenario, seed=int(scenario.seed) + 1 + int(k), target=target)


def _one_trial(k: int, stance_sd_deg: float, max_ticks: int | None, settings) -> dict:
    from experiments.tmf.experiment import run_experiment
    from sim_fixtures.scenario import load_scenario

    scenario = trial_scenario(load_scenario(settings.scenario), k, stance_sd_deg)
    out = run_experiment(max_ticks=max_ticks, progress=False, scenario=scenario, settings=settings)
    out["trial"] = k
    out["seed"] = scenario.seed
    out["pause_turn_deg"] = list(scenario.target.pause_turn_deg)
    out["occlusion"].pop("ticks", None)
    out.pop("paper", None)
    return out


def _interval(values: np.ndarray, rng: np.random.Generator) -> list[float]:
    if len(values) < 2:
        return [float(values[0]), float(values[0])] if len(values) else [float("nan")] * 2
    means = values[rng.integers(0, len(values), (BOOTSTRAP, len(values)))].mean(axis=1)
    return [float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))]


def _means(parts: list[dict[str, Any]], methods: tuple[str, ...], rng: np.random.Generator,
           side: tuple[str, ...] = SIDE_METHODS) -> tuple[dict, list]:
    """Mean and interval per method over the trials' ``parts`` (one range or the occlusion) where every method the
    goals compare gave a figure; also returns those parts. A ``side`` method (the paper's stereo: at close range a
    person may show it too few features) is averaged over those of them where it gave one, with its own count
    (``{m}_n_trials``): a figure the goals do not compare must not choose the trials they are judged on."""
    compared = tuple(m for m in methods if m not in side)
    used = [p for p in parts if p["n"] and all(p[f"{m}_mm"] is not None for m in compared)]
    entry: dict[str, Any] = {"n_trials": len(used), "n": int(sum(p["n"] for p in used))}
    for m in methods:
        v = np.array([p[f"{m}_mm"] for p in used if p[f"{m}_mm"] is not None], float)
        entry[f"{m}_mm"] = float(v.mean()) if len(v) else None
        entry[f"{m}_ci95"] = _interval(v, rng) if len(v) else None
        if m in side:
            entry[f"{m}_n_trials"] = len(v)
    return entry, used


def _margin(used: list[dict[str, Any]], entry: dict[str, Any], fused: str, rng: np.random.Generator) -> dict:
    """How far ``fused`` is below the better single sensor on the means (``margin_mm``, > 0: below), with a paired
    95 % bootstrap interval over the trials (each trial's own difference, so what the stances share cancels):
    whether a goal met on the means is more than the draw of stances."""
    if not used:
        return {"margin_mm": None, "margin_ci95": None, "margin_vs": None}
    better = min(("stereo", "od_fusion"), key=lambda m: entry[f"{m}_mm"])
    d = np.array([p[f"{better}_mm"] - p[f"{fused}_mm"] for p in used], float)
    return {"margin_mm": float(d.mean()), "margin_ci95": _interval(d, rng), "margin_vs": better}


def _nees(used: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean NEES over the trials of each source with a covariance, and the 95 % band of an honest mean of 2-D NEES
    over that many independent trials, ``chi2(2 n) / n`` (Bar-Shalom's test over n runs: the ticks of one trial
    share its stance and set-up, so a trial counts once)."""
    from scipy.stats import chi2

    out: dict[str, Any] = {}
    for m in ("stereo", "od_fusion", "map"):
        v = [p[f"{m}_nees"] for p in used if p.get(f"{m}_nees") is not None]
        out[f"{m}_nees"] = float(np.mean(v)) if v else None
    n = len(used)
    out["nees_band95"] = [float(chi2.ppf(0.025, 2 * n) / n), float(chi2.ppf(0.975, 2 * n) / n)] if n else None
    return out


def summarise_trials(trials: list[dict], stance_sd_deg: float) -> dict:
    """Means over trials (each trial's own mean, so every trial counts once) with 95 % bootstrap intervals."""
    rng = np.random.default_rng(12345)
    ranges: dict[str, dict[str, Any]] = {}
    for name in ("close", "medium", "long"):
        entry, used = _means([t["ranges"][name] for t in trials], RANGE_METHODS, rng)
        entry["map_wins"] = sum(1 for p in used if p["map_mm"] < min(p["stereo_mm"], p["od_fusion_mm"]))
        entry.update(_margin(used, entry, "map", rng))
        entry.update(_nees(used))
        ranges[name] = entry
    occlusion, used = _means([t["occlusion"] for t in trials], OCCLUSION_METHODS, rng)
    occlusion["weighted_wins"] = sum(1 for p in used if p["weighted_mm"] <= min(p["stereo_mm"], p["od_fusion_mm"]))
    occlusion.update(_margin(used, occlusion, "weighted", rng))
    goals: dict[str, bool] = {}
    for name, e in ranges.items():
        if e["n_trials"]:
            goals[f"map_below_both_{name}"] = bool(e["map_mm"] < min(e["stereo_mm"], e["od_fusion_mm"]))
    if occlusion["n_trials"]:
        goals["weighted_at_or_below_better_single"] = bool(
            occlusion["weighted_mm"] <= min(occlusion["stereo_mm"], occlusion["od_fusion_mm"]) + 1e-9)
    per_trial = [
        {
            "trial": t["trial"],
            "seed": t["seed"],
            "pause_turn_deg": t["pause_turn_deg"],
            "ranges": {n: {k: t["ranges"][n][k] for k in ("n", *(f"{m}_mm" for m in RANGE_METHODS))}
                       for n in ("close", "medium", "long")},
            "occlusion": {k: t["occlusion"][k] for k in ("n", *(f"{m}_mm" for m in OCCLUSION_METHODS))},
            **({"profile": t["profile"]} if "profile" in t else {}),
        }
        for t in trials
    ]
    return {"ranges": ranges, "occlusion": occlusion, "goals": goals,
            "trials": {"n": len(trials), "stance_sd_deg": stance_sd_deg, "per_trial": per_trial}}


def run_trials(n: int, stance_sd_deg: float = DEFAULT_STANCE_SD_DEG, jobs: int | None = None,
               max_ticks: int | None = None, settings=None, progress: bool = True, first: int = 0) -> dict:
    """Trials ``first`` to ``first + n - 1`` of the TMF scenario, summarised (:func:`summarise_trials`);
    ``settings``: the experiment's :class:`experiments.tmf.experiment.TmfSettings` (default ``TmfSettings()``)."""
    from experiments.tmf.experiment import DEFAULT_SETTINGS, TmfSettings

    settings = DEFAULT_SETTINGS if settings is None else settings
    if not isinstance(settings, TmfSettings):
        raise TypeError(f"settings must be a TmfSettings, got {type(settings).__name__}")
    if n < 1:
        raise ValueError(f"trials must be at least 1, got {n}")
    if first < 0:
        raise ValueError(f"the first trial must be >= 0, got {first}")
    if not (stance_sd_deg >= 0.0 and np.isfinite(stance_sd_deg)):
        raise ValueError(f"stance_sd_deg must be a finite angle >= 0, got {stance_sd_deg}")
    t0 = time.perf_counter()
    trials = map_trials(_one_trial, range(first, first + n), (stance_sd_deg, max_ticks, settings), jobs, progress)
    out = summarise_trials(trials, stance_sd_deg)
    out["trials"]["first"] = first
    out["wall_s"] = time.perf_counter() - t0
    out["ticks"] = trials[0]["ticks"]
    return out


def map_trials(fn, ks, args: tuple, jobs: int | None = None, progress: bool = True) -> list:
    """``[fn(k, *args) for k in ks]``, in ``jobs`` spawned processes (default: up to 2), in the order of ``ks``."""
    if jobs is not None and jobs < 1:
        raise ValueError(f"jobs must be at least 1 (--jobs J), got {jobs}")
    ks = list(ks)
    jobs = min(len(ks), jobs if jobs is not None else min(2, os.cpu_count() or 1))
    t0 = time.perf_counter()
    results: dict[int, Any] = {}
    if jobs <= 1:
        for k in ks:
            results[k] = fn(k, *args)
            _report(progress, len(results), len(ks), t0)
    else:
        ctx = multiprocessing.get_context("spawn")  # a fresh interpreter per worker: no forked onnxruntime state
        with cf.ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = {pool.submit(fn, k, *args): k for k in ks}
            for f in cf.as_completed(futures):
                results[futures[f]] = f.result()
                _report(progress, len(results), len(ks), t0)
    if progress:
        print(file=sys.stderr)
    return [results[k] for k in ks]


def _report(progress: bool, done: int, n: int, t0: float) -> None:
    if progress:
        print(f"\rtmf: trial {done}/{n} done ({time.perf_counter() - t0:.0f} s)", end="", file=sys.stderr, flush=True)


def _ci(e: dict, m: str) -> str:
    v, ci = e.get(f"{m}_mm"), e.get(f"{m}_ci95")
    if v is None:
        return f"{'n/a':>22s}"
    nd = 2 if v < 10.0 else 1  # sub-millimetre differences matter where the errors are a few millimetres
    return f"{v:6.{nd}f} [{ci[0]:6.{nd}f},{ci[1]:6.{nd}f}]"


def _margin_text(e: dict) -> str:
    if e.get("margin_mm") is None:
        return ""
    lo, hi = e["margin_ci95"]
    vs = "stereo" if e["margin_vs"] == "stereo" else "O-D fusion"
    return f", {e['margin_mm']:+.3f} mm below {vs} [{lo:+.3f}, {hi:+.3f}]"


def format_trials(out: dict) -> str:
    tr = out["trials"]
    lines = [
        f"TMF over {tr['n']} drawn stances (trials {tr.get('first', 0)}-{tr.get('first', 0) + tr['n'] - 1}; turn at "
        f"each pause ~ N(0, {tr['stance_sd_deg']:g} deg), seed moved on): "
        "mean over trials of |distance error| (mm) [95 % bootstrap interval]",
        f"{'range':8s} {'trials':>6s} | {'paper stereo':>22s} | {'stereo':>22s} | {'O-D fusion':>22s} | "
        f"{'average':>22s} | {'MAP':>22s} | MAP below both (stereo, O-D fusion)",
    ]
    for name in ("close", "medium", "long"):
        e = out["ranges"][name]
        lines.append(f"{name:8s} {e['n_trials']:6d} | " + " | ".join(_ci(e, m) for m in RANGE_METHODS)
                     + f" | {e['map_wins']}/{e['n_trials']} trials" + _margin_text(e))
    fewer = [f"{name} {e['stereo_features_n_trials']}/{e['n_trials']}" for name, e in out["ranges"].items()
             if e.get("stereo_features_n_trials", e["n_trials"]) < e["n_trials"]]
    if fewer:
        lines.append("paper stereo over fewer trials (a person showing it too few features in the others): "
                     + ", ".join(fewer))
    o = out["occlusion"]
    lines += [
        "",
        f"occlusion ({o['n_trials']} trials): " + ", ".join(
            f"{label} {_ci(o, m).strip()}" for label, m in (("paper stereo", "stereo_features"), ("stereo", "stereo"),
                                                             ("O-D fusion", "od_fusion"),
                                                             ("weighted", "weighted"),
                                                             ("eq. 6 only", "weighted_eq6")))
        + f"; weighted at or below both in {o['weighted_wins']}/{o['n_trials']} trials" + _margin_text(o),
        "",
        "goals (on the means over trials): "
        + (", ".join(f"{k}={'met' if v else 'MISSED'}" for k, v in out["goals"].items()) or "n/a"),
    ]
    return "\n".join(lines)
