"""The ``run`` command's recording options (``--record``, ``--serve``, ``--record-images``, ``--record-every``)
and the recorder they make. Importing this does not import rerun; making a recorder does."""

from __future__ import annotations

import argparse
import sys
from typing import Any


class RecorderError(ValueError):
    """A recording that cannot be made (bad options, unreachable viewer, unwritable file): one clear line."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("recording (rerun)")
    g.add_argument("--record", type=_rrd_path, metavar="FILE.rrd",
                   help="write a rerun recording: cameras and boxes, the world, the tree, plots and log")
    g.add_argument("--serve", nargs="?", const="", default=None, metavar="ADDR",
                   help="stream to a rerun viewer instead of (or as well as) a file: with no ADDR serve on port "
                        "9876 (view with `rerun --connect rerun+http://HOST:9876/proxy`); with ADDR (HOST:PORT or "
                        "a rerun+http:// URL) connect to a viewer there")
    g.add_argument("--record-images", choices=("jpeg", "raw"), default="jpeg",
                   help="camera images in the recording: jpeg (default) or raw pixels (about 15 times larger)")
    g.add_argument("--record-every", type=int, default=None, metavar="N",
                   help="log camera images every N ticks (default 2: 7.5 Hz at 15 Hz); boxes, poses and the tree "
                        "are logged every tick")
    g.add_argument("--record-quality", type=int, default=None, metavar="Q", help="JPEG quality 1-100 (default 75)")


def _rrd_path(text: str) -> Any:
    from pathlib import Path

    p = Path(text)
    if p.suffix != ".rrd":
        raise argparse.ArgumentTypeError(f"{text}: a rerun recording must end in .rrd")
    return p


def observers(args: argparse.Namespace) -> list[Any]:
    """The recorder the options ask for (an empty list without --record or --serve); raises RecorderError."""
    if getattr(args, "record", None) is None and getattr(args, "serve", None) is None:
        return []
    if args.record_every is not None and args.record_every < 1:
        raise RecorderError(f"--record-every must be at least 1, not {args.record_every}")
    if args.record_quality is not None and not 1 <= args.record_quality <= 100:
        raise RecorderError(f"--record-quality must be 1-100, not {args.record_quality}")
    from app.rerun_recorder import RecorderOptions, RerunRecorder

    extra = {k: v for k, v in (("image_every", args.record_every), ("jpeg_quality", args.record_quality))
             if v is not None}
    options = RecorderOptions(path=args.record, serve=args.serve, image_format=args.record_images, **extra)
    if options.serve == "":
        print(f"serving the recording on port {options.grpc_port}: "
              f"rerun --connect rerun+http://<this host>:{options.grpc_port}/proxy", file=sys.stderr)
    return [RerunRecorder(options)]
