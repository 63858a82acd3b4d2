"""The onboard tick loop: frames in, one behaviour tree per robot, commands out, a trace line per robot per
tick, and the report at the end.

``run_robots`` knows the robots only through the robot I/O seam (``app.robot_io``): a frame source, a
command sink and a clock. The simulator and fixture replay are two implementations of it
(``sim_fixtures.robot_io``); this module never imports the simulator.
"""

from __future__ import annotations

import contextlib
import signal
import threading
import time
from array import array
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import py_trees
from tqdm import tqdm

from app import strict_json
from app.config import ConfigError, MissionConfig
from app.fleet_link import RejectionNotice
from app.robot_io import Clock, CommandSink, FlatOutClock, FrameSource, SourceInfo
from app.robot_runner import RobotRun, attach_fleet, build_context, calibrated_cameras, make_robot_run, tick_robot
from app.run_metrics import RunSummary, truth_fields
from app.safety import SafetyLayer
from app.transport.inprocess import InProcessBus, InProcessTransport
from perception.frames import CameraInfo, FrameBundle


class MissionObserver(Protocol):
    """Something that watches a run (the rerun recorder): it never changes what the robots do.

    ``world`` is the source's ``SourceInfo.world`` (the simulated scenario, or None on a real robot).
    """

    def start(self, world: Any, runs: dict[str, RobotRun], cameras: dict[str, dict[str, CameraInfo]]) -> None: ...

    def tick(self, lines: dict[str, dict[str, Any]], bundles: Mapping[str, FrameBundle], runs: dict[str, RobotRun]
             ) -> None: ...

    def close(self, report: dict[str, Any]) -> None: ...


TransportFactory = Callable[[str, Callable[[], float]], Any]


def target_class_for(config: MissionConfig, source_class: str | None) -> str:
    """The mission config's target class, else the one the source knows, else a person."""
    return config.detector.target_class or source_class or "person"


