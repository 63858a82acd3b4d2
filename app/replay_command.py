"""``target-tracker replay TRACE``: a run told as text, tick by tick, from its trace file.

    target-tracker replay runs/square/trace.jsonl                      # one line per tick
    target-tracker replay runs/square/trace.jsonl --tree --from-tick 40 --to-tick 60
    target-tracker replay runs/hide_and_seek/trace.jsonl --tree --only-failures

Without ``--tree``: per tick the mode, the target's status and the source of its box, and the
estimate's error where the trace has ground truth. With ``--tree``: per tick a header line, then
the nodes whose status or feedback changed (the trace's ``tree`` field, see app/tree_log.py) as an
indented tree under their unchanged ancestors, each with a status symbol and its feedback message:
which guard failed, which recovery stage is running, why a track was refused.
``--only-failures`` keeps only the nodes that turned FAILURE this tick (and the ticks that have any).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from app.trace_file import TraceError, read_trace
from app.tree_log import apply_changes, depth_of, name_of

SYMBOLS = {"SUCCESS": "+", "FAILURE": "x", "RUNNING": "*", "INVALID": "-"}
LEGEND = "status: + SUCCESS, x FAILURE, * RUNNING, - INVALID (not ticked); = unchanged (an ancestor, for context)"
NO_TREE = ("{path}: the trace has no tree statuses (no 'tree' field in its lines): it was written by an older "
           "version; run the mission again with this version (target-tracker run SCENARIO --trace {path})")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("trace", type=Path, metavar="TRACE", help="a trace written by `run --trace`")
    parser.add_argument("--tree", action="store_true", help="show the tree's changed nodes tick by tick")
    parser.add_argument("--robot", metavar="NAME", help="only this robot (default: every robot in the trace)")
    parser.add_argument("--from-tick", type=int, metavar="A", help="first tick to show (inclusive)")
    parser.add_argument("--to-tick", type=int, metavar="B", help="last tick to show (inclusive)")
    parser.add_argument("--only-failures", action="store_true",
                        help="with --tree: only nodes that turned FAILURE, and only ticks that have one")


def _in_range(line: dict[str, Any], first: int | None, last: int | None) -> bool:
    tick = line.get("tick")
    if tick is None:
        return first is None and last is None
    return (first is None or tick >= first) and (last is None or tick <= last)


def _error(line: dict[str, Any]) -> str:
    gt, est = line.get("target_gt"), line.get("target_est")
    if gt is None:
        return ""
    return "  error  n/a (no estimate)" if est is None else f"  error {math.dist(est, gt):6.3f} m"


def header(line: dict[str, Any]) -> str:
    """One tick in one line: tick, time, robot, mode, target status and source, error against ground truth."""
    tick = line.get("tick")
    return (f"tick {'?' if tick is None else tick:>5}  t {line['t']:7.2f} s  {line['robot']}  "
            f"mode {line.get('mode') or '?':<20s} target {line.get('target_status') or '-':<11s} "
            f"source {line.get('target_source') or '-':<8s}{_error(line)}")


def summary_lines(lines: list[dict[str, Any]], first: int | None = None, last: int | None = None) -> Iterator[str]:
    for line in lines:
        if _in_range(line, first, last):
            yield header(line)


def _node_line(path: str, entry: dict[str, str], changed: bool) -> tuple[str, str]:
    indent = "  " * (depth_of(path) + 1)
    if changed:
        return f"{indent}{SYMBOLS.get(entry['status'], '?')} {name_of(path)}", \
            f"{entry['status']}{'  ' + entry['feedback'] if entry['feedback'] else ''}"
    return f"{indent}= {name_of(path)}", entry["status"]


def tree_block(line: dict[str, Any], state: dict[str, dict[str, str]], changes: list[dict[str, Any]],
               only_failures: bool = False) -> list[str]:
    """The tick's header and its changed nodes under their ancestors; empty when ``only_failures`` finds none."""
    shown = [c for c in changes if not only_failures or c["status"] == "FAILURE"]
    if only_failures and not shown:
        return []
    changed = {str(c["path"]) for c in shown}
    wanted = set(changed)
    for path in changed:  # the ancestors, for context
        parts = path.split("/")
        wanted.update("/".join(parts[:i]) for i in range(1, len(parts)))
    rows = [_node_line(p, state.get(p, {"status": "INVALID", "feedback": ""}), p in changed)
            for p in state if p in wanted]
    width = max((len(a) for a, _ in rows), default=0)
    return [header(line), *(f"{a:<{width}}  {b}" for a, b in rows)]


def tree_replay(lines: list[dict[str, Any]], first: int | None = None, last: int | None = None,
                only_failures: bool = False) -> Iterator[str]:
    """Blocks of text, one per shown tick; the full status map is rebuilt from the first line on, per robot."""
    states: dict[str, dict[str, dict[str, str]]] = {}
    for line in lines:
        changes = line.get("tree") or []
        state = apply_changes(states.setdefault(str(line["robot"]), {}), changes)
        if _in_range(line, first, last):
            block = tree_block(line, state, changes, only_failures)
            if block:
                yield "\n".join(block)


def run(args: argparse.Namespace) -> int:
    if args.only_failures and not args.tree:
        print("replay: --only-failures needs --tree", file=sys.stderr)
        return 2
    if args.from_tick is not None and args.to_tick is not None and args.from_tick > args.to_tick:
        print(f"replay: --from-tick {args.from_tick} is after --to-tick {args.to_tick}", file=sys.stderr)
        return 2
    try:
        trace = read_trace(args.trace)
        lines = trace.for_robot(args.robot)
    except TraceError as exc:
        print(f"replay: {exc}", file=sys.stderr)
        return 2
    if args.tree and not any("tree" in ln for ln in lines):
        print("replay: " + NO_TREE.format(path=args.trace), file=sys.stderr)
        return 2
    shown = 0
    try:
        if args.tree:
            print(LEGEND)
            for block in tree_replay(lines, args.from_tick, args.to_tick, args.only_failures):
                print(block)
                shown += 1
        else:
            for text in summary_lines(lines, args.from_tick, args.to_tick):
                print(text)
                shown += 1
    except BrokenPipeError:  # `| head` closed the pipe: not an error
        sys.stderr.close()
        return 0
    if not shown:
        print("replay: no ticks to show" + (" (no node turned FAILURE)" if args.only_failures else "")
              + (" in the tick range" if args.from_tick is not None or args.to_tick is not None else ""),
              file=sys.stderr)
    note = trace.broken_note()
    if note:
        print(f"replay: {note}", file=sys.stderr)
    return 0
