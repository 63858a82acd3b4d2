"""``target-tracker rig validate FILE...`` and ``target-tracker run --rig FILE``: the mission on a real rig.

Kept out of ``app.cli`` so the command line imports cv2's capture code only when a rig is used.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from app import strict_json


def add_run_arguments(run: argparse.ArgumentParser) -> None:
    run.add_argument("--rig", type=Path, metavar="FILE", help="run on a real rig's cameras (no SCENARIO then)")
    run.add_argument("--dry-run", action="store_true",
                     help="with --rig: commands are computed and logged, nothing is sent to the drive")


def add_arguments(rig: argparse.ArgumentParser) -> None:
    sub = rig.add_subparsers(dest="action", required=True, metavar="ACTION")
    val = sub.add_parser("validate", help="check rig files; one line per problem, exit status 2 if any")
    val.add_argument("files", nargs="+", type=Path, help="rig TOML files")


def validate(files: Sequence[Path]) -> int:
    """``FILE: key: problem`` lines, or ``FILE: ok``; 2 if any file has a problem."""
    from app.rig import rig_problems

    bad = 0
    for f in files:
        found = rig_problems(f)
        bad += bool(found)
        for line in found or ["ok"]:
            print(f"{f}: {line}")
    return 2 if bad else 0


def run(args: argparse.Namespace) -> int:
    if args.action == "validate":
        return validate(args.files)
    return 1


def run_rig(args: argparse.Namespace) -> dict[str, Any] | int:
    """The mission on the rig's cameras, its drive the rig's sink (``--dry-run`` forces ``null``).

    With a ``[ros2]`` table one ROS 2 node carries the drive (``sink = "ros2"``), the odometry, ``ros2_image``
    cameras, the target's pose and the status line. Returns the report, or 2 after printing the problems of a
    rig, config, camera or ROS 2 graph that cannot run.
    """
    from app.config import ConfigError, _read
    from app.mission_loop import run_robots
    from app.record_options import RecorderError, observers
    from app.rig import load_rig
    from app.rig_source import open_rig
    from app.robot_io import FlatOutClock, NullSink, RealtimeClock
    from app.sources.base import SourceError
    from perception.detectors.base import DetectorError

    if args.scenario is not None:
        print(f"run: give a SCENARIO or --rig, not both ({args.scenario!r} and {args.rig})", file=sys.stderr)
        return 2
    link = None
    try:
        # a --config file goes over the rig's [mission], checked with it
        rig = load_rig(args.rig, _read(args.config) if args.config else None)
        link = open_ros2(rig)
        drive = NullSink() if args.dry_run or rig.drive.sink == "null" else ros2_sink(link)
        source, sink = open_rig(rig, drive, link)
        watchers = observers(args) + ([announcer(link, rig, source, drive)] if link is not None else [])
        clock = RealtimeClock(rig.rate_hz) if args.realtime else FlatOutClock()
        try:
            # the loop writes the report on every exit (Ctrl-C, SIGTERM, an error); it is rewritten below with the
            # sources' own counts when the run ends normally
            out = run_robots(source, sink, rig.mission, clock=clock, max_ticks=args.max_ticks, trace=args.trace,
                             report=args.report, progress=not args.quiet, observers=watchers)
        finally:
            source.close()
            sink.close()
    except (ConfigError, SourceError, DetectorError, RecorderError, Ros2Unavailable) as exc:
        for line in getattr(exc, "problems", None) or [str(exc)]:
            print(f"{getattr(exc, 'source', 'error')}: {line}" if hasattr(exc, "problems") else line,
                  file=sys.stderr)
        return 2
    finally:
        if link is not None:
            link.close()  # after the loop's last zero command
    out["read_failures"] = source.read_failures  # skipped frames by camera (the tree counts them too)
    out["source_ended"] = source.ended
    if args.report:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(strict_json.dumps(out, indent=2) + "\n")
    if source.ended:
        print(f"{rig.name}: source ended: {source.ended}", file=sys.stderr)
    return out


class Ros2Unavailable(RuntimeError):
    """The rig is on ROS 2 and its node cannot start: the extra is not installed, or no router answers."""


def open_ros2(rig: Any) -> Any:
    """The rig's Ros2Link, or None without [ros2]; Ros2Unavailable with one line saying why not."""
    if rig.ros2 is None:
        return None
    try:
        from app.ros2.bridge import Ros2Error, Ros2Link
    except ImportError as exc:
        raise Ros2Unavailable(f"ros2: the rig is on ROS 2 but the ros2 extra is not installed ({exc.name}): "
                              "pip install 'target-tracker[ros2]'") from None
    try:
        return Ros2Link(rig.ros2)
    except (Ros2Error, ValueError) as exc:
        raise Ros2Unavailable(f"ros2: {exc}") from None


def ros2_sink(link: Any) -> Any:
    from app.ros2.bridge import Ros2CommandSink

    assert link is not None  # a ros2 sink implies [ros2] (app.rig)
    return Ros2CommandSink(link)


def announcer(link: Any, rig: Any, source: Any, drive: Any) -> Any:
    """The target's pose and the status line, in the odometry's frame (the robot's own, else ``odom``)."""
    from app.ros2.bridge import Ros2Announcer, Ros2CommandSink

    return Ros2Announcer(link, rig.robot, frame_id=lambda: getattr(source.odometry, "frame_id", "odom"),
                         sink=drive if isinstance(drive, Ros2CommandSink) else None)