def run_robots(source: FrameSource, sink: CommandSink, config: MissionConfig, *, clock: Clock | None = None,
               max_ticks: int | None = None, trace: Path | None = None, report: Path | None = None,
               progress: bool = False, robots: Sequence[str] | None = None,
               detector_factory: Callable[[str], Any] | None = None,
               tracker_factory: Callable[[str], Callable[[], Any]] | None = None,
               on_tick: Callable[[dict[str, Any], Mapping[str, FrameBundle]], None] | None = None,
               before_tick: Callable[[str, FrameBundle], None] | None = None,
               observers: Sequence[MissionObserver] = (),
               transport_factory: TransportFactory | None = None, deadman: bool | None = None) -> dict[str, Any]:
    """Run every chosen robot's tree on the source's frames until it ends (or ``max_ticks``); send each
    tick's commands to the sink; write the trace (JSON lines) and the report (JSON).

    ``robots``: the robots this process runs (default: all the source has). ``transport_factory(robot,
    clock)``: each robot's fleet transport; by default, with several robots and ``fleet.enabled``, they
    share an in-process bus on the mission clock. ``observers`` see every robot's run before the first
    tick, each tick's trace lines and bundles, and the final report.

    Commands go through an ``app.safety.SafetyLayer`` (``config.drive``). ``deadman``: arm its stall watchdog; by
    default when the loop is paced on the wall clock or the source is not simulated (``info.world`` None: a real
    robot moves whether or not the loop keeps up); flat out in simulation the simulator waits for each tick, and a
    stop there would change the simulated run. Every exit (the end, an error, Ctrl-C, SIGTERM) zeroes every robot,
    closes the trace and writes the report with ``ended``; an interruption or an error is then raised again.
    """
    py_trees.blackboard.Blackboard.clear()
    info = source.info
    clock = clock or FlatOutClock()
    chosen = list(info.robots) if robots is None else list(robots)
    unknown = sorted(set(chosen) - set(info.robots)) + sorted(set(config.robots) - set(info.robots))
    if unknown:
        raise ConfigError([f"no robot {r!r} in {info.name!r} (robots: {', '.join(info.robots)})" for r in unknown],
                          "robots")
    n = info.n_ticks if max_ticks is None else (max_ticks if info.n_ticks is None else min(max_ticks, info.n_ticks))
    bundles = source.read()
    mission_t = [bundles[chosen[0]].t if bundles and chosen and chosen[0] in bundles else 0.0]
    runs, transports = _build_runs(info, config, chosen, mission_t, detector_factory, tracker_factory,
                                   transport_factory, live=not isinstance(clock, FlatOutClock))
    notice = RejectionNotice({n: r.ctx.transport for n, r in runs.items() if r.ctx.transport is not None})
    cameras = {name: dict(d.cameras) for name, d in info.robots.items()}
    try:
        for obs in observers:
            obs.start(info.world, runs, cameras)
    except BaseException:  # a recorder that cannot start: nothing ran, but the transports and workers are open
        _close_runs(runs, transports)
        raise
    summaries = {name: RunSummary(info.has_truth) for name in runs}  # streamed: memory stays flat on long runs
    last_t: dict[str, float] = {}  # each robot's last frame time (a robot whose frames stop is stopped)
    stopped: set[str] = set()
    named: set[str] = set()
    loop_ms = array("d")
    send_t = [mission_t[0]]
    if deadman is None:
        deadman = not isinstance(clock, FlatOutClock) or info.world is None
    safety = SafetyLayer(sink, config.drive, lambda: send_t[0], first_dt_s=1.0 / config.rate_hz,
                         deadman_s=config.drive.deadman_s if deadman else None)
    trace_f = trace.open("w") if trace else None
    start = time.perf_counter()
    bar = tqdm(total=n, desc=f"mission {info.name}", unit="tick", disable=not progress)
    ended, pending = "completed", None
    with sigterm_stops_the_loop():
        try:
            k = 0
            while bundles is not None and (n is None or k < n):
                if k > 0:
                    bundles = source.read()
                    if bundles is None:
                        break
                lines_by_robot: dict[str, dict[str, Any]] = {}
                t0 = time.perf_counter()
                for name, run in runs.items():
                    b = bundles.get(name)
                    if b is None:  # no frame for this robot this tick: past its frame time-out, it is stopped
                        _stop_if_silent(safety, name, run, last_t, stopped, mission_t[0])
                        continue
                    last_t[name] = b.t
                    stopped.discard(name)
                    mission_t[0] = b.t
                    if before_tick:
                        before_tick(name, b)
                    line = tick_robot(run, b)
                    truth_fields(line, b, run.ctx.config.camera)
                    lines_by_robot[name] = line
                loop_ms.append(1000.0 * (time.perf_counter() - t0))
                for name, line in lines_by_robot.items():
                    if name not in named:  # a robot's first line says what ran (plot and replay read it)
                        named.add(name)
                        line["source"] = info.source or info.name
                    send_t[0] = line["t"]
                    safety.send(name, tuple(line["cmd"]))
                    summaries[name].add(line)
                    if trace_f:
                        trace_f.write(strict_json.dumps(line) + "\n")
                if on_tick:
                    on_tick(lines_by_robot, bundles)
                for obs in observers:
                    obs.tick(lines_by_robot, bundles, runs)
                notice.check()  # fleet messages rejected: one console line, rate-limited
                bar.update(1)
                k += 1
                clock.wait()
            notice.check(final=True)  # what the period held back
        except KeyboardInterrupt as exc:
            ended, pending = "interrupted", exc
        except Terminated as exc:
            ended, pending = "terminated", exc
        except Exception as exc:
            ended, pending = f"error: {type(exc).__name__}: {exc}", exc
        finally:
            safety.close(list(runs))  # every robot zeroed first, whatever happened
            bar.close()
            if trace_f:
                trace_f.close()
            _close_runs(runs, transports)
        out = _report(info, config, runs, summaries, loop_ms, time.perf_counter() - start, clock.overruns)
        out["ended"], out["interrupted"], out["safety"] = ended, ended in ("interrupted", "terminated"), \
            safety.counts()
        for obs in observers:
            obs.close(out)
        if report:
            report.parent.mkdir(parents=True, exist_ok=True)
            report.write_text(strict_json.dumps(out, indent=2) + "\n")
    if pending is not None:
        with contextlib.suppress(AttributeError, TypeError):
            pending.report = out  # the caller can still print the summary of the ticks that ran
        raise pending
    return out


def _close_runs(runs: dict[str, RobotRun], transports: list[Any]) -> None:
    for t in transports:
        t.close()
    for r in runs.values():
        if r.ctx.background_detector is not None:
            r.ctx.background_detector.close()


