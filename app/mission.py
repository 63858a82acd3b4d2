"""A simulated or replayed mission: the onboard loop (``app.mission_loop.run_robots``) on the simulator, or on a
recorded fixture stream, with the scenario describing the robots.

``run_mission`` is what ``target-tracker run SCENARIO`` and the scenario tests call; the onboard runtime
itself (``app.robot_runner``, ``app.mission_loop``, ``app.robot_io``) never imports the simulator.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from app.config import MissionConfig
from app.mission_loop import MissionObserver, TransportFactory, run_robots
from app.robot_io import FlatOutClock, NullSink, RealtimeClock
from perception.frames import CameraInfo, FrameBundle
from sim_fixtures.robot_io import ReplayIO, SimulatorIO
from sim_fixtures.scenario import Scenario


def run_mission(scenario: Scenario, config: MissionConfig, *, max_ticks: int | None = None,
                trace: Path | None = None, report: Path | None = None, progress: bool = False,
                realtime: bool = False, source: Iterable[Mapping[str, FrameBundle]] | None = None,
                cameras: Mapping[str, Mapping[str, CameraInfo]] | None = None,
                detector_factory: Callable[[str], Any] | None = None,
                tracker_factory: Callable[[str], Callable[[], Any]] | None = None,
                on_tick: Callable[[dict[str, Any], Mapping[str, FrameBundle]], None] | None = None,
                before_tick: Callable[[str, FrameBundle], None] | None = None,
                observers: Sequence[MissionObserver] = (), robots: Sequence[str] | None = None,
                transport_factory: TransportFactory | None = None) -> dict[str, Any]:
    """Run the scenario's robots in the simulator, or on ``source`` (recorded bundles, with the recording's
    ``cameras``) when given; see ``run_robots`` for the rest."""
    if source is None:
        io = SimulatorIO(scenario)
        src, sink = io, io
    else:
        if cameras is None:
            raise ValueError("a source other than the simulator needs the robots' camera calibrations (cameras=...)")
        src, sink = ReplayIO(scenario, source, cameras), NullSink()
    clock = RealtimeClock(config.rate_hz) if realtime else FlatOutClock()
    try:
        return run_robots(src, sink, config, clock=clock, max_ticks=max_ticks, trace=trace, report=report,
                          progress=progress, robots=robots, detector_factory=detector_factory,
                          tracker_factory=tracker_factory, on_tick=on_tick, before_tick=before_tick,
                          observers=observers, transport_factory=transport_factory)
    finally:
        src.close()
        sink.close()
