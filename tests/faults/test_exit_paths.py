"""Fault injection: the ways a run ends early. Ctrl-C and SIGTERM at any time, before the first tick included,
leave a valid trace, a strict-JSON report marked ``interrupted`` with the summary of the ticks that ran, and a
recording rerun can read; and the run's memory does not grow with its length."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.config import load_mission_config

RERUN = Path(sys.executable).with_name("rerun")


def strict(path: Path) -> dict:
    def refuse(name: str):
        raise AssertionError(f"{name} in {path}")

    return json.loads(path.read_text(), parse_constant=refuse)


def start_run(tmp_path: Path) -> tuple[subprocess.Popen, Path, Path, Path]:
    trace, report, rrd = tmp_path / "t.jsonl", tmp_path / "r.json", tmp_path / "x.rrd"
    # a shell's background job (CI's, nohup's) ignores SIGINT, and a child would inherit that: Ctrl-C's default
    # comes back in the child, so that Python turns it into KeyboardInterrupt as in a terminal
    proc = subprocess.Popen([sys.executable, "-m", "app", "run", "square", "--realtime", "--quiet", "--trace",
                             str(trace), "--report", str(report), "--record", str(rrd)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    return proc, trace, report, rrd


@pytest.mark.realtime
@pytest.mark.parametrize("sig, code, word", [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")])
def test_a_signal_mid_run_leaves_trace_report_summary_and_recording(tmp_path, sig, code, word) -> None:
    proc, trace, report, rrd = start_run(tmp_path)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not trace.exists() or trace.read_text().count("\n") < 15):
        time.sleep(0.2)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == code, err
    lines = [json.loads(x) for x in trace.read_text().splitlines()]  # every line whole
    assert len(lines) >= 15
    r = strict(report)
    assert r["interrupted"] is True and r["ended"] == word and r["ticks"] == len(lines)
    assert f"square: {len(lines)} ticks" in out  # the summary of the ticks that ran
    assert f"{word} after {len(lines)} ticks" in err
    if RERUN.exists():
        check = subprocess.run([str(RERUN), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120)
        assert check.returncode == 0, check.stderr[-2000:]


@pytest.mark.parametrize("exc, code, word", [(KeyboardInterrupt, 130, "interrupted"), (None, 143, "terminated")])
def test_a_signal_before_the_first_tick_still_leaves_a_report_and_a_trace(tmp_path, monkeypatch, capsys, exc, code,
                                                                           word) -> None:
    from app import mission
    from app.cli import main
    from app.mission_loop import Terminated

    def interrupted(*a, **kw):  # the signal lands while the robots are being built (models load, ports open)
        raise (exc or Terminated)()

    monkeypatch.setattr(mission, "run_mission", interrupted)
    trace, report = tmp_path / "t.jsonl", tmp_path / "r.json"
    assert main(["run", "square", "--trace", str(trace), "--report", str(report), "--quiet"]) == code
    r = strict(report)
    assert r["interrupted"] is True and r["ended"] == word and r["ticks"] == 0
    assert trace.read_text() == ""
    assert word in capsys.readouterr().err


MEMORY_PROBE = """
import sys, tracemalloc
import numpy as np
from app.config import load_mission_config
from app.mission import run_mission
from bench.soak import long_scenario
scenario = long_scenario("square", 600, width=160, height=120)
heap = []
tracemalloc.start()
run_mission(scenario, load_mission_config(None, scenario.mission), max_ticks=600,
            on_tick=lambda lines, bundles: heap.append(tracemalloc.get_traced_memory()[0]))
print((np.median(heap[450:600]) - np.median(heap[150:300])) / 300)
"""


def test_memory_stays_flat_over_a_run() -> None:
    """The loop streams its metrics: the Python heap after warm-up does not grow with the run's length (it kept
    every trace line for the final summary, about 6 KB a tick). Measured in a process of its own, so that what
    other tests left behind does not count; ``make soak`` measures RSS over 100,000 ticks."""
    out = subprocess.run([sys.executable, "-c", MEMORY_PROBE], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    per_tick = float(out.stdout.strip().splitlines()[-1])  # medians: one tick's images come and go
    assert per_tick < 1500, f"{per_tick:.0f} bytes a tick"  # keeping the lines was about 6000


def test_a_robot_whose_frames_stop_while_the_others_go_on_is_stopped_by_the_loop() -> None:
    """One robot's camera goes silent while its peer's frames keep coming: the loop ticks only robots with a
    frame, so nothing would replace the silent one's last command; past its frame time-out it is stopped, once."""
    from app.mission_loop import run_robots
    from sim_fixtures.robot_io import SimulatorIO
    from sim_fixtures.scenario import load_scenario

    scenario = load_scenario("fleet_relay")
    io = SimulatorIO(scenario)
    silent = scenario.robots[-1].name

    class Dropping:  # the simulator, less the silent robot's frames from tick 10 on
        info = io.info

        def __init__(self) -> None:
            self.k = 0

        def read(self):
            bundles, self.k = io.read(), self.k + 1
            return bundles if bundles is None or self.k <= 10 else {r: b for r, b in bundles.items() if r != silent}

        def close(self) -> None:
            io.close()

    class Spy:  # the simulator's sink, its stops kept
        def __init__(self) -> None:
            self.stops: list[str] = []

        def send(self, robot, command) -> None:
            io.send(robot, command)

        def stop(self, robot) -> None:
            self.stops.append(robot)
            io.stop(robot)

        def close(self) -> None:
            pass

    spy = Spy()
    config = load_mission_config(None, scenario.mission)
    out = run_robots(Dropping(), spy, config, max_ticks=30)
    assert out["robots"][silent]["counters"]["silent_stops"] == 1
    assert out["robots"][silent]["ticks"] == 10
    assert spy.stops.count(silent) >= 2  # the loop's, while the others ran on, then the end's
    others = [r for r in out["robots"] if r != silent]
    assert all(out["robots"][r]["ticks"] == 30 and out["robots"][r]["counters"]["silent_stops"] == 0 for r in others)