def _stop_if_silent(safety: SafetyLayer, name: str, run: RobotRun, last_t: dict[str, float], stopped: set[str],
                    now: float) -> None:
    """A robot whose frames stopped while the others' go on gets no tick and so no command: its last one would
    act on. Past its ``watchdog.frame_timeout_s`` of mission time it is stopped, once per silence."""
    if name in stopped or name not in last_t:
        return
    if now - last_t[name] > run.ctx.config.watchdog.frame_timeout_s:
        safety.stop(name)
        stopped.add(name)
        run.ctx.counters.silent_stops += 1


class Terminated(BaseException):
    """SIGTERM arrived during ``run_robots``: the loop stops as on Ctrl-C (robots zeroed, trace and report written),
    then this is raised again for the caller (the CLI exits with status 143, 128 + SIGTERM)."""


@contextlib.contextmanager
def sigterm_stops_the_loop() -> Iterator[None]:
    """Turn SIGTERM into :class:`Terminated` while the loop runs (main thread only: Python delivers signals
    there), once: a second SIGTERM during the clean-up and the report is ignored. The previous handler is
    restored after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    fired = [False]

    def handler(signum: int, frame: Any) -> None:
        if not fired[0]:
            fired[0] = True
            raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _build_runs(info: SourceInfo, config: MissionConfig, chosen: list[str], mission_t: list[float],
                detector_factory: Callable[[str], Any] | None,
                tracker_factory: Callable[[str], Callable[[], Any]] | None,
                transport_factory: TransportFactory | None,
                live: bool = False) -> tuple[dict[str, RobotRun], list[Any]]:
    fleet_on = config.fleet.enabled and (transport_factory is not None or len(chosen) > 1)
    if fleet_on and transport_factory is None:
        bus = InProcessBus()

        def transport_factory(robot: str, clock: Callable[[], float]) -> Any:
            fc = config.for_robot(robot).fleet
            return InProcessTransport(robot, bus, clock=clock, lease_s=fc.lease_s)
    runs: dict[str, RobotRun] = {}
    transports: list[Any] = []
    try:
        for name in chosen:
            rc = config.for_robot(name)
            cams = dict(info.robots[name].cameras)
            if rc.calibration:
                cams = calibrated_cameras(cams, rc)
            if rc.camera not in cams:
                raise ConfigError([f"robot {name!r} has no camera {rc.camera!r} (has: {', '.join(sorted(cams))}); "
                                   f"set camera in [mission.robots.{name}]"], "camera")
            det = detector_factory(name) if detector_factory else None
            trk = tracker_factory(name) if tracker_factory else None
            ctx = build_context(name, cams[rc.camera], rc, target_class_for(rc, info.target_class),
                                info.robots[name].start_pose, det, trk, cameras=cams, live=live)
            if fleet_on:
                transports.append(transport_factory(name, lambda: mission_t[0]))
                attach_fleet(ctx, transports[-1], getattr(transports[-1], "clock", lambda: mission_t[0]))
            runs[name] = make_robot_run(ctx)
    except BaseException:
        # one robot failing to build (its zenoh port in use) must not leave the others' transports open: their
        # threads would keep the process alive after the error (issue 22)
        for t in transports:
            with contextlib.suppress(Exception):
                t.close()
        raise
    return runs, transports


def _report(info: SourceInfo, config: MissionConfig, runs: dict[str, RobotRun], summaries: dict[str, RunSummary],
            loop_ms: Sequence[float], wall_s: float, overruns: int) -> dict[str, Any]:
    counters = {name: vars(r.ctx.counters) for name, r in runs.items()}
    for name, r in runs.items():
        if r.ctx.transport is not None:
            counters[name] = {**counters[name], "transport": r.ctx.transport.stats.as_dict()}
    per_robot = {name: summaries[name].report(loop_ms, wall_s, overruns, counters[name]) for name in runs}
    first = next(iter(per_robot.values()), {})
    return {"scenario": info.name, "seed": info.seed, **first, "robots": per_robot, "config": _config_dict(config)}


def _config_dict(config: MissionConfig) -> dict[str, Any]:
    import dataclasses

    return dataclasses.asdict(config)
