"""The TMF experiment's long checks (``make experiment-tmf``): the runs whose figures the README's "Multi-robot thermal
fusion" section quotes, each printing them and checking the claims made about them.

    python -m experiments.tmf.checks scenario     # the scenario as written, all 400 ticks: Tables IV, V and VII
    python -m experiments.tmf.checks od-right     # the same with the third source, O-D ray x ir_right ray
    python -m experiments.tmf.checks stances      # 8 drawn stances, the static ranges
    python -m experiments.tmf.checks calibration  # the noise model's fit on the 16 calibration stances
    python -m experiments.tmf.checks trials [--n 24] [--first K] [--plot PNG]   # the README's trial tables
    python -m experiments.tmf.checks realistic-calibration   # the realistic profile's noise model's fit
    python -m experiments.tmf.checks realistic [--n 24]   # the realistic profile over drawn stances: issue 23's goals
    python -m experiments.tmf.checks sources [--n 8]      # each realistic error source alone: its share

The tests (``tests/test_experiment_tmf*.py``, ``tests/test_stance_trials.py``) run short versions: the scenario's
claims (:func:`scenario_claims`, :func:`od_right_claims`) on the scenario with 1 s pauses instead of 5 s
(:attr:`experiments.tmf.experiment.TmfSettings.pause_s`), and two stances instead of 8 or 16, held to their own
figures (two stances are too few for the claims over stances). These are the whole runs: a few minutes each on 2
cores, the trials about 13 min per 24 stances. Each claim prints one line (``ok`` or ``FAILED``); the command exits 1
when one fails.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Callable
from typing import Any

import numpy as np


class Claims:
    """The claims of one check: each one line, ``ok`` or ``FAILED``."""

    def __init__(self) -> None:
        self.failed: list[str] = []

    def __call__(self, ok: bool, text: str) -> None:
        print(f"{'ok' if ok else 'FAILED'}: {text}")
        if not ok:
            self.failed.append(text)


def check_scenario(claim: Claims, progress: bool = True) -> dict[str, Any]:
    """The scenario as written, all ticks (the README's first tables)."""
    from experiments.tmf.experiment import format_tables, run_experiment

    out = run_experiment(progress=progress)
    print(format_tables(out))
    scenario_claims(claim, out, min_ticks=40, min_occlusion=100)
    return out


def scenario_claims(claim: Callable[[bool, str], None], out: dict[str, Any], min_ticks: int,
                    min_occlusion: int) -> None:
    """The claims of :func:`check_scenario` on a run's result, with at least ``min_ticks`` per static range and
    ``min_occlusion`` occlusion ticks (the tests make them on the scenario with 1 s pauses, 90 ticks)."""
    long, medium, close = (out["ranges"][n] for n in ("long", "medium", "close"))
    for name, e in out["ranges"].items():
        claim(e["n"] >= min_ticks, f"{name}: {e['n']} ticks with both stereo and the O-D fusion (>= {min_ticks})")
        claim(e["map_mm"] <= max(e["stereo_mm"], e["od_fusion_mm"]) + 1e-9
              and e["average_mm"] <= max(e["stereo_mm"], e["od_fusion_mm"]) + 1e-9,
              f"{name}: MAP {e['map_mm']:.3f} mm and the average {e['average_mm']:.3f} no worse than the worse single "
              "sensor")
        claim(e["stereo_legs_fraction"] == 1.0 and e["stereo_mm"] < e["stereo_features_mm"],
              f"{name}: stereo is the legs' midpoint on every tick, {e['stereo_mm']:.2f} mm against the features' "
              f"{e['stereo_features_mm']:.2f} mm")
    for name, e in (("long", long), ("medium", medium)):
        claim(out["goals"][f"map_below_both_{name}"],
              f"{name}: MAP {e['map_mm']:.2f} mm below stereo {e['stereo_mm']:.2f} and the O-D fusion "
              f"{e['od_fusion_mm']:.2f}")
        claim(e["stereo_pos_mm"] < 0.5 * e["stereo_features_pos_mm"],
              f"{name}: stereo's position error {e['stereo_pos_mm']:.2f} mm under half the features' "
              f"{e['stereo_features_pos_mm']:.1f} (they sit on the near surfaces)")
        claim(e["od_fusion_nees"] < 7.8 and e["stereo_nees"] < 7.8 and e["map_nees"] < 2.0,
              f"{name}: NEES O-D fusion {e['od_fusion_nees']:.2f}, stereo {e['stereo_nees']:.2f} (< 7.8), MAP "
              f"{e['map_nees']:.2f} (< 2)")
    claim(long["od_fusion_mm"] < 2.0 and medium["od_fusion_mm"] < 8.0,
          f"the O-D fusion {long['od_fusion_mm']:.2f} mm at long range (< 2), {medium['od_fusion_mm']:.2f} at medium "
          "(< 8: the farther leg hides from the ring camera)")
    claim(close["od_fusion_mm"] < 1.0, f"close: the O-D fusion {close['od_fusion_mm']:.2f} mm (< 1)")
    claim(close["map_mm"] < close["od_fusion_mm"] and close["map_mm"] < close["average_mm"],
          f"close: MAP {close['map_mm']:.3f} mm below the O-D fusion and the average")
    claim(close["stereo_mm"] < 0.5 < close["stereo_features_mm"],
          f"close: stereo {close['stereo_mm']:.3f} mm below 0.5, the features' {close['stereo_features_mm']:.2f} above")
    claim(close["map_mm"] < close["stereo_mm"] + 0.1 and close["map_pos_mm"] < close["stereo_pos_mm"] + 0.1,
          f"close: MAP {close['map_mm']:.3f} mm within 0.1 mm of stereo {close['stereo_mm']:.3f} (the two err on the "
          "same side in this stance)")
    occ = out["occlusion"]
    claim(occ["n"] >= min_occlusion and occ["both"]["n"] >= min_occlusion,
          f"occlusion: {occ['n']} ticks, {occ['both']['n']} with both (>= {min_occlusion})")
    claim(occ["od_fusion_mm"] < 2.0, f"occlusion: the O-D fusion {occ['od_fusion_mm']:.2f} mm (< 2)")
    claim(occ["stereo_one_range_fraction"] > 0.3 and occ["stereo_mm"] < occ["stereo_features_mm"],
          f"occlusion: stereo places one leg by the widths on {100 * occ['stereo_one_range_fraction']:.0f} % of its "
          f"ticks (> 30 %), {occ['stereo_mm']:.2f} mm against the features' {occ['stereo_features_mm']:.2f}")
    claim(occ["weighted_eq6_mm"] < occ["stereo_mm"], f"occlusion: eq. 6 alone {occ['weighted_eq6_mm']:.2f} mm below "
          "stereo")
    claim(occ["weighted_mm"] <= occ["od_fusion_mm"] and occ["weighted_mm"] < occ["weighted_eq6_mm"]
          and out["goals"]["weighted_at_or_below_better_single"],
          f"occlusion: weighted {occ['weighted_mm']:.2f} mm at or below the O-D fusion {occ['od_fusion_mm']:.2f} and "
          f"below eq. 6 alone {occ['weighted_eq6_mm']:.2f}")
    claim(occ["avg_features_stereo"] < occ["avg_features_od"] and occ["mean_w_od"] > 0.6
          and occ["mean_w_od_map"] > occ["mean_w_od"],
          f"occlusion: stereo sees fewer features ({occ['avg_features_stereo']:.1f} against "
          f"{occ['avg_features_od']:.1f}), w_OD {occ['mean_w_od']:.2f} (> 0.6), times the MAP share "
          f"{occ['mean_w_od_map']:.2f}")


def check_od_right(claim: Claims, progress: bool = True) -> dict[str, Any]:
    """The third source (O-D ray x ir_right ray, merged with the O-D fusion by covariance intersection): MAP uses it
    at every range and beats both single sensors at long range only (README: 4.5 / 3.2 / 0.98 mm)."""
    from experiments.tmf.experiment import TmfSettings, format_tables, run_experiment

    out = run_experiment(progress=progress, settings=dataclasses.replace(TmfSettings(), use_od_right=True))
    print(format_tables(out))
    od_right_claims(claim, out, ("close", "medium", "long"))
    return out


def od_right_claims(claim: Callable[[bool, str], None], out: dict[str, Any], ranges: tuple[str, ...]) -> None:
    """The claims of :func:`check_od_right` on a run with the third source that reached ``ranges``."""
    for name, e in ((n, out["ranges"][n]) for n in ranges):
        claim(e["map_uses_od_right"] > 0, f"{name}: MAP fuses the O-D x ir_right source on {e['map_uses_od_right']} "
              "ticks")
    e = out["ranges"]["long"]
    claim(out["goals"]["map_below_both_long"] and e["map_mm"] < min(e["stereo_mm"], e["od_fusion_mm"]),
          f"long: MAP {e['map_mm']:.2f} mm below stereo {e['stereo_mm']:.2f} and the O-D fusion "
          f"{e['od_fusion_mm']:.2f}")


def check_stances(claim: Claims, progress: bool = True, n: int = 8) -> dict[str, Any]:
    """Over ``n`` drawn stances, the static ranges (170 ticks): stereo from the legs' midpoint is over ten times better
    than the features' median, MAP beats the O-D fusion and the average everywhere and both sensors at medium and long
    range; at close range it stays within a tenth of the O-D fusion's error of stereo."""
    from experiments.tmf.trials import format_trials, run_trials

    out = run_trials(n, max_ticks=170, progress=progress)
    print(format_trials(out))
    stance_claims(claim, out, min_trials=n - 1)
    return out


def stance_claims(claim: Callable[[bool, str], None], out: dict[str, Any], min_trials: int) -> None:
    """The claims of :func:`check_stances` on a summary of trials (the tests make them on two short stances)."""
    for name in ("medium", "long"):
        claim(out["goals"][f"map_below_both_{name}"], f"{name}: MAP below both sensors on the means")
    for name in ("close", "medium", "long"):
        e = out["ranges"][name]
        claim(e["n_trials"] >= min_trials, f"{name}: {e['n_trials']} trials (>= {min_trials})")
        claim(e["stereo_mm"] < 0.1 * e["stereo_features_mm"],
              f"{name}: stereo {e['stereo_mm']:.2f} mm under a tenth of the features' {e['stereo_features_mm']:.1f}")
        claim(e["map_mm"] < e["od_fusion_mm"] and e["map_mm"] < e["average_mm"],
              f"{name}: MAP {e['map_mm']:.2f} mm below the O-D fusion {e['od_fusion_mm']:.2f} and the average "
              f"{e['average_mm']:.2f}")
    c = out["ranges"]["close"]
    claim(c["stereo_mm"] < c["od_fusion_mm"] and c["map_mm"] - c["stereo_mm"] < 0.1 * c["od_fusion_mm"],
          f"close: stereo {c['stereo_mm']:.3f} mm below the O-D fusion {c['od_fusion_mm']:.3f}, MAP {c['map_mm']:.3f} "
          "within a tenth of the O-D fusion's error of it")


def check_calibration(claim: Claims, progress: bool = True) -> dict[str, Any]:
    """The committed :class:`experiments.tmf.experiment.NoiseModel` is what ``--calibrate`` fits (deterministic) on
    the 16 calibration stances, and the fitted covariances are honest there (mean NEES 2)."""
    from experiments.tmf.calibrate import calibrate, format_calibration
    from experiments.tmf.experiment import NoiseModel

    out = calibrate(progress=progress)
    print(format_calibration(out))
    fit, committed = out["fit"], NoiseModel()
    tolerance = {"ray_sigma_px": 0.005, "ring_sigma_px": 0.005, "stereo_body_depth_m": 5e-5,
                 "stereo_body_lateral_m": 5e-5, "legs_disparity_px": 5e-4, "legs_column_px": 5e-4,
                 "legs_width_px": 5e-4}
    for name, tol in tolerance.items():
        claim(abs(fit[name] - getattr(committed, name)) <= tol,
              f"NoiseModel.{name} = {getattr(committed, name):g}, fitted {fit[name]:.5g} (within {tol:g})")
    for name in ("stereo_features", "stereo_legs"):
        claim(abs(out["mean_nees_fit"][name] - 2.0) <= 1e-3 and abs(out["mean_nees_current"][name] - 2.0) <= 0.04,
              f"{name}: mean NEES {out['mean_nees_current'][name]:.3f} with the committed model, "
              f"{out['mean_nees_fit'][name]:.3f} with the fit (2 when honest)")
    claim(1.0 < out["mean_nees_fit"]["od_fusion"] < 3.0,
          f"O-D fusion: mean NEES {out['mean_nees_fit']['od_fusion']:.2f} (reported, not fitted; between 1 and 3)")
    claim(out["n_ticks"] > 800 and all(r["n"] > 100 for r in out["ranges"].values()),
          f"{out['n_ticks']} calibration ticks (> 800), over 100 per range")
    claim(out["n_legs_ticks"] > 0.9 * out["n_ticks"], f"the legs found on {out['n_legs_ticks']} of them (> 90 %)")
    return out


def check_trials(claim: Claims, n: int = 24, first: int = 0, plot: str | None = None,
                 progress: bool = True) -> dict[str, Any]:
    """``experiment tmf --trials n --first-trial first``: all four goals met on the means, and MAP's margins at
    medium and long range clear of zero (the README's "Goals, honestly")."""
    from experiments.tmf.experiment import PAPER
    from experiments.tmf.trials import format_trials, run_trials

    out = run_trials(n, first=first, progress=progress)
    out["paper"] = PAPER
    if plot:
        from experiments.tmf.plot_trials import write_trials_plot

        write_trials_plot(out, plot)
        print(f"wrote {plot}", file=sys.stderr)
    print(format_trials(out))
    for goal, met in out["goals"].items():
        claim(met, f"{goal} on the means over trials {first}-{first + n - 1}")
    claim(len(out["goals"]) == 4, f"{len(out['goals'])} goals judged (4)")
    for name in ("medium", "long"):
        e = out["ranges"][name]
        claim(e["margin_ci95"] is not None and e["margin_ci95"][0] > 0.0,
              f"{name}: MAP's margin {e['margin_mm']:+.3f} mm, its 95 % interval clear of zero")
    return out


REALISTIC_PAUSE_S = 1.0  # the realistic runs' pauses: the same stances and walk, a fifth of the static ticks
FACTOR = 2.0  # each single sensor within a factor of two of the paper's figure at its range (issue 23)


def realistic_settings(sources: tuple[str, ...] | None = None, resolution: tuple[int, int] | None = None):
    """The realistic profile's settings (every source, or only ``sources``) with 1 s pauses; ``resolution``: the
    thermal cameras' (:attr:`experiments.tmf.realistic.ThermalOptics.resolution`, with the optics source)."""
    from experiments.tmf.experiment import profile_settings

    s = dataclasses.replace(profile_settings("realistic", sources), pause_s=REALISTIC_PAUSE_S)
    if resolution is not None:
        if s.realistic.optics is None:
            raise ValueError("--resolution needs the optics source")
        optics = dataclasses.replace(s.realistic.optics, resolution=resolution)
        s = dataclasses.replace(s, realistic=dataclasses.replace(s.realistic, optics=optics))
    return s


def paper_single(name: str) -> dict[str, float]:
    """The paper's stereo and O-D fusion errors (mm) at range ``name`` (Table IV)."""
    from experiments.tmf.experiment import PAPER

    row = PAPER["table_iv"][name]
    return {"stereo": row["stereo_mm"], "od_fusion": row["od_fusion_mm"]}


def realistic_claims(claim: Callable[[bool, str], None], out: dict[str, Any], band: bool = True) -> None:
    """Issue 23's goals on a realistic trials result: each single sensor within a factor of two of the paper (with
    ``band``), MAP below both with its paired margin clear of zero, the occlusion's weighted position at or below the
    better single sensor, and MAP's mean NEES inside its 95 % band."""
    for name in ("close", "medium", "long"):
        e = out["ranges"][name]
        if band:
            for m, paper in paper_single(name).items():
                v = e[f"{m}_mm"]
                claim(v is not None and paper / FACTOR <= v <= paper * FACTOR,
                      f"{name}: {m} {v:.1f} mm within a factor of {FACTOR:g} of the paper's {paper:.1f} mm "
                      f"({paper / FACTOR:.0f}-{paper * FACTOR:.0f})")
        lo = e["margin_ci95"][0] if e["margin_ci95"] else float("nan")
        claim(e["margin_mm"] is not None and e["margin_mm"] > 0 and lo > 0,
              f"{name}: MAP {e['map_mm']:.1f} mm, {e['margin_mm']:+.1f} mm below {e['margin_vs']} [95 % "
              f"{lo:+.1f}, {e['margin_ci95'][1]:+.1f}]")
        b = e["nees_band95"]
        claim(e["map_nees"] is not None and b[0] <= e["map_nees"] <= b[1],
              f"{name}: MAP mean NEES {e['map_nees']:.2f} inside its 95 % band [{b[0]:.2f}, {b[1]:.2f}] "
              f"(stereo {e['stereo_nees']:.2f}, O-D fusion {e['od_fusion_nees']:.2f})")
    o = out["occlusion"]
    if not o["n_trials"]:
        claim(False, "occlusion: no trial with an occlusion figure")
        return
    claim(o["weighted_mm"] <= min(o["stereo_mm"], o["od_fusion_mm"]) + 1e-9,
          f"occlusion: weighted {o['weighted_mm']:.1f} mm at or below the better of stereo {o['stereo_mm']:.1f} and "
          f"O-D fusion {o['od_fusion_mm']:.1f} (margin {o['margin_mm']:+.1f} [{o['margin_ci95'][0]:+.1f}, "
          f"{o['margin_ci95'][1]:+.1f}])")


def format_realistic(out: dict[str, Any]) -> str:
    """The realistic run beside the paper: per range stereo (legs), the paper's stereo (features), O-D, MAP."""
    from experiments.tmf.experiment import PAPER

    p4, p7 = PAPER["table_iv"], PAPER["table_vii"]
    lines = ["realistic profile vs the paper (mm): sim [95 %] / paper"]
    for name in ("close", "medium", "long"):
        e = out["ranges"][name]

        def ci(m: str, e: dict[str, Any] = e) -> str:
            v, c = e[f"{m}_mm"], e[f"{m}_ci95"]
            return "n/a" if v is None else f"{v:.1f} [{c[0]:.1f}, {c[1]:.1f}]"

        lines.append(f"{name:7s} stereo {ci('stereo')} / {p4[name]['stereo_mm']:.1f}; features {ci('stereo_features')}"
                     f"; O-D {ci('od_fusion')} / {p4[name]['od_fusion_mm']:.1f}; average {ci('average')} / "
                     f"{p7['average'].get(f'{name}_mm') or float('nan'):.1f}; MAP {ci('map')} / "
                     f"{p7['map'].get(f'{name}_mm') or float('nan'):.1f}; NEES MAP {e['map_nees']:.2f} "
                     f"band [{e['nees_band95'][0]:.2f}, {e['nees_band95'][1]:.2f}]")
    profs = [t["profile"] for t in out["trials"]["per_trial"] if "profile" in t]
    cal = [p["calibration"] for p in profs if "calibration" in p]
    if cal:
        keys = ("stereo_reprojection_px", "omni_reprojection_px", "stereo_rotation_err_deg", "baseline_err_mm")
        lines.append("lab calibration over the trials (mean |x|): " + ", ".join(
            f"{k} {np.mean([abs(c[k]) for c in cal]):.3f}" for k in keys))
    skews = [abs(p["time_skew_ms"]) for p in profs if p.get("time_skew_ms")]
    if skews:
        lines.append(f"time skew: mean |skew| {np.mean(skews):.1f} ms")
    return "\n".join(lines)


REALISTIC_CALIBRATION_TICKS = 90  # with 1 s pauses the three static ranges end by tick 50


def check_realistic_calibration(claim: Claims, progress: bool = True) -> dict[str, Any]:
    """The committed ``REALISTIC_NOISE`` is what ``--calibrate`` fits on calibration stances 1000-1015 in the
    realistic profile (1 s pauses), and the fitted covariances are honest there."""
    from experiments.tmf.calibrate import calibrate, format_calibration
    from experiments.tmf.experiment import REALISTIC_NOISE

    out = calibrate(jobs=1, progress=progress, settings=realistic_settings(), max_ticks=REALISTIC_CALIBRATION_TICKS)
    print(format_calibration(out))
    for name, fitted in out["fit"].items():
        if not hasattr(REALISTIC_NOISE, name):
            continue
        mine = getattr(REALISTIC_NOISE, name)
        claim(abs(fitted - mine) <= 0.01 * max(abs(mine), 1e-3),
              f"REALISTIC_NOISE.{name} = {mine:g}, fitted {fitted:.5g} (within 1 %)")
    for name in ("stereo_features", "stereo_legs", "od_fusion"):
        claim(1.5 < out["mean_nees_fit"][name] < 2.5,
              f"{name}: mean NEES {out['mean_nees_fit'][name]:.2f} with the fit")
    return out


def check_realistic(claim: Claims, n: int = 24, first: int = 0, progress: bool = True,
                    json_out: str | None = None, max_ticks: int | None = None, sources: tuple[str, ...] | None = None,
                    resolution: tuple[int, int] | None = None) -> dict[str, Any]:
    """``experiment tmf --profile realistic --trials n --pause-s 1``: issue 23's goals (:func:`realistic_claims`)."""
    from app import strict_json
    from experiments.tmf.trials import format_trials, run_trials

    out = run_trials(n, first=first, settings=realistic_settings(sources, resolution), jobs=1, progress=progress,
                     max_ticks=max_ticks)
    print(format_trials(out))
    print(format_realistic(out))
    if json_out:
        with open(json_out, "w", encoding="utf-8") as f:
            f.write(strict_json.dumps(out))
    realistic_claims(claim, out)
    return out


def check_sources(claim: Claims, n: int = 8, first: int = 0, progress: bool = True,
                  json_out: str | None = None, max_ticks: int | None = None) -> dict[str, Any]:
    """Each realistic error source on its own over trials ``first``.. ``first + n - 1`` (and the ideal profile):
    its share of the errors. Claims: every source alone keeps stereo and the O-D fusion below the paper's figures
    (no single source makes the whole error)."""
    from app import strict_json
    from experiments.tmf.experiment import profile_settings
    from experiments.tmf.realistic import SOURCES
    from experiments.tmf.trials import run_trials

    rows: dict[str, Any] = {}
    runs = [("ideal", dataclasses.replace(profile_settings("ideal"), pause_s=REALISTIC_PAUSE_S))]
    runs += [(src, realistic_settings((src,))) for src in SOURCES]
    for name, settings in runs:
        out = run_trials(n, first=first, settings=settings, jobs=1, progress=progress, max_ticks=max_ticks)
        rows[name] = {"ranges": out["ranges"], "occlusion": out["occlusion"], "wall_s": out["wall_s"]}
    print(format_sources(rows, n, first))
    if json_out:
        with open(json_out, "w", encoding="utf-8") as f:
            f.write(strict_json.dumps(rows))
    for name, r in rows.items():
        for rng in ("close", "medium", "long"):
            e = r["ranges"][rng]
            for m, paper in paper_single(rng).items():
                claim(e[f"{m}_mm"] is not None and e[f"{m}_mm"] < paper,
                      f"{name} alone, {rng}: {m} {e[f'{m}_mm']:.1f} mm below the paper's {paper:.1f}")
    return rows


def format_sources(rows: dict[str, Any], n: int, first: int) -> str:
    lines = [f"each error source alone, trials {first}-{first + n - 1}: mean |distance error| (mm) stereo / O-D "
             "fusion / MAP per range; occlusion stereo / O-D / weighted"]
    for name, r in rows.items():
        cells = []
        for rng in ("close", "medium", "long"):
            e = r["ranges"][rng]
            cells.append("/".join("n/a" if e[f"{m}_mm"] is None else f"{e[f'{m}_mm']:.1f}"
                                  for m in ("stereo", "od_fusion", "map")))
        o = r["occlusion"]
        occ = "/".join("n/a" if o[f"{m}_mm"] is None else f"{o[f'{m}_mm']:.1f}"
                       for m in ("stereo", "od_fusion", "weighted"))
        lines.append(f"{name:12s} " + " | ".join(cells) + f" | occ {occ}  ({r['wall_s']:.0f} s)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m experiments.tmf.checks", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("check", choices=("scenario", "od-right", "stances", "calibration", "trials", "realistic",
                                      "sources", "realistic-calibration"))
    p.add_argument("--n", type=int, default=24, help="trials: how many stances (default 24)")
    p.add_argument("--first", type=int, default=0, help="trials: the first trial (default 0)")
    p.add_argument("--plot", metavar="PNG", help="trials: write a picture of every trial's errors")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.add_argument("--json", metavar="FILE", help="realistic, sources: also write the result as JSON")
    p.add_argument("--sources", metavar="LIST", help="realistic: only these error sources (comma-separated)")
    p.add_argument("--resolution", metavar="WxH", help="realistic: the thermal cameras' resolution, e.g. 320x240")
    args = p.parse_args(argv)
    claim, progress = Claims(), not args.quiet
    if args.check == "trials":
        check_trials(claim, args.n, args.first, args.plot, progress)
    elif args.check == "realistic":
        from experiments.tmf.realistic import parse_sources

        try:
            sources = None if args.sources is None else parse_sources(args.sources)
            res = None if args.resolution is None else tuple(int(v) for v in args.resolution.lower().split("x"))
            if res is not None and len(res) != 2:
                raise ValueError(f"--resolution {args.resolution}: expected WxH")
        except ValueError as exc:
            print(exc, file=sys.stderr)
            return 2
        check_realistic(claim, args.n, args.first, progress, args.json, sources=sources, resolution=res)
    elif args.check == "sources":
        check_sources(claim, args.n, args.first, progress, args.json)
    else:
        {"scenario": check_scenario, "od-right": check_od_right, "stances": check_stances,
         "calibration": check_calibration, "realistic-calibration": check_realistic_calibration}[args.check](
            claim, progress)
    if claim.failed:
        print(f"{args.check}: {len(claim.failed)} claim(s) FAILED", file=sys.stderr)
        return 1
    print(f"{args.check}: every claim holds")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
