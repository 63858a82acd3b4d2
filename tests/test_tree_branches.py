"""Each branch of the mission tree alone, on scripted fixture streams whose detector and tracker answers
are set by the test: lock, re-initialisation, lost, go to last known and search, stale frames.

The assertions are about what the robot does (its mode, its commands, where it drives), not about
the tree's internals.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.config import mission_config
from app.mission import run_mission
from sim_fixtures.builder import build_scenario, robot_target, tracker
from sim_fixtures.scripted import ScriptedDetector, ScriptedTracker
from sim_fixtures.simulator import Simulator


def _scenario(target_wps, duration_s: float, start=(1.5, 3.0, 0.0), **kw):
    return build_scenario(target=robot_target(target_wps, speed=0.3, loop=False), robots=[tracker(start)],
                          duration_s=duration_s, dt_s=1 / 15, size_m=(9.0, 6.0), **kw)


def _run(sc, detector: ScriptedDetector, trk: ScriptedTracker | None = None, source=None, cameras=None, **cfg):
    lines = []
    out = run_mission(sc, mission_config(cfg), detector_factory=lambda r: detector, cameras=cameras,
                      tracker_factory=(lambda r: (lambda: trk)) if trk else None,
                      before_tick=lambda r, b: detector.see(b), source=source,
                      on_tick=lambda ln, b: lines.extend(ln.values()))
    return out, lines


def test_waits_still_for_a_first_detection_then_locks_and_turns_to_the_target() -> None:
    sc = _scenario([(4.5, 4.2)], 3.0)
    det = ScriptedDetector(label="robot", drop=lambda tick: tick < 10)
    out, lines = _run(sc, det)
    assert all(ln["mode"] == "detecting" and ln["cmd"] == [0.0, 0.0, 0.0] for ln in lines[:10])
    assert lines[10]["target_source"] == "detector"
    assert all(ln["target_source"] in ("tracker", "detector") for ln in lines[11:])
    bearing = math.atan2(4.2 - 3.0, 4.5 - 1.5)
    assert lines[12]["cmd"][2] > 0.1, "turns left toward the target"
    assert abs(math.remainder(lines[-1]["robot_pose_gt"][2] - bearing, 2 * math.pi)) < 0.15
    assert out["estimate_coverage"] > 0.6 and out["rmse_m"] < 0.15


def test_a_track_that_slides_off_the_target_is_reinitialised_from_detection() -> None:
    sc = _scenario([(4.5, 3.0)], 3.0)
    det = ScriptedDetector(label="robot")
    trk = ScriptedTracker(det, jump=lambda tick: (20.0, 300.0, 40.0, 40.0) if 15 <= tick < 18 else None)
    out, lines = _run(sc, det, trk, **{"tracking": {"confirm_every": 1000}})
    sources = [ln["target_source"] for ln in lines]
    assert "reinit" in sources[15:19], "verification failed and detection re-initialised the tracker"
    assert trk.inits >= 2
    assert out["counters"]["reinitialisations"] >= 1
    assert all(ln["target_box"] is not None for ln in lines), "the target was never given up"


def test_lost_target_goes_to_last_known_position_then_searches_then_reports_lost() -> None:
    sc = _scenario([(4.0, 3.0), (4.0, 3.0)], 24.0)
    det = ScriptedDetector(label="robot", drop=lambda tick: tick >= 20)
    trk = ScriptedTracker(det, fail=lambda tick: tick >= 20)
    out, lines = _run(sc, det, trk, **{"recovery": {"go_to_last_known_s": 4.0, "search_s": 10.0},
                                       "follow": {"standoff_m": 2.2, "min_distance_m": 1.0}})
    modes = [ln["mode"] for ln in lines]
    first = {m: modes.index(m) for m in ("going_to_last_known", "searching", "lost") if m in modes}
    assert list(first) == ["going_to_last_known", "searching", "lost"], first
    start = np.array(lines[20]["robot_pose_gt"][:2])
    at_search = np.array(lines[first["searching"]]["robot_pose_gt"][:2])
    assert np.linalg.norm(at_search - [4.0, 3.0]) < np.linalg.norm(start - [4.0, 3.0]), "drove toward it"
    yaw_rates = [abs(ln["cmd"][2]) for ln in lines[first["searching"]:first["lost"]]]
    assert min(yaw_rates) > 0.3, "turns while searching"
    lost_turn = [0.0, 0.0, 0.3]  # recovery.lost_yaw_rps: it keeps watching, turning in place
    assert all(ln["cmd"] == lost_turn for ln in lines[first["lost"] + 1:]), "turns in place once lost"
    assert out["collisions"] == 0


def test_the_robot_stops_when_frames_go_stale_and_resumes_after() -> None:
    sc = _scenario([(4.5, 3.8)], 4.0)
    det = ScriptedDetector(label="robot")
    sim = Simulator(sc)

    def source():  # ticks 20-34 deliver frames without their camera images (a camera driver hiccup)
        yield sim.reset()
        while True:
            bundles = sim.step({"tracker": (0.0, 0.0, 0.0)})
            if 20 <= sim.tick < 35:
                for b in bundles.values():
                    b.images.clear()
            yield bundles

    out, lines = _run(sc, det, source=source(), cameras=sim.camera_infos())
    timeout_ticks = int(math.ceil(0.5 * 15))
    assert all(ln["mode"] != "stopped" for ln in lines[:20])
    stopped = [ln for ln in lines[20 + timeout_ticks + 1:35]]
    assert stopped and all(ln["mode"] == "stopped" and ln["cmd"] == [0.0, 0.0, 0.0] for ln in stopped)
    assert lines[-1]["mode"] != "stopped"
    assert out["counters"]["skipped_frames"] == 15


@pytest.mark.parametrize("bad", [{"follow": {"standof_m": 2}}, {"tracking": {"tracker": "kfc"}},
                                 {"follow": {"standoff_m": 0.5, "min_distance_m": 0.8}}])
def test_a_bad_mission_config_is_refused_before_anything_runs(bad) -> None:
    from app.config import ConfigError

    with pytest.raises(ConfigError) as exc:
        mission_config(bad)
    assert exc.value.problems
