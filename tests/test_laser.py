"""The simulated 2-D laser and thermal camera: ranges against analytic geometry, noise, timing, limits, the
thermal camera's calibration, scenario validation and the record/replay round trip of scans."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception.frames import LaserScan
from perception.mapping.temperature import Radiometry
from sim_fixtures.builder import box, build_scenario, cylinder, human, scenario_dict, tracker
from sim_fixtures.recording import Recorder, open_stream
from sim_fixtures.scenario import ScenarioError
from sim_fixtures.simulator import Simulator, run_stream
from sim_fixtures.validate import problems

ROOM = (8.0, 6.0)
LASER_AT = (0.12, 0.0)  # default mount in the body frame


def _sim(obstacles=(), pose=(2.0, 3.0, 0.0), laser=None, sensors=("laser",), target=(7.6, 0.4), dt=0.1, **kw):
    extra = {"laser": laser} if laser is not None else {}
    sc = build_scenario(target=human([target]), robots=[tracker(pose, sensors=sensors, **extra)],
                        obstacles=list(obstacles), duration_s=2.0, dt_s=dt, **kw)
    return sc, Simulator(sc, render=False)


def _room_ranges(origin, angles) -> np.ndarray:
    """Distance from ``origin`` along each angle to the walls of [0, 8] x [0, 6]."""
    ox, oy = origin
    c, s = np.cos(angles), np.sin(angles)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(c > 1e-12, (ROOM[0] - ox) / c, np.where(c < -1e-12, -ox / c, np.inf))
        ty = np.where(s > 1e-12, (ROOM[1] - oy) / s, np.where(s < -1e-12, -oy / s, np.inf))
    return np.minimum(tx, ty)


def _circle_ranges(origin, angles, centre, radius) -> np.ndarray:
    """Distance along each ray to a circle (inf where the ray misses it)."""
    d = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    o = np.asarray(origin) - np.asarray(centre)
    b = d @ o
    disc = b * b - (o @ o - radius * radius)
    t = -b - np.sqrt(np.maximum(disc, 0.0))
    return np.where((disc >= 0) & (t > 0), t, np.inf)


def _scan(sim) -> LaserScan:
    return sim.reset()["tracker"].scans["laser"]


def test_hokuyo_defaults() -> None:
    _, sim = _sim()
    info = _scan(sim).info
    assert info.n_beams == 1081  # 270 degrees in 0.25 degree steps
    assert info.angle_min == pytest.approx(-math.radians(135.0))
    assert info.angles[-1] == pytest.approx(math.radians(135.0))
    assert info.angle_increment == pytest.approx(math.radians(0.25))
    assert (info.range_min, info.range_max, info.rate_hz) == (0.1, 30.0, 40.0)
    assert sim.laser_infos() == {"tracker": {"laser": info}}


def test_wall_ranges_match_analytic_geometry() -> None:
    _, sim = _sim(laser={"range_noise_m": 0.0}, pose=(2.0, 3.0, 0.3), target=(7.7, 0.3))
    scan = _scan(sim)
    x, y, th = 2.0, 3.0, 0.3
    origin = (x + math.cos(th) * LASER_AT[0], y + math.sin(th) * LASER_AT[0])
    want = _room_ranges(origin, th + scan.info.angles)
    person = _circle_ranges(origin, th + scan.info.angles, (7.7, 0.3), 0.5)  # beams near the person: skip
    keep = ~np.isfinite(person)
    assert keep.sum() > 1000
    assert np.max(np.abs(scan.ranges[keep] - want[keep])) <= 0.0006  # whole millimetres
    assert scan.ranges.dtype == np.float32
    mm = scan.ranges.astype(np.float64) * 1000
    assert np.max(np.abs(mm - np.rint(mm))) < 1e-3  # the sensor reports whole millimetres


def test_cylinder_and_rotated_box_ranges() -> None:
    obstacles = [cylinder((5.0, 3.0), 0.5, 1.0), box((2.0, 5.0), (1.0, 0.4, 1.0), yaw_deg=30.0)]
    _, sim = _sim(obstacles, laser={"range_noise_m": 0.0})
    scan = _scan(sim)
    origin = (2.0 + LASER_AT[0], 3.0)
    a = scan.info.angles
    cyl = _circle_ranges(origin, a, (5.0, 3.0), 0.5)
    hit = np.isfinite(cyl)
    assert 75 < hit.sum() < 85  # 2 asin(0.5 / 2.88) = 20 degrees: 80 beams
    assert np.max(np.abs(scan.ranges[hit] - cyl[hit])) <= 0.0006
    assert scan.ranges[np.argmin(np.abs(a))] == pytest.approx(5.0 - 0.5 - origin[0], abs=0.0006)
    # the box: beams straight up (+y) from (2.12, 3) meet its lower face; solve in the box frame
    up = np.argmin(np.abs(a - math.pi / 2))
    yaw = math.radians(30.0)
    # a ray from the origin along +y meets the box's face -hy: (p - c) . n = -0.2 with n = (-sin, cos)
    n = np.array([-math.sin(yaw), math.cos(yaw)])
    t = (-0.2 - (np.array(origin) - (2.0, 5.0)) @ n) / (np.array([0.0, 1.0]) @ n)
    assert scan.ranges[up] == pytest.approx(t, abs=0.0006)


def test_low_obstacles_are_under_the_scan_plane_and_legs_are_not() -> None:
    _, sim = _sim([box((4.0, 3.0), (0.4, 0.4, 0.1))], laser={"range_noise_m": 0.0}, target=(6.0, 3.0))
    scan = _scan(sim)
    fwd = np.abs(scan.info.angles) < math.radians(8)
    # the 10 cm box is not seen; the person's legs at x = 6 (+- 0.1 m to the side) are, nothing at the box
    assert not np.any(np.abs(scan.ranges[fwd] - (4.0 - 0.2 - 2.12)) < 0.05)
    assert np.any(np.abs(scan.ranges[fwd] - (6.0 - 0.065 - 2.12)) < 0.05)


def test_noise_is_seeded_and_about_the_specified_size() -> None:
    def first(seed):
        sc = build_scenario(target=human([(7.6, 0.4)]), robots=[tracker((2.0, 3.0, 0.0), sensors=("laser",))],
                            duration_s=2.0, dt_s=0.1, seed=seed)
        return np.stack([b["tracker"].scans["laser"].ranges for b in run_stream(sc, max_ticks=6, render=False)])

    a, b, c = first(3), first(3), first(4)
    assert np.array_equal(a, b, equal_nan=True)
    assert not np.array_equal(a, c, equal_nan=True)
    resid = a - np.median(a, axis=0)  # the robot stands still: the spread is the noise
    std = float(np.std(resid[np.isfinite(resid)]))
    assert 0.007 < std < 0.013  # 10 mm specified, rounded to millimetres


def test_returns_outside_the_range_limits_are_nan() -> None:
    _, sim = _sim(laser={"max_range_m": 3.0, "range_noise_m": 0.0})
    scan = _scan(sim)
    want = _room_ranges((2.12, 3.0), scan.info.angles)
    assert np.all(np.isnan(scan.ranges[want > 3.0]))
    assert np.all(np.isfinite(scan.ranges[want < 2.9]))
    assert np.nanmax(scan.ranges) <= 3.0


@pytest.mark.parametrize(("dt", "per_second"), [(0.01, 40), (0.1, 10)])
def test_one_sweep_per_period_or_the_latest_per_tick(dt: float, per_second: int) -> None:
    sc, _ = _sim(dt=dt)
    n = 0
    for bundles in run_stream(sc, max_ticks=int(round(1.0 / dt)), render=False):
        n += "laser" in bundles["tracker"].scans
    assert abs(n - per_second) <= 1


def test_scans_survive_a_record_replay_round_trip(tmp_path) -> None:
    sc, sim = _sim([cylinder((5.0, 3.0), 0.5, 1.0)], sensors=("laser", "thermal"))
    sim = Simulator(sc)
    live = [sim.reset()] + [sim.step() for _ in range(2)]
    with Recorder(tmp_path / "rec", sc.raw, sim.camera_infos(), sc.dt_s) as rec:
        for b in live:
            rec.write(b)
    replayed = list(open_stream(tmp_path / "rec"))
    for a, b in zip(live, replayed, strict=True):
        assert b["tracker"].scans == a["tracker"].scans
        assert np.array_equal(b["tracker"].images["thermal"], a["tracker"].images["thermal"])
    names = sorted(p.name for p in (tmp_path / "rec" / "frames" / "000001").iterdir())
    assert names == ["tracker_scan_laser.png", "tracker_thermal.png"]
    assert open_stream(tmp_path / "rec").cameras["tracker"]["thermal"].temp_range_c == (0.0, 100.0)


def test_thermal_camera_is_flir_a325_like_and_radiometric() -> None:
    sc = build_scenario(target=human([(7.6, 0.4)]), robots=[tracker((2.0, 3.0, 0.0), sensors=("laser", "thermal"))],
                        obstacles=[box((5.0, 3.0), (0.3, 0.8, 2.0), temperature_c=60.0)], duration_s=1.0, dt_s=0.1)
    sim = Simulator(sc)
    info = sim.camera_infos()["tracker"]["thermal"]
    assert (info.width, info.height, info.modality) == (320, 240, "thermal")
    assert 2 * math.degrees(math.atan(160 / info.fx)) == pytest.approx(25.0)
    assert 2 * math.degrees(math.atan(120 / info.fy)) == pytest.approx(19.0, abs=0.2)
    img = sim.reset()["tracker"].images["thermal"]
    temps = Radiometry.from_info(info).to_celsius(img)
    centre = temps[100:140, 140:180]  # the hot plate fills the middle of the view
    assert float(np.median(centre)) == pytest.approx(60.0, abs=1.5)
    assert float(np.median(temps[:, :20])) < 30.0  # walls beside it near ambient


def test_laser_and_thermal_settings_are_validated() -> None:
    raw = scenario_dict(target=human([(7.0, 1.0)]), robots=[tracker((2.0, 3.0, 0.0), sensors=("laser",))])
    raw["robots"][0]["laser"] = {"fov_degs": 180}
    assert problems(raw) == ["robots[0].laser.fov_degs: unknown key (did you mean 'fov_deg'?)"]
    raw["robots"][0]["laser"] = {"min_range_m": 5.0, "max_range_m": 2.0}
    assert problems(raw) == ["robots[0].laser: min_range_m (5.0) must be below max_range_m (2.0)"]
    raw["robots"][0]["sensors"] = ["stereo"]
    raw["robots"][0]["laser"] = {"rate_hz": 20}
    (msg,) = problems(raw)
    assert msg.startswith("robots[0].laser: settings for the 'laser' sensor, but this robot's sensors are")
    raw["robots"][0] = tracker((2.0, 3.0, 0.0), sensors=("thermal",), thermal={"temp_range_c": [50, 10]})
    assert problems(raw) == ["robots[0].thermal.temp_range_c: the coldest temperature (50 degC) must be below "
                             "the hottest (10 degC)"]
    raw["robots"][0] = tracker((2.0, 3.0, 0.0), waypoints_m=[[4.0, 3.0], [9.0, 3.0]])
    raw["world"]["obstacles"] = [box((4.0, 3.0), (1.0, 1.0, 1.0))]
    found = problems(raw)
    assert any(p.startswith("robots[0].waypoints_m[0]: [4.0, 3.0] puts robot 'tracker' inside obstacle 0")
               for p in found)
    assert any(p.startswith("robots[0].waypoints_m[1]: [9.0, 3.0] puts robot 'tracker'") for p in found)
    with pytest.raises(ScenarioError):
        build_scenario(target=human([(7.0, 1.0)]), robots=[tracker((2.0, 3.0, 0.0), waypoints_m=[[1.0]])])
