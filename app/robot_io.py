"""The robot I/O seam: where frames come from, where commands go, and how the loop keeps time.

The onboard runner (``app.mission_loop``) knows a robot only through these three small protocols,
so the same tree runs against the simulator (``sim_fixtures.robot_io.SimulatorIO``), a recorded
fixture stream (``sim_fixtures.robot_io.ReplayIO``), and, on a real robot, camera sources and a
drive output. Nothing here imports the simulator.

* :class:`FrameSource` describes its robots up front (:class:`SourceInfo`: each robot's cameras and
  start pose) and yields one :class:`~perception.frames.FrameBundle` per robot per tick; ``None``
  ends the run. A bundle's ``truth`` is set only by a source that knows the ground truth.
* :class:`CommandSink` takes each tick's body velocity per robot and can stop a robot.
* :class:`Clock` paces the loop: :class:`FlatOutClock` in simulation (as fast as it goes, the mission
  clock being the frames' time), :class:`RealtimeClock` on a robot (fixed rate, overruns counted).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from perception.frames import CameraInfo, FrameBundle

Command = tuple[float, float, float]  # body frame (vx, vy, wz): m/s, m/s, rad/s
STOP: Command = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class RobotDescription:
    """What the runner needs of one robot before its first frame."""

    cameras: Mapping[str, CameraInfo]
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)  # world x, y (m), heading (rad)


@dataclass(frozen=True)
class SourceInfo:
    """A frame source's description of the run: its name (for the report), robots, and what it knows."""

    name: str
    robots: Mapping[str, RobotDescription]
    seed: int | None = None
    n_ticks: int | None = None  # None: until the source ends
    target_class: str | None = None  # the target's class when the source knows it (the simulator does)
    has_truth: bool = False  # bundles carry ground truth: the report gets RMSE, NEES and collisions
    world: Any = None  # the simulated world (a sim_fixtures Scenario) for viewers that draw it; None on a robot
    source: str = ""  # what ran: a scenario file, a recording folder or a rig file (the trace names it)


class FrameSource(Protocol):
    info: SourceInfo

    def read(self) -> Mapping[str, FrameBundle] | None:
        """The next tick's bundles by robot name (a robot without a frame this tick is absent); None at the end."""

    def close(self) -> None: ...


class CommandSink(Protocol):
    def send(self, robot: str, command: Command) -> None:
        """This tick's command for ``robot``; it acts until the next one."""

    def stop(self, robot: str) -> None:
        """Bring ``robot`` to a standstill now (end of run, error, watchdog)."""

    def close(self) -> None: ...


class Clock(Protocol):
    overruns: int

    def wait(self) -> None:
        """Block until the next tick is due."""


class NullSink:
    """Commands are computed and kept, but go nowhere (fixture replay: the recorded robot moves as it did)."""

    def __init__(self) -> None:
        self.last: dict[str, Command] = {}

    def send(self, robot: str, command: Command) -> None:
        self.last[robot] = tuple(float(v) for v in command)  # type: ignore[assignment]

    def stop(self, robot: str) -> None:
        self.last[robot] = STOP

    def close(self) -> None:
        pass


class FlatOutClock:
    """Simulation: no waiting; the mission clock is the frames' own time."""

    overruns = 0

    def wait(self) -> None:
        pass


class RealtimeClock:
    """Fixed-rate ticking on the wall clock; a tick that ran past its slot counts as an overrun."""

    def __init__(self, rate_hz: float) -> None:
        if not rate_hz > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate_hz}")
        self.period = 1.0 / rate_hz
        self.next_t = time.perf_counter() + self.period
        self.overruns = 0

    def wait(self) -> None:
        now = time.perf_counter()
        if now > self.next_t:
            self.overruns += 1
            self.next_t = now + self.period
            return
        time.sleep(self.next_t - now)
        self.next_t += self.period
