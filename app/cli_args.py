"""Argument types and checks shared by the commands: what a user typed is refused before anything runs, in one
line naming the option, instead of a traceback after the run (a report path that is a folder, say)."""

from __future__ import annotations

import argparse
from pathlib import Path


def positive_int(text: str) -> int:
    """An ``argparse`` type: a whole number of at least 1 (``--max-ticks 0`` would run nothing, silently)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, not {value}")
    return value


def output_problems(**paths: Path | None) -> list[str]:
    """One line per output file that cannot be written where it is asked for: its folder is missing or is not a
    folder, or the path itself is a folder. Keys are option names without dashes (``trace``, ``report``)."""
    found = []
    for option, path in paths.items():
        if path is None:
            continue
        flag = "--" + option.replace("_", "-")
        p = Path(path)
        parent = p.parent if str(p.parent) else Path(".")
        if p.is_dir():
            found.append(f"{flag} {p}: is a folder; name a file in it")
        elif not parent.exists():
            found.append(f"{flag} {p}: folder {parent} does not exist")
        elif not parent.is_dir():
            found.append(f"{flag} {p}: {parent} is not a folder")
    return found
