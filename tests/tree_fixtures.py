"""A short scripted run in which the robot locks onto a still target, then loses it (detector and tracker
told to fail from tick 12) and starts its recovery: the tree goes through success, failure and running
branches, which the tree-log and replay tests read back."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import py_trees

from app.config import mission_config
from app.mission import run_mission
from app.robot_runner import build_context, make_robot_run, tick_robot
from sim_fixtures.builder import build_scenario, robot_target, tracker
from sim_fixtures.scripted import ScriptedDetector, ScriptedTracker
from sim_fixtures.simulator import Simulator

LOSE_AT = 12
SETTINGS = {"recovery": {"go_to_last_known_s": 1.0, "search_s": 1.0}}


def scenario(duration_s: float = 3.0):
    return build_scenario(target=robot_target([(4.0, 3.0), (4.0, 3.0)], loop=False), robots=[tracker((1.5, 3.0, 0.0))],
                          duration_s=duration_s, dt_s=1 / 15, size_m=(8.0, 6.0))


def _scripted() -> tuple[ScriptedDetector, ScriptedTracker]:
    det = ScriptedDetector(label="robot", drop=lambda tick: tick >= LOSE_AT)
    return det, ScriptedTracker(det, fail=lambda tick: tick >= LOSE_AT)


def path_of(node: py_trees.behaviour.Behaviour) -> str:
    """The node's path by its parents' names, worked out here independently of app.tree_log."""
    names = []
    while node is not None:
        names.append(node.name)
        node = node.parent
    return "/".join(reversed(names))


def drive(n_ticks: int) -> list[tuple[dict[str, Any], dict[str, str]]]:
    """Tick the mission tree by hand; per tick the trace line and the SnapshotVisitor's statuses by path
    (a node it did not visit is INVALID)."""
    py_trees.blackboard.Blackboard.clear()
    sc, (det, trk) = scenario(), _scripted()
    sim = Simulator(sc)
    bundles = sim.reset()
    cfg = mission_config(SETTINGS)
    run = make_robot_run(build_context("tracker", sim.camera_infos()["tracker"][cfg.camera], cfg, "robot",
                                       sc.robots[0].start_pose, det, lambda: trk))
    out = []
    for _ in range(n_ticks):
        b = bundles["tracker"]
        det.see(b)
        line = tick_robot(run, b)
        expected = {path_of(n): run.snapshot.visited.get(n.id, py_trees.common.Status.INVALID).value
                    for n in run.tree.root.iterate()}
        out.append((line, expected))
        bundles = sim.step({"tracker": tuple(line["cmd"])})
    return out


def write_trace(path: Path, duration_s: float = 3.0) -> list[dict[str, Any]]:
    """The same run through ``run_mission``, writing a trace file; returns its lines."""
    det, trk = _scripted()
    lines: list[dict[str, Any]] = []
    run_mission(scenario(duration_s), mission_config(SETTINGS), trace=path, detector_factory=lambda r: det,
                tracker_factory=lambda r: (lambda: trk), before_tick=lambda r, b: det.see(b),
                on_tick=lambda ln, b: lines.extend(ln.values()))
    return lines
