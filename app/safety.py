"""The drive's last line of defence: a :class:`SafetyLayer` between the tree and any command sink.

Whatever the tree (or a bug in it) asks for, the wrapped sink gets only commands within the rig's limits: speed
on ``|(vx, vy)|`` and on ``wz``, acceleration per axis over the mission-clock time since the last command, and
never a NaN or an infinity (refused: zero is sent instead). A deadman thread stops every robot when no command
came for ``deadman_s`` on the wall clock, i.e. the loop stalled (a hung camera, a long GC, a blocked call). A stop
(braking to zero) is never rate-limited: slowing down is always allowed, at once.

Every intervention is counted (:meth:`SafetyLayer.counts`), and the loop puts the counts into the report.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from app.config import DriveConfig
from app.robot_io import STOP, Command, CommandSink


@dataclass
class _Last:
    command: Command
    t: float | None  # mission time of the command; None: the robot was stopped (no time reference)


def _toward(prev: float, want: float, step: float) -> float:
    """``want`` within ``step`` of ``prev``, except that any value between ``prev`` and zero is allowed (braking)."""
    lo, hi = min(prev - step, 0.0), max(prev + step, 0.0)
    return min(max(want, lo), hi)


class SafetyLayer:
    """A :class:`~app.robot_io.CommandSink` that clamps, refuses and watches over the commands to ``sink``.

    ``clock`` gives the mission time of the command being sent (the loop sets it to the tick's time), so the
    acceleration limit holds on the robot's own time, in simulation and replay alike. ``deadman_s=None`` turns
    the deadman off: a loop that does not pace itself on the wall clock (simulation flat out) cannot stall in a
    way that moves a robot. :meth:`close` stops every robot it has seen and ends the deadman; the wrapped sink
    belongs to whoever made it, who closes it.
    """

    def __init__(self, sink: CommandSink, limits: DriveConfig, clock: Callable[[], float], *,
                 deadman_s: float | None = None, first_dt_s: float = 1.0 / 15.0) -> None:
        self.sink, self.limits, self.clock = sink, limits, clock
        self.first_dt_s = first_dt_s  # a robot's first command rises from rest over one nominal tick
        self.clamped = self.accel_limited = self.non_finite = self.deadman_stops = 0
        self._last: dict[str, _Last] = {}
        self._lock = threading.Lock()
        self._last_wall = time.monotonic()
        self._stalled = False  # the deadman fired and no command came since (fire once per stall)
        self._done = threading.Event()
        self._thread: threading.Thread | None = None
        self.deadman_s = deadman_s
        if deadman_s is not None:
            if not (math.isfinite(deadman_s) and deadman_s > 0):
                raise ValueError(f"deadman_s must be finite and > 0, got {deadman_s}")
            self._thread = threading.Thread(target=self._watch, name="safety-deadman", daemon=True)
            self._thread.start()

    def send(self, robot: str, command: Command) -> None:
        t = float(self.clock())
        with self._lock:
            self._last_wall, self._stalled = time.monotonic(), False
            values = tuple(float(v) for v in command)
            if len(values) != 3 or not all(math.isfinite(v) for v in values):
                self.non_finite += 1
                self._last[robot] = _Last(STOP, t)
                self.sink.send(robot, STOP)
                return
            out = self._limited(robot, values, t)  # type: ignore[arg-type]
            self._last[robot] = _Last(out, t)
            self.sink.send(robot, out)

    def _limited(self, robot: str, cmd: Command, t: float) -> Command:
        lim = self.limits
        vx, vy, wz = cmd
        speed = math.hypot(vx, vy)
        clamped = False
        if speed > lim.max_linear_mps:
            vx, vy, clamped = vx * lim.max_linear_mps / speed, vy * lim.max_linear_mps / speed, True
        if abs(wz) > lim.max_angular_rps:
            wz, clamped = math.copysign(lim.max_angular_rps, wz), True
        self.clamped += clamped
        last = self._last.get(robot)
        prev, dt = (STOP, self.first_dt_s) if last is None or last.t is None else (last.command, max(t - last.t, 0.0))
        if not math.isfinite(dt):  # a mission time that is no number (a NaN frame stamp) allows braking only
            dt = 0.0
        out = (_toward(prev[0], vx, lim.max_accel_mps2 * dt), _toward(prev[1], vy, lim.max_accel_mps2 * dt),
               _toward(prev[2], wz, lim.max_angular_accel_rps2 * dt))
        if out != (vx, vy, wz):
            self.accel_limited += 1
        return out

    def stop(self, robot: str) -> None:
        with self._lock:
            self._stop(robot)

    def _stop(self, robot: str) -> None:
        self._last[robot] = _Last(STOP, None)
        self.sink.stop(robot)

    def stop_all(self, robots: list[str] | None = None) -> None:
        """Stop ``robots`` and every robot commanded so far (end of run, error, signal)."""
        with self._lock:
            for robot in dict.fromkeys([*(robots or []), *self._last]):
                self._stop(robot)

    def _watch(self) -> None:
        assert self.deadman_s is not None
        period = min(self.deadman_s / 4, 0.05)
        while not self._done.wait(period):
            with self._lock:
                if self._stalled or not self._last or time.monotonic() - self._last_wall < self.deadman_s:
                    continue
                self._stalled = True
                self.deadman_stops += 1
                for robot in list(self._last):
                    self._stop(robot)

    def counts(self) -> dict[str, int]:
        """What the layer did, for the report: commands speed-clamped, acceleration-limited, refused as non-finite
        (zero sent instead), and deadman stops (each one stall of the loop; every robot stopped)."""
        return {"clamped": self.clamped, "accel_limited": self.accel_limited, "non_finite": self.non_finite,
                "deadman_stops": self.deadman_stops}

    def close(self, robots: list[str] | None = None) -> None:
        """Zero ``robots`` and every robot seen, and end the deadman (the wrapped sink is its maker's to close)."""
        self.stop_all(robots)
        self._done.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
