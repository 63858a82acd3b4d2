"""Localisation EKF on the simulator: odometry with slip, a biased gyro and noisy 10 Hz marker fixes."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.frames import MarkerPose
from perception.localisation import Localiser, LocaliserConfig, motion_model, wrap_angle
from sim_fixtures.builder import build_scenario, human, tracker
from sim_fixtures.simulator import Simulator

LOOP = [[0.0, 0.3, 0.0, 0.3], [20.0, 0.1, 0.25, -0.3], [40.0, 0.3, 0.0, 0.3]]  # circles, crossing theta = +-pi
LINE = [[0.0, 0.25, 0.0, 0.0]]  # from (1, 3) along +x: on a circle a heading error's effect comes and goes
LINE_START = (1.0, 3.0, 0.0)


def make_sim(duration: float, seed: int = 2, commands=None, start=(4.0, 2.0, 0.0), **noise) -> Simulator:
    sc = build_scenario(target=human([(0.5, 0.5), (1.0, 0.5)]),
                        robots=[tracker(start, commands=commands or LOOP, noise=noise)],
                        duration_s=duration, seed=seed)
    return Simulator(sc, render=False)


@dataclass
class Trace:
    t: list[float] = field(default_factory=list)
    err: list[float] = field(default_factory=list)  # filter position error
    odo_err: list[float] = field(default_factory=list)
    nees: list[float] = field(default_factory=list)
    pos_std: list[float] = field(default_factory=list)
    stale: list[bool] = field(default_factory=list)
    accepted: list[bool] = field(default_factory=list)


def drive(sim: Simulator, loc: Localiser | None = None, config: LocaliserConfig | None = None, marker=None,
          odometry=None, imu=None) -> tuple[Localiser, Trace]:
    """Run the whole scenario; ``marker`` / ``odometry`` / ``imu`` map (t, value) to what the filter is given."""
    b = sim.reset()["tracker"]
    loc = loc or Localiser(b.truth.robot_pose, config)
    tr = Trace()
    first = True
    while first or not sim.done:
        if not first:
            b = sim.step()["tracker"]
        first = False
        o = b.odometry if odometry is None else odometry(b.t, b.odometry)
        i = b.imu if imu is None else imu(b.t, b.imu)
        m = b.marker if marker is None else marker(b.t, b.marker, b.truth.robot_pose)
        loc.predict(b.t, o, i)
        tr.accepted.append(loc.update_marker(b.t, m))
        truth = np.array(b.truth.robot_pose)
        d = truth - loc.pose
        d[2] = wrap_angle(d[2])
        tr.t.append(b.t)
        tr.err.append(float(np.hypot(d[0], d[1])))
        tr.odo_err.append(float(np.hypot(b.odometry.x - truth[0], b.odometry.y - truth[1])))
        tr.nees.append(float(d @ np.linalg.solve(loc.cov, d)))
        tr.pos_std.append(loc.position_std())
        tr.stale.append(loc.stale(b.t))
    return loc, tr


@pytest.fixture(scope="module")
def long_run():
    sim = make_sim(60.0, wheel_slip=0.08, gyro_bias_rps=0.02)
    loc, tr = drive(sim)
    return sim, loc, tr


def test_filter_beats_drifting_odometry(long_run):
    _, loc, tr = long_run
    err = np.array(tr.err)
    rmse = float(np.sqrt(np.mean(err ** 2)))
    assert max(tr.odo_err) > 0.1  # odometry drifts with slip (0.27 m here)
    assert rmse < 0.03  # ~0.006 m: about half the marker noise
    assert err.max() < 0.05
    assert loc.stats.accepted > 550 and loc.stats.reinitialised == 0
    assert not any(tr.stale)


def test_gyro_bias_is_estimated(long_run):
    sim, loc, _ = long_run
    true_bias = sim.robots["tracker"].imu.gyro_bias
    assert abs(true_bias) > 0.005  # the drawn bias is worth estimating (-0.0103 rad/s)
    assert loc.gyro_bias == pytest.approx(true_bias, abs=0.002)
    assert abs(loc.gyro_bias - true_bias) < 4 * loc.gyro_bias_std


def test_nees_is_consistent(long_run):
    _, loc, tr = long_run
    nees = float(np.mean(tr.nees[15:]))  # after the first second
    assert 1.5 < nees < 6.0  # dimension 3
    # about 1 % of genuine fixes fall outside the 99 % gate
    assert loc.stats.rejected / (loc.stats.accepted + loc.stats.rejected) < 0.03


def test_outlier_fix_is_rejected():
    sim = make_sim(12.0)
    bad_ticks: set[float] = set()

    def marker(t, m, _truth):
        if m is not None and 5.0 <= t < 10.0 and round(t * 10) % 20 == 0:  # every 2 s, 1 m off
            bad_ticks.add(t)
            return MarkerPose(m.x + 1.0, m.y, m.theta)
        return m

    loc, tr = drive(sim, marker=marker)
    assert len(bad_ticks) >= 2
    for t, ok in zip(tr.t, tr.accepted, strict=True):
        if t in bad_ticks:
            assert not ok
    assert loc.stats.rejected >= len(bad_ticks)
    assert max(tr.err) < 0.05


def test_without_markers_the_filter_predicts_and_its_covariance_grows():
    sim = make_sim(20.0, commands=LINE, start=LINE_START, wheel_slip=0.05, marker_rate_hz=1e-3)  # one fix at t = 0
    cfg = LocaliserConfig(initial_xy_std_m=0.01, initial_theta_std_rad=0.01)
    loc, tr = drive(sim, config=cfg)
    assert loc.stats.accepted == 1
    std = np.array(tr.pos_std)
    assert std[-1] > 10 * std[15]
    assert np.all(np.diff(std[::15]) > 0)  # grows every second
    # the claimed uncertainty covers the real error, and the filter is no worse than odometry by much
    assert tr.err[-1] < 3 * std[-1]
    assert tr.err[-1] < tr.odo_err[-1] + 0.1
    t_stale = tr.t[tr.stale.index(True)]
    assert cfg.marker_timeout_s < t_stale < 15.0


def test_markers_switched_off_then_on_again():
    sim = make_sim(20.0, commands=LINE, start=LINE_START, wheel_slip=0.05)
    off = (4.0, 16.0)

    def marker(t, m, _truth):
        return None if off[0] <= t < off[1] else m

    loc, tr = drive(sim, config=LocaliserConfig(stale_position_std_m=0.02), marker=marker)
    t = np.array(tr.t)
    std = np.array(tr.pos_std)
    assert std[np.searchsorted(t, off[1]) - 1] > 5 * std[np.searchsorted(t, off[0])]
    assert any(tr.stale)
    assert not tr.stale[-1]
    assert max(tr.err[-30:]) < 0.03  # fixes pull it back within a couple of seconds
    assert loc.stats.reinitialised == 0


def test_imu_silent_falls_back_to_wheel_yaw_rate():
    sim = make_sim(20.0, wheel_slip=0.05, gyro_bias_rps=0.02)
    loc, tr = drive(sim, imu=lambda t, i: None)
    assert loc.stats.imu_fallbacks >= 299
    assert float(np.sqrt(np.mean(np.square(tr.err)))) < 0.03


def test_odometry_outage_holds_then_stops_and_grows_uncertainty():
    sim = make_sim(14.0, wheel_slip=0.05)
    gap = (5.0, 7.0)
    loc, tr = drive(sim, odometry=lambda t, o: None if gap[0] <= t < gap[1] else o,
                    marker=lambda t, m, _truth: None if gap[0] <= t < gap[1] + 0.5 else m)
    t = np.array(tr.t)
    i0, i1 = np.searchsorted(t, gap[0]), np.searchsorted(t, gap[1]) - 1
    assert not tr.stale[i0 - 1]
    assert tr.stale[i1]  # odometry silent longer than the timeout
    assert loc.stats.odometry_timeouts >= int((gap[1] - gap[0] - loc.config.odometry_timeout_s) * 15) - 1
    assert tr.pos_std[i1] > 0.3  # the robot may have gone anywhere at its speed
    assert tr.err[i1] < 3 * tr.pos_std[i1]
    assert not tr.stale[-1]
    assert max(tr.err[-30:]) < 0.03


def test_consistent_rejections_reinitialise_a_lost_filter():
    """Wrong start pose (1.5 m off): fixes are gated out at first, but agree with each other, so it jumps."""
    sim = make_sim(8.0)
    start = sim.scenario.robots[0].start_pose
    loc = Localiser((start[0] + 1.5, start[1], start[2]), LocaliserConfig(initial_xy_std_m=0.02))
    loc, tr = drive(sim, loc=loc)
    assert loc.stats.reinitialised == 1
    assert loc.stats.rejected >= loc.config.reinit_after_rejections
    assert max(tr.err[-60:]) < 0.03


def test_scattered_outliers_do_not_reinitialise():
    rng = np.random.default_rng(5)
    sim = make_sim(10.0)

    def marker(t, m, _truth):
        if m is None or t < 2.0:
            return m
        jump = rng.uniform(-3, 3, 2)  # every fix an outlier in a different place
        return MarkerPose(m.x + jump[0] + math.copysign(1.0, jump[0]), m.y + jump[1], m.theta)

    loc, tr = drive(sim, marker=marker)
    assert loc.stats.reinitialised == 0
    assert loc.stats.rejected >= 70


@given(st.floats(-1e4, 1e4, allow_nan=False))
def test_wrap_angle(a):
    w = wrap_angle(a)
    assert -math.pi < w <= math.pi
    assert math.isclose(math.remainder(w - a, 2 * math.pi), 0.0, abs_tol=1e-9)


@settings(max_examples=60, deadline=None)
@given(st.tuples(st.floats(-10, 10), st.floats(-10, 10), st.floats(-3.1, 3.1), st.floats(-0.05, 0.05)),
       st.floats(-1, 1), st.floats(-1, 1), st.floats(-2, 2), st.floats(0.01, 0.5), st.booleans())
def test_motion_model_jacobians(state, vx, vy, rate, dt, gyro):
    s0 = np.array(state)
    _, f, g = motion_model(s0, vx, vy, rate, dt, gyro)

    def step(s, u):
        out = motion_model(s, u[0], u[1], u[2], dt, gyro)[0]
        out[2] = s0[2] + wrap_angle(out[2] - s0[2])  # unwrapped around the start, for differencing
        return out

    u0, h = np.array([vx, vy, rate]), 1e-6
    num_f = np.stack([(step(s0 + h * e, u0) - step(s0 - h * e, u0)) / (2 * h) for e in np.eye(4)], axis=1)
    num_g = np.stack([(step(s0, u0 + h * e) - step(s0, u0 - h * e)) / (2 * h) for e in np.eye(3)], axis=1)
    np.testing.assert_allclose(f, num_f, atol=1e-6)
    np.testing.assert_allclose(g, num_g, atol=1e-6)
