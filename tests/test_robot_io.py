"""The robot I/O seam: the onboard runner runs on any frame source and command sink, knows nothing of the
simulator, and reports ground-truth figures only when the source has truth."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import time

import pytest

from app.config import mission_config
from app.mission import run_mission
from app.mission_loop import run_robots
from app.robot_io import STOP, NullSink, RealtimeClock, RobotDescription, SourceInfo
from sim_fixtures.builder import build_scenario, robot_target, tracker
from sim_fixtures.robot_io import SimulatorIO
from sim_fixtures.scripted import ScriptedDetector, ScriptedTracker
from sim_fixtures.simulator import Simulator

ONBOARD = ("app.robot_io", "app.robot_runner", "app.mission_loop", "app.run_metrics")


def test_the_onboard_runner_imports_no_simulator_and_no_experiment() -> None:
    code = (f"import sys\nimport {', '.join(ONBOARD)}\n"
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('sim_fixtures', 'experiments', 'torch')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def _scenario():
    return build_scenario(target=robot_target([(4.0, 3.0), (4.0, 3.0)], loop=False),
                          robots=[tracker((1.5, 3.0, 0.0))], duration_s=2.0, dt_s=1 / 15, size_m=(8.0, 6.0))


class FramesWithoutTruth:
    """A frame source that is not the simulator: pre-rendered bundles with their ground truth removed, the way
    a camera delivers them."""

    def __init__(self, bundles, cameras) -> None:
        self._it = iter(bundles)
        self.info = SourceInfo(name="bench-rig", robots={"tracker": RobotDescription(cameras, (1.5, 3.0, 0.0))},
                               target_class="robot")
        self.closed = False

    def read(self):
        b = next(self._it, None)
        return None if b is None else {"tracker": b}

    def close(self) -> None:
        self.closed = True


class RecordingSink:
    def __init__(self) -> None:
        self.sent: list[tuple[str, tuple[float, float, float]]] = []
        self.stopped: list[str] = []

    def send(self, robot, command) -> None:
        self.sent.append((robot, tuple(command)))

    def stop(self, robot) -> None:
        self.stopped.append(robot)

    def close(self) -> None:
        pass


def _rendered(n: int):
    sim = Simulator(_scenario())
    bundles = [sim.reset()["tracker"]] + [sim.step({"tracker": STOP})["tracker"] for _ in range(n - 1)]
    return bundles, sim.camera_infos()["tracker"]


def test_a_source_without_truth_runs_the_tree_and_the_report_has_no_truth_figures(tmp_path) -> None:
    bundles, cameras = _rendered(12)
    det = ScriptedDetector(label="robot")
    trk = ScriptedTracker(det)
    truth_by_tick = {b.tick: b for b in bundles}
    source = FramesWithoutTruth([dataclasses.replace(b, truth=None) for b in bundles], cameras)
    sink = RecordingSink()
    out = run_robots(source, sink, mission_config({}), trace=tmp_path / "t.jsonl", report=tmp_path / "r.json",
                     detector_factory=lambda r: det, tracker_factory=lambda r: (lambda: trk),
                     before_tick=lambda r, b: det.see(truth_by_tick[b.tick]),
                     deadman=False)  # a stalled tick on a loaded machine must not add a stop here (test_safety's)
    lines = [json.loads(x) for x in (tmp_path / "t.jsonl").read_text().splitlines()]
    assert len(lines) == 12 and all("target_gt" not in ln for ln in lines)
    assert lines[-1]["target_status"] == "tracking" and lines[-1]["target_est"] is not None
    assert [r for r, _ in sink.sent] == ["tracker"] * 12 and sink.stopped == ["tracker"]
    assert [list(c) for _, c in sink.sent] == [ln["cmd"] for ln in lines]
    assert out["scenario"] == "bench-rig" and out["ticks"] == 12 and out["estimate_coverage"] > 0.5
    for key in ("rmse_m", "nees", "collisions", "reacquisition_delays_s", "on_target_share"):
        assert key not in out, key
    assert json.loads((tmp_path / "r.json").read_text())["ticks"] == 12


def test_the_simulator_is_one_implementation_of_the_seam() -> None:
    io = SimulatorIO(_scenario())
    assert io.info.has_truth and io.info.n_ticks == 30 and io.info.target_class == "robot"
    assert set(io.info.robots) == {"tracker"} and io.info.robots["tracker"].start_pose == (1.5, 3.0, 0.0)
    first = io.read()["tracker"]
    io.send("tracker", (0.0, 0.0, 0.5))
    second = io.read()["tracker"]
    assert first.tick == 0 and second.tick == 1 and second.odometry.wz > 0  # the command drove the robot
    ticks = 2
    while io.read() is not None:
        ticks += 1
    assert ticks == io.info.n_ticks


def test_run_mission_keeps_the_truth_figures() -> None:
    det = ScriptedDetector(label="robot")
    trk = ScriptedTracker(det)
    out = run_mission(_scenario(), mission_config({}), max_ticks=10, detector_factory=lambda r: det,
                      tracker_factory=lambda r: (lambda: trk), before_tick=lambda r, b: det.see(b))
    assert out["ticks"] == 10 and out["rmse_m"] is not None and out["rmse_m"] < 0.3
    assert out["collisions"] == 0 and "nees" in out


def test_null_sink_keeps_the_last_command() -> None:
    sink = NullSink()
    sink.send("a", (0.1, 0.0, 0.2))
    assert sink.last["a"] == (0.1, 0.0, 0.2)
    sink.stop("a")
    assert sink.last["a"] == STOP


def test_realtime_clock_counts_a_tick_that_ran_past_its_slot() -> None:
    clock = RealtimeClock(1000.0)
    time.sleep(0.01)  # ten periods late: the next wait is an overrun, whatever the machine's load
    clock.wait()
    assert clock.overruns == 1
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match="rate_hz"):
            RealtimeClock(bad)
