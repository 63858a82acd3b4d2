"""The command line of the TMF experiment: ``target-tracker experiment tmf ...`` (``app/cli.py`` imports this module
only for that command) or ``python -m experiments.tmf``.

Building the parser imports nothing but argparse; :func:`run` imports the experiment
(:mod:`experiments.tmf.experiment`, with :mod:`experiments.tmf.trials` and :mod:`experiments.tmf.calibrate` where
asked for). Each option that changes a method maps to a field of :class:`experiments.tmf.experiment.TmfSettings`
(``--od-right``: ``use_od_right``); the rest of the settings are the defaults.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys

from app import strict_json
from app.cli_args import positive_int


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of the tables")
    parser.add_argument("--max-ticks", type=positive_int, metavar="N", help="stop after N ticks")
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.add_argument(
        "--od-right",
        action="store_true",
        help="MAP also fuses the O-D ray with the ir_right ray (correlated with the O-D fusion)",
    )
    parser.add_argument(
        "--trials",
        type=int,
        metavar="N",
        help="run N drawn stances (the person turned at every pause, the seed moved on) and compare means over "
        "trials with 95%% intervals instead of the one scenario as written",
    )
    parser.add_argument(
        "--stance-sd-deg",
        type=float,
        default=15.0,
        metavar="DEG",
        help="with --trials: standard deviation of the turn at each pause (default 15)",
    )
    parser.add_argument(
        "--first-trial",
        type=int,
        default=0,
        metavar="K",
        help="with --trials: draw trials K to K+N-1 (default 0; other K give fresh stances to check a result on)",
    )
    parser.add_argument(
        "--calibrate",
        action="store_true",
        help="fit the estimators' noise models (NoiseModel) against the truth on calibration stances 1000-1015 "
        "and print them, with the NEES before and after",
    )
    parser.add_argument(
        "--jobs", type=int, metavar="J", help="with --trials or --calibrate: worker processes (default: up to 2)"
    )
    parser.add_argument("--plot", metavar="PNG", help="with --trials: write a picture of every trial's errors")
    parser.add_argument(
        "--profile",
        choices=("ideal", "realistic"),
        help="the sensor profile (default: the scenario's [tmf] profile, else ideal): realistic adds the lab's "
        "calibration, surveyed robot poses, time skew, non-cylinder bodies and the thermal optics",
    )
    parser.add_argument(
        "--sources",
        metavar="LIST",
        help="with --profile realistic: only these error sources, comma-separated (calibration, pose, skew, body, "
        "optics; default all)",
    )
    parser.add_argument("--pause-s", type=float, metavar="S",
                        help="the person's pauses in seconds (default: the scenario's, 5 s; 1 s is a fifth of the "
                        "static ticks)")


def run(args: argparse.Namespace) -> int:
    from experiments.tmf.experiment import PAPER, TmfSettings, format_tables, run_experiment

    max_ticks = getattr(args, "max_ticks", None)
    if max_ticks is not None and max_ticks < 1:
        print("--max-ticks must be at least 1", file=sys.stderr)
        return 2
    progress = not getattr(args, "quiet", False)
    settings = dataclasses.replace(TmfSettings(), use_od_right=bool(getattr(args, "od_right", False)))
    try:
        settings = _profile(args, settings)
    except ValueError as exc:
        print(exc, file=sys.stderr)
        return 2
    trials = getattr(args, "trials", None)
    if trials is None and getattr(args, "plot", None):
        print("--plot needs --trials", file=sys.stderr)
        return 2
    if getattr(args, "calibrate", False):
        if trials is not None:
            print("--calibrate draws its own stances: leave out --trials", file=sys.stderr)
            return 2
        from experiments.tmf.calibrate import calibrate, format_calibration

        try:
            cal = calibrate(jobs=getattr(args, "jobs", None), progress=progress, settings=settings)
        except ValueError as exc:  # map_trials checks --jobs before any stance starts
            print(f"--calibrate: {exc}", file=sys.stderr)
            return 2
        print(strict_json.dumps(cal) if getattr(args, "json", False) else format_calibration(cal))
        return 0
    if trials is not None:
        from experiments.tmf.trials import format_trials, run_trials

        plot = getattr(args, "plot", None)
        if plot and not plot.lower().endswith((".png", ".jpg", ".jpeg")):
            print(f"--plot {plot}: expected a .png or .jpg file", file=sys.stderr)
            return 2
        sd, jobs = getattr(args, "stance_sd_deg", 15.0), getattr(args, "jobs", None)
        try:
            out = run_trials(trials, sd, jobs=jobs, max_ticks=max_ticks, settings=settings, progress=progress,
                             first=getattr(args, "first_trial", 0))
        except ValueError as exc:  # the arguments are checked before any trial starts
            print(f"--trials: {exc}", file=sys.stderr)
            return 2
        out["paper"] = PAPER
        if plot:
            from experiments.tmf.plot_trials import write_trials_plot

            try:
                write_trials_plot(out, plot)
            except OSError as exc:
                print(exc, file=sys.stderr)
                return 1
            print(f"wrote {plot}", file=sys.stderr)
        print(strict_json.dumps(out) if getattr(args, "json", False) else format_trials(out))
        return 0
    out = run_experiment(max_ticks=max_ticks, progress=progress, settings=settings)
    if getattr(args, "json", False):
        print(strict_json.dumps(out))
    else:
        print(format_tables(out))
    return 0


def _profile(args: argparse.Namespace, settings):
    """``settings`` in the profile asked for (``--profile``, else the scenario's ``[tmf] profile``), with
    ``--sources`` and ``--pause-s``; a bad value raises ValueError naming the option or key."""
    from experiments.tmf.experiment import profile_settings
    from experiments.tmf.realistic import parse_sources, scenario_profile
    from sim_fixtures.scenario import load_scenario

    profile = getattr(args, "profile", None)
    if profile is None:
        profile = scenario_profile(load_scenario(settings.scenario))
    text = getattr(args, "sources", None)
    sources = None if text is None else parse_sources(text)
    pause = getattr(args, "pause_s", None)
    if pause is not None:
        import math

        if not (math.isfinite(pause) and pause > 0):
            raise ValueError(f"--pause-s must be a number of seconds > 0, got {pause}")
        settings = dataclasses.replace(settings, pause_s=float(pause))
    return profile_settings(profile, sources, settings)


def main(argv=None) -> int:
    from experiments.tmf import experiment

    p = argparse.ArgumentParser(prog="target-tracker experiment tmf", description=experiment.__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_arguments(p)
    return run(p.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
