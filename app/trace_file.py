"""Reading a ``run --trace`` file back (for ``replay`` and ``plot``): one JSON object per line.

A trace cut off mid-line (a run killed while writing) or edited by hand still reads: lines that are
not a JSON object with ``robot`` and ``t``, or whose known fields have the wrong type (a ``mode`` that is a
number, a ``robot_pose`` that is a string), are skipped and counted, so a caller can say how many.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


class TraceError(ValueError):
    """The trace is missing, unreadable, empty, or has no lines for the robot asked for."""


@dataclass
class Trace:
    path: Path
    lines: list[dict[str, Any]] = field(default_factory=list)
    broken: list[int] = field(default_factory=list)  # 1-based line numbers that were skipped

    @property
    def robots(self) -> list[str]:
        """Robot names in the order they first appear."""
        return list(dict.fromkeys(str(ln["robot"]) for ln in self.lines))

    def for_robot(self, name: str | None) -> list[dict[str, Any]]:
        """The lines of one robot (all robots' lines when ``name`` is None); a name not in the trace is an error."""
        if name is None:
            return list(self.lines)
        if name not in self.robots:
            raise TraceError(f"{self.path}: no robot {name!r} in the trace (robots: {', '.join(self.robots)})")
        return [ln for ln in self.lines if ln["robot"] == name]

    def broken_note(self) -> str | None:
        if not self.broken:
            return None
        s = "" if len(self.broken) == 1 else "s"
        return f"{self.path}: skipped {len(self.broken)} broken line{s} (first: line {self.broken[0]})"


def read_trace(path: Path) -> Trace:
    """Every good line of the trace at ``path``; TraceError when there is none or the file cannot be read."""
    path = Path(path)
    if not path.exists():
        raise TraceError(f"no trace at {path} (write one with: target-tracker run SCENARIO --trace {path})")
    if path.is_dir():
        raise TraceError(f"{path} is a directory, not a trace file (trace.jsonl)")
    trace = Trace(path)
    try:
        with path.open(encoding="utf-8", errors="replace") as f:
            for i, raw in enumerate(f, 1):
                if not raw.strip():
                    continue
                try:
                    line = json.loads(raw)
                except json.JSONDecodeError:
                    trace.broken.append(i)
                    continue
                if not isinstance(line, dict) or _line_problem(line) is not None:
                    trace.broken.append(i)
                    continue
                trace.lines.append(line)
    except OSError as exc:
        raise TraceError(f"cannot read {path}: {exc.strerror or exc}") from None
    if not trace.lines:
        extra = f" ({len(trace.broken)} broken lines)" if trace.broken else ""
        raise TraceError(f"{path}: no trace lines{extra}")
    return trace


def _number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _vector(n: int, optional: bool = True):
    def ok(v: Any) -> bool:
        return (optional and v is None) or (isinstance(v, list) and len(v) == n and all(_number(x) for x in v))
    return ok


def _matrix2(v: Any) -> bool:
    return v is None or (isinstance(v, list) and len(v) == 2 and all(_vector(2, False)(r) for r in v))


def _tree(v: Any) -> bool:
    return isinstance(v, list) and all(isinstance(e, dict) and isinstance(e.get("path"), str) for e in v)


# the fields replay and plot read, with the types a run writes (app.robot_runner)
_FIELDS = {
    "robot": lambda v: isinstance(v, str), "t": _number, "tick": lambda v: v is None or isinstance(v, int),
    "mode": lambda v: v is None or isinstance(v, str), "target_status": lambda v: v is None or isinstance(v, str),
    "target_source": lambda v: v is None or isinstance(v, str),
    "target_est": _vector(2), "target_cov": _matrix2, "target_box": _vector(4), "robot_pose": _vector(3, False),
    "cmd": _vector(3, False), "tree": _tree, "target_gt": _vector(2), "robot_pose_gt": _vector(3),
    "target_box_gt": _vector(4), "collision": lambda v: isinstance(v, bool), "tick_ms": _number,
    "stage_ms": lambda v: isinstance(v, dict) and all(_number(x) for x in v.values()),
    "fleet_est": _vector(2), "fleet_cov": _matrix2,
}


def _line_problem(line: dict[str, Any]) -> str | None:
    """The first field of a trace line that is missing (robot, t) or of the wrong type; None when it is fine."""
    for key in ("robot", "t"):
        if key not in line:
            return f"no {key!r}"
    for key, ok in _FIELDS.items():
        if key in line and not ok(line[key]):
            return f"{key!r} of the wrong type"
    return None
