"""``target-tracker plot TRACE --out run.png``: a picture of a run without any viewer.

    target-tracker plot runs/square/trace.jsonl --out runs/square/run.png            # scenario from report.json
    target-tracker plot runs/x/trace.jsonl --out x.png --scenario hide_and_seek --robot tracker

The scenario (its walls and obstacles are drawn from the scenario file) comes from ``--scenario``, else from
the trace itself (each robot's first line names its ``source``), else from the ``report.json`` written beside
the trace (``report["scenario"]``, a shipped scenario's name). The drawing is app/viz/plot_run.py.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from app.trace_file import TraceError, read_trace
from sim_fixtures.scenario import Scenario, ScenarioError, load_scenario

IMAGE_EXTS = (".png", ".jpg", ".jpeg")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trace", type=Path, metavar="TRACE", help="a trace written by `run --trace`")
    parser.add_argument("--out", type=Path, required=True, metavar="FILE.png", help="the picture (.png or .jpg)")
    parser.add_argument("--scenario", metavar="S", help="scenario file or shipped name (default: from the "
                        "report.json beside the trace)")
    parser.add_argument("--robot", metavar="NAME", help="which robot (default: the first in the trace)")
    parser.add_argument("--width", type=int, default=1000, metavar="PX", help="picture width in pixels (default 1000)")


def scenario_for(trace: Path, name: str | None, lines: list[dict] | None = None) -> Scenario:
    """``--scenario`` if given, else the one the trace names (its first line's ``source``: a scenario file, a
    shipped name or a recording folder), else the one the report beside the trace names; ScenarioError if none
    works."""
    if name is not None:
        return load_scenario(name)
    source = next((ln["source"] for ln in lines or () if isinstance(ln.get("source"), str)), None)
    if source:
        from_trace = _scenario_from_source(source)
        if from_trace is not None:
            return from_trace
    report = trace.parent / "report.json"
    if not report.exists():
        raise ScenarioError([f"cannot tell which scenario {trace} ran (no report.json beside it): "
                             "pass --scenario NAME_OR_FILE"], "plot")
    try:
        named = json.loads(report.read_text())["scenario"]
    except (json.JSONDecodeError, KeyError, TypeError, OSError):
        raise ScenarioError([f"{report} does not name the scenario ('scenario' key): pass --scenario NAME_OR_FILE"],
                            "plot") from None
    try:
        return load_scenario(str(named))
    except ScenarioError as exc:
        raise ScenarioError([f"{report} names scenario {named!r}, which cannot be loaded ({exc.problems[0]}): "
                             "pass --scenario NAME_OR_FILE"], "plot") from None


def _scenario_from_source(source: str) -> Scenario | None:
    """The scenario a trace's ``source`` names, or None when it is not one this machine has (a rig file, a path
    relative to another folder)."""
    path = Path(source)
    try:
        if path.is_dir():
            from sim_fixtures.recording import RecordingError, open_stream
            from sim_fixtures.scenario import scenario_from_dict

            try:
                return scenario_from_dict(open_stream(path).scenario_raw, source)
            except RecordingError:
                return None
        return load_scenario(source)
    except ScenarioError:
        return None


def run(args: argparse.Namespace) -> int:
    import cv2  # only here: the CLI's start-up stays light

    from app.viz.plot_run import draw_run

    if args.out.suffix.lower() not in IMAGE_EXTS:
        print(f"plot: --out {args.out}: the picture must end in {', '.join(IMAGE_EXTS)}", file=sys.stderr)
        return 2
    try:
        trace = read_trace(args.trace)
        robot = args.robot or trace.robots[0]
        lines = trace.for_robot(robot)
        scenario = scenario_for(args.trace, args.scenario, trace.lines)
        image = draw_run(lines, scenario, width=args.width)
    except TraceError as exc:
        print(f"plot: {exc}", file=sys.stderr)
        return 2
    except ScenarioError as exc:
        for line in exc.problems:
            print(f"{exc.source}: {line}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"plot: {exc}", file=sys.stderr)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(args.out), image):
        print(f"plot: could not write {args.out}", file=sys.stderr)
        return 1
    note = trace.broken_note()
    if note:
        print(f"plot: {note}", file=sys.stderr)
    others = [r for r in trace.robots if r != robot]
    extra = f" (also in the trace: {', '.join(others)}; pick one with --robot)" if others else ""
    print(f"wrote {args.out}: {robot}, {len(lines)} ticks, {image.shape[1]}x{image.shape[0]}{extra}")
    return 0
