"""The safety layer between the tree and the drive (limits, acceleration, non-finite commands, the deadman), and
the loop's exits: every robot zeroed, the trace valid and the report written on completion, error, Ctrl-C and
SIGTERM."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.config import ConfigError, DriveConfig, mission_config
from app.mission_loop import run_robots
from app.robot_io import STOP, FlatOutClock, RealtimeClock
from app.safety import SafetyLayer
from sim_fixtures.builder import build_scenario, robot_target, tracker
from sim_fixtures.robot_io import SimulatorIO
from sim_fixtures.scripted import ScriptedDetector, ScriptedTracker

REPO = Path(__file__).resolve().parents[1]


class RecordingSink:
    def __init__(self) -> None:
        self.sent: list[tuple[str, tuple[float, float, float]]] = []
        self.stopped: list[str] = []

    def send(self, robot: str, command: tuple[float, float, float]) -> None:
        self.sent.append((robot, tuple(command)))  # type: ignore[arg-type]

    def stop(self, robot: str) -> None:
        self.stopped.append(robot)

    def close(self) -> None:
        pass


def _layer(t: list[float], **limits: float) -> tuple[SafetyLayer, RecordingSink]:
    sink = RecordingSink()
    return SafetyLayer(sink, DriveConfig(**limits), lambda: t[0], first_dt_s=0.1), sink


def test_speed_and_yaw_rate_are_clamped_and_counted() -> None:
    t = [0.0]
    layer, sink = _layer(t, max_linear_mps=0.5, max_angular_rps=1.0, max_accel_mps2=1e6, max_angular_accel_rps2=1e6)
    layer.send("a", (0.3, 0.4, 0.2))  # |v| = 0.5: at the limit, passes
    t[0] = 0.1
    layer.send("a", (3.0, 4.0, -5.0))
    assert sink.sent[0] == ("a", (0.3, 0.4, 0.2))
    vx, vy, wz = sink.sent[1][1]
    assert math.hypot(vx, vy) == pytest.approx(0.5) and vx / vy == pytest.approx(0.75) and wz == -1.0
    assert layer.counts() == {"clamped": 1, "accel_limited": 0, "non_finite": 0, "deadman_stops": 0}


def test_acceleration_is_limited_on_the_mission_clock_and_braking_is_not() -> None:
    t = [0.0]
    layer, sink = _layer(t, max_accel_mps2=1.0, max_angular_accel_rps2=2.0)
    layer.send("a", (0.5, 0.0, 1.0))  # from rest over first_dt_s = 0.1 s
    t[0] = 0.2
    layer.send("a", (0.5, -0.5, 1.0))  # 0.2 s later: +0.2 m/s on vx, -0.2 on vy, +0.4 rad/s
    t[0] = 0.3
    layer.send("a", (0.0, 0.0, 0.0))  # a stop is never rate-limited
    t[0] = 0.4
    layer.send("a", (-0.5, 0.0, 0.0))  # reversing: 0.1 s at 1 m/s^2
    got = [c for _, c in sink.sent]
    assert got[0] == pytest.approx((0.1, 0.0, 0.2))
    assert got[1] == pytest.approx((0.3, -0.2, 0.6))
    assert got[2] == (0.0, 0.0, 0.0)
    assert got[3] == pytest.approx((-0.1, 0.0, 0.0))
    assert layer.counts()["accel_limited"] == 3


@pytest.mark.parametrize("bad", [(math.nan, 0.0, 0.0), (0.1, math.inf, 0.0), (0.1, 0.0, -math.inf)])
def test_a_non_finite_command_sends_zero_and_is_counted(bad) -> None:
    layer, sink = _layer([0.0])
    layer.send("a", (0.05, 0.0, 0.0))
    layer.send("a", bad)
    assert sink.sent[-1] == ("a", STOP) and layer.counts()["non_finite"] == 1


def test_the_deadman_stops_every_robot_when_commands_stop_coming() -> None:
    sink = RecordingSink()
    layer = SafetyLayer(sink, DriveConfig(), lambda: 0.0, deadman_s=0.05)
    try:
        layer.send("a", (0.05, 0.0, 0.0))
        layer.send("b", (0.05, 0.0, 0.0))
        guard = time.monotonic() + 10.0  # generous: the machine may be loaded; what matters is that it fires
        while sorted(sink.stopped) != ["a", "b"] and time.monotonic() < guard:
            time.sleep(0.02)
        assert sorted(sink.stopped) == ["a", "b"]
        time.sleep(0.2)
        assert layer.counts()["deadman_stops"] == 1  # once per stall, not once per period
        layer.send("a", (0.05, 0.0, 0.0))  # the loop is back: commands go through again
        assert sink.sent[-1][0] == "a" and sink.sent[-1][1] != STOP
    finally:
        layer.close()
    assert sink.stopped[-2:] == ["a", "b"]  # close zeroes every robot seen


def test_limits_are_refused_when_not_positive_or_not_finite() -> None:
    with pytest.raises(ConfigError) as err:
        mission_config({"drive": {"deadman_s": 0.0, "max_linear_mps": 0.5}})
    assert err.value.problems == ["drive.deadman_s: must be above 0 and at most 60 (got 0.0)"]


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("key", [("follow", "max_speed_mps"), ("drive", "max_accel_mps2"), ("fleet", "blend")])
def test_nan_and_inf_are_refused_for_every_float_key_naming_it(key, value) -> None:
    with pytest.raises(ConfigError) as err:
        mission_config({key[0]: {key[1]: value}})
    assert any(p.startswith(f"{key[0]}.{key[1]}: must be a finite number") for p in err.value.problems), err.value


# --- the loop's exits -------------------------------------------------------------------------------------------


def _scenario():
    return build_scenario(target=robot_target([(4.0, 3.0), (4.5, 3.0)], loop=False),
                          robots=[tracker((1.5, 3.0, 0.0))], duration_s=3.0, dt_s=1 / 15, size_m=(8.0, 6.0))


class Faulty(SimulatorIO):
    """The simulator, with ``fault()`` called at the start of read number ``at`` (a stall, an error, Ctrl-C)."""

    def __init__(self, scenario, at: int, fault) -> None:
        super().__init__(scenario)
        self.at, self.fault, self.reads = at, fault, 0

    def read(self):
        self.reads += 1
        if self.reads == self.at:
            self.fault()
        return super().read()


def _run(tmp_path: Path, source, config=None, **kw):
    det = ScriptedDetector(label="robot")
    trk = ScriptedTracker(det)
    sink = RecordingSink()
    call = lambda: run_robots(source, sink, config or mission_config({}), trace=tmp_path / "t.jsonl",  # noqa: E731
                              report=tmp_path / "r.json", detector_factory=lambda r: det,
                              tracker_factory=lambda r: (lambda: trk), before_tick=lambda r, b: det.see(b), **kw)
    return call, sink


def _outputs(tmp_path: Path) -> tuple[list[dict], dict]:
    lines = [json.loads(x) for x in (tmp_path / "t.jsonl").read_text().splitlines()]
    return lines, json.loads((tmp_path / "r.json").read_text())


def test_a_completed_run_zeroes_the_robot_and_the_layer_changes_no_simulated_command(tmp_path) -> None:
    call, sink = _run(tmp_path, SimulatorIO(_scenario()))
    out = call()
    lines, report = _outputs(tmp_path)
    assert len(lines) == 45 and report["ended"] == "completed" == out["ended"]
    assert [list(c) for _, c in sink.sent] == [ln["cmd"] for ln in lines] and sink.stopped == ["tracker"]
    assert report["safety"] == {"clamped": 0, "accel_limited": 0, "non_finite": 0, "deadman_stops": 0}


@pytest.mark.parametrize(("fault", "ended"), [
    (KeyboardInterrupt, "interrupted"),
    (RuntimeError("camera unplugged"), "error: RuntimeError: camera unplugged"),
])
def test_ctrl_c_or_an_error_mid_run_leaves_a_valid_trace_and_report(tmp_path, fault, ended) -> None:
    def boom():
        raise fault

    call, sink = _run(tmp_path, Faulty(_scenario(), at=6, fault=boom))
    with pytest.raises(type(fault) if isinstance(fault, Exception) else fault):
        call()
    lines, report = _outputs(tmp_path)
    assert len(lines) == 5 and report["ticks"] == 5 and report["ended"] == ended
    assert sink.stopped == ["tracker"] and len(sink.sent) == 5


@pytest.mark.parametrize("realtime", [True, False])
def test_a_stalled_realtime_loop_trips_the_deadman_and_flat_out_simulation_does_not(tmp_path, realtime) -> None:
    config = mission_config({"drive": {"deadman_s": 0.25}})
    call, sink = _run(tmp_path, Faulty(_scenario(), at=4, fault=lambda: time.sleep(1.0)), config,
                      clock=RealtimeClock(30.0) if realtime else FlatOutClock(), max_ticks=8)
    out = call()
    assert out["ended"] == "completed"
    if realtime:
        assert out["safety"]["deadman_stops"] >= 1 and len(sink.stopped) >= 2  # the deadman's, then the end's
    else:  # the simulator waits for the tick: nothing may change its run
        assert out["safety"]["deadman_stops"] == 0 and sink.stopped == ["tracker"]


def test_sigterm_stops_the_cli_run_cleanly(tmp_path) -> None:
    """SIGTERM: the robot zeroed, the trace closed with whole lines, the report written, exit status 143."""
    trace, report = tmp_path / "t.jsonl", tmp_path / "r.json"
    proc = subprocess.Popen([sys.executable, "-m", "app", "run", "square", "--max-ticks", "500", "--trace",
                             str(trace), "--report", str(report), "--quiet"], cwd=REPO, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        guard = time.monotonic() + 60.0
        while time.monotonic() < guard and proc.poll() is None:
            if trace.exists() and trace.read_text().count("\n") >= 3:  # lines reach the file in 8 KiB blocks
                break
            time.sleep(0.1)
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    lines, out = _outputs(tmp_path)
    assert 3 <= len(lines) < 500 and out["ended"] == "terminated" and out["ticks"] == len(lines)
    assert "terminated" in err
