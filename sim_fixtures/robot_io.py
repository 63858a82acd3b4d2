"""The simulator and fixture replay as implementations of the onboard robot I/O seam (``app.robot_io``).

* :class:`SimulatorIO` is both the frame source and the command sink: the commands sent after a tick
  drive the simulated robots over the next ``dt``, and the next ``read`` steps the world.
* :class:`ReplayIO` is a frame source over a recorded fixture stream; its commands go to a
  :class:`app.robot_io.NullSink` (the recorded robot moves as it did).

Both know the ground truth, so the report gets RMSE, NEES and collisions.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping

from app.robot_io import Command, RobotDescription, SourceInfo
from perception.frames import CameraInfo, FrameBundle
from sim_fixtures.scenario import Scenario
from sim_fixtures.simulator import Simulator


def scenario_target_class(scenario: Scenario) -> str:
    return "person" if scenario.target.kind == "human" else "robot"


def _info(scenario: Scenario, cameras: Mapping[str, Mapping[str, CameraInfo]], robots: Iterable[str]) -> SourceInfo:
    return SourceInfo(
        name=scenario.name, seed=scenario.seed, n_ticks=scenario.n_ticks, target_class=scenario_target_class(scenario),
        has_truth=True, world=scenario, source=scenario.source or scenario.name,
        robots={r: RobotDescription(cameras=dict(cameras.get(r, {})), start_pose=tuple(scenario.robot(r).start_pose))
                for r in robots})


class SimulatorIO:
    """Frames from the simulator; commands back into it (a robot given none follows its scripted commands)."""

    def __init__(self, scenario: Scenario) -> None:
        self.sim = Simulator(scenario)
        infos = self.sim.camera_infos()
        self.info = _info(scenario, infos, infos)
        self._pending: dict[str, Command] = {}
        self._started = False
        self._count = 0

    def read(self) -> dict[str, FrameBundle] | None:
        if self._count >= self.sim.scenario.n_ticks:
            return None
        self._count += 1
        if not self._started:
            self._started = True
            return self.sim.reset()
        cmds, self._pending = self._pending, {}
        return self.sim.step(cmds)

    def send(self, robot: str, command: Command) -> None:
        self._pending[robot] = tuple(float(v) for v in command)  # type: ignore[assignment]

    def stop(self, robot: str) -> None:
        self._pending[robot] = (0.0, 0.0, 0.0)

    def close(self) -> None:
        pass


class ReplayIO:
    """Frames from a recorded stream (an iterator of ``{robot: FrameBundle}``), described by its scenario and
    the recording's camera calibrations."""

    def __init__(self, scenario: Scenario, stream: Iterable[Mapping[str, FrameBundle]],
                 cameras: Mapping[str, Mapping[str, CameraInfo]]) -> None:
        self._it: Iterator[Mapping[str, FrameBundle]] = iter(stream)
        self.info = _info(scenario, cameras, cameras)

    def read(self) -> Mapping[str, FrameBundle] | None:
        return next(self._it, None)

    def close(self) -> None:
        pass
