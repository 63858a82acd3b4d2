"""A recorded fixture stream replays exactly the frames the live simulator yields."""

from __future__ import annotations

import numpy as np
import pytest

from sim_fixtures.builder import box, build_scenario, human, robot_target, tracker
from sim_fixtures.recording import Recorder, RecordingError, open_stream
from sim_fixtures.scenario import ScenarioError, load_scenario
from sim_fixtures.simulator import Simulator, run_stream


def _assert_same(a, b) -> None:
    assert a.keys() == b.keys()
    for name in a:
        x, y = a[name], b[name]
        assert x.meta() == y.meta()
        assert x.images.keys() == y.images.keys()
        for cam in x.images:
            assert x.images[cam].dtype == y.images[cam].dtype
            np.testing.assert_array_equal(x.images[cam], y.images[cam])
        if x.depth is None:
            assert y.depth is None
        else:
            np.testing.assert_array_equal(np.isnan(x.depth), np.isnan(y.depth))
            np.testing.assert_array_equal(np.nan_to_num(x.depth), np.nan_to_num(y.depth))


def test_replay_equals_live_stereo(tmp_path) -> None:
    sc = build_scenario(target=robot_target([(4.0, 2.0), (5.0, 4.0)], speed=0.5),
                        robots=[tracker((1.0, 3.0, 0.0), commands=[[0.0, 0.2, 0.0, 0.1]])],
                        obstacles=[box((3.0, 4.5), (0.5, 0.5, 0.8))], duration_s=1.0)
    live = list(run_stream(sc))
    sim = Simulator(sc)
    with Recorder(tmp_path / "rec", sc.raw, sim.camera_infos(), sc.dt_s) as rec:
        for bundles in run_stream(sc):
            rec.write(bundles)
    replayed = list(open_stream(tmp_path / "rec"))
    assert len(replayed) == len(live) == sc.n_ticks
    for a, b in zip(live, replayed, strict=True):
        _assert_same(a, b)


def test_replay_equals_live_thermal_two_robots(tmp_path) -> None:
    sc = load_scenario("tmf_two_robots")
    live = list(run_stream(sc, max_ticks=3))
    with Recorder(tmp_path / "rec", sc.raw, Simulator(sc).camera_infos(), sc.dt_s) as rec:
        for bundles in live:
            rec.write(bundles)
    for a, b in zip(live, open_stream(tmp_path / "rec"), strict=True):
        _assert_same(a, b)


def test_truncated_recording_reports_the_frame_and_keeps_the_prefix(tmp_path) -> None:
    sc = build_scenario(target=human([(4.0, 3.0)]), robots=[tracker((1.0, 3.0, 0.0))], duration_s=0.4)
    with Recorder(tmp_path / "rec", sc.raw, Simulator(sc).camera_infos(), sc.dt_s) as rec:
        for bundles in run_stream(sc):
            rec.write(bundles)
    victim = tmp_path / "rec" / "frames" / "000004" / "tracker_left.png"
    victim.write_bytes(victim.read_bytes()[:1000])
    src = open_stream(tmp_path / "rec", strict=False)
    good = list(src)
    assert len(good) == 4
    assert "tick 4" in str(src.errors[0]) and "tracker_left.png" in str(src.errors[0])
    with pytest.raises(RecordingError, match="tick 4"):
        list(open_stream(tmp_path / "rec"))


def test_scripted_scenario_is_validated() -> None:
    with pytest.raises(ScenarioError) as exc:
        build_scenario(target=human([(40.0, 3.0)]), robots=[tracker((1.0, 3.0, 0.0))])
    assert any("target.waypoints_m[0]" in p for p in exc.value.problems)
