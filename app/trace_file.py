"""Reading a ``run --trace`` file back (for ``replay`` and ``plot``): one JSON object per line.

A trace cut off mid-line (a run killed while writing) or edited by hand still reads: lines that are
not a JSON object with ``robot`` and ``t`` are skipped and counted, so a caller can say how many.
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
                if not isinstance(line, dict) or "robot" not in line or not isinstance(line.get("t"), int | float):
                    trace.broken.append(i)
                    continue
                trace.lines.append(line)
    except OSError as exc:
        raise TraceError(f"cannot read {path}: {exc.strerror or exc}") from None
    if not trace.lines:
        extra = f" ({len(trace.broken)} broken lines)" if trace.broken else ""
        raise TraceError(f"{path}: no trace lines{extra}")
    return trace
