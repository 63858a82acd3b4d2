"""Constant-velocity target filter: convergence, coasting, gating, re-initialisation and consistency."""

from __future__ import annotations

import math

import numpy as np
import pytest
from filterpy.common import Q_discrete_white_noise
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.target_filter import TargetFilter, TargetFilterConfig

DT = 1 / 15
SIGMA = 0.1  # measurement noise, m (what projection gives at ~3 m)
R = np.eye(2) * SIGMA ** 2


def cv_truth(t: float, p0=(1.0, 2.0), v=(0.5, 0.3)) -> np.ndarray:
    return np.array([p0[0] + v[0] * t, p0[1] + v[1] * t])


def feed(kf: TargetFilter, times, truth, rng, sigma=SIGMA):
    out = []
    for t in times:
        z = truth(t) + sigma * rng.standard_normal(2)
        ok = kf.update(t, z, np.eye(2) * sigma ** 2)
        out.append((t, ok, kf.estimate()[0].copy()))
    return out


def test_converges_on_constant_velocity():
    rng = np.random.default_rng(0)
    kf = TargetFilter()
    times = np.arange(0, 20, DT)
    hist = feed(kf, times, cv_truth, rng)
    err = np.array([est - cv_truth(t) for t, _, est in hist if t > 3.0])
    rmse = float(np.sqrt(np.mean(np.sum(err ** 2, axis=1)) / 2))  # per axis, comparable with SIGMA
    assert rmse < 0.5 * SIGMA  # ~0.035 m against 0.1 m measurement noise
    v_std = np.sqrt(np.diag(kf.state_cov)[2:])  # ~0.1 m/s: accel_std 0.5 lets a person change pace quickly
    assert np.all(np.abs(kf.velocity - [0.5, 0.3]) < 3 * v_std)
    assert kf.stats.rejected <= 3  # ~1 % fall outside a 99 % gate
    assert kf.stats.reinitialised == 0


def test_predicts_through_a_gap_without_changing_state():
    rng = np.random.default_rng(1)
    kf = TargetFilter()
    feed(kf, np.arange(0, 10, DT), cv_truth, rng)
    before = kf.state.copy(), kf.state_cov.copy()
    t_last = kf.t
    mean, cov = kf.predict(t_last + 2.0)
    np.testing.assert_array_equal(kf.state, before[0])
    np.testing.assert_array_equal(kf.state_cov, before[1])
    err = mean - cv_truth(t_last + 2.0)
    assert np.hypot(*err) < 0.3  # 0.17 m here; the filter claims ~1 m (1 sigma): a person may turn in 2 s
    assert float(err @ np.linalg.solve(cov, err)) < 9.21
    assert np.all(np.linalg.eigvalsh(cov) > np.linalg.eigvalsh(kf.estimate()[1]))  # coasting grows uncertainty
    assert kf.time_since_update(t_last + 2.0) == pytest.approx(2.0)
    assert not kf.lost(t_last + 2.0)
    assert kf.lost(t_last + kf.config.max_coast_s + 0.1)
    # the measurement after the gap is accepted and snaps the track back
    assert kf.update(t_last + 2.0, cv_truth(t_last + 2.0), R)


def test_rejects_a_3m_outlier():
    rng = np.random.default_rng(2)
    kf = TargetFilter()
    feed(kf, np.arange(0, 5, DT), cv_truth, rng)
    state = kf.state.copy()
    t = kf.t + DT
    assert not kf.update(t, cv_truth(t) + [3.0, 0.0], R)
    assert kf.stats.rejected >= 1
    np.testing.assert_allclose(kf.state[:2], state[:2] + DT * state[2:], atol=1e-12)  # predicted, not pulled
    assert kf.update(t + DT, cv_truth(t + DT), R)


def test_reinitialises_after_a_real_jump():
    rng = np.random.default_rng(3)
    kf = TargetFilter()
    feed(kf, np.arange(0, 5, DT), cv_truth, rng)
    t0 = kf.t

    def jumped(t):
        return cv_truth(t) + [0.0, 3.0]  # e.g. the association was wrong and now is right

    hist = feed(kf, t0 + DT * np.arange(1, 40), jumped, rng)
    n = kf.config.reinit_after
    assert [ok for _, ok, _ in hist[:n]] == [False] * n
    assert kf.stats.reinitialised == 1
    assert all(ok for _, ok, _ in hist[n:])
    t_end, _, est = hist[-1]
    assert np.hypot(*(est - jumped(t_end))) < 0.15
    np.testing.assert_allclose(kf.velocity, [0.5, 0.3], atol=0.35)  # the restart fitted the rejected run


def test_scattered_outliers_do_not_reinitialise():
    rng = np.random.default_rng(4)
    kf = TargetFilter()
    feed(kf, np.arange(0, 5, DT), cv_truth, rng)
    t = kf.t
    for k in range(30):
        t += DT
        if k % 2:
            kf.update(t, cv_truth(t) + SIGMA * rng.standard_normal(2), R)
        else:  # clutter far away, each time somewhere else
            off = rng.uniform(2.0, 4.0) * np.array([math.cos(k), math.sin(k)])
            assert not kf.update(t, cv_truth(t) + off, R)
    assert kf.stats.reinitialised == 0
    assert np.hypot(*(kf.estimate()[0] - cv_truth(t))) < 0.15


def test_an_occluder_in_front_of_the_track_never_takes_it_over():
    """The box a person walks behind fills the lower part of their box: the depth there ranges the occluder, on
    the target's line of sight and 1.5 m nearer, the same every tick. Seen from the sensor it is in front of the
    track: rejected, and no run of them restarts the track there. Without the sensor's position it would."""
    rng = np.random.default_rng(5)
    sensor = np.array([-3.0, 0.0])
    for origin, taken_over in ((sensor, False), (None, True)):
        kf = TargetFilter()
        feed(kf, np.arange(0, 5, DT), cv_truth, rng)
        t = kf.t
        target = kf.predict(t + DT)[0]
        occluder = sensor + (target - sensor) * (1.0 - 1.5 / float(np.hypot(*(target - sensor))))
        for _ in range(3 * kf.config.reinit_after):
            t += DT
            assert not kf.update(t, occluder + 0.01 * rng.standard_normal(2), R, origin=origin) or taken_over
        assert (kf.stats.reinitialised == 1) == taken_over
        assert kf.stats.occluded == (0 if taken_over else 3 * kf.config.reinit_after)
        if not taken_over:  # the person steps out from behind it (1 s on): the track takes them straight back
            assert kf.update(t + DT, cv_truth(t + DT), R, origin=sensor)


def test_a_target_that_stops_or_turns_back_is_no_occluder():
    """The end of an out-and-back walk: the person stops, then walks back toward the sensor, while the prediction
    runs on. Their measurements are nearer than the prediction, on its line of sight, but no nearer than the
    last accepted one plus a walk since: no occluder; the run of them restarts the track as before."""
    rng = np.random.default_rng(7)
    kf = TargetFilter()
    sensor, sigma = np.array([-3.0, 0.0]), 0.02
    feed(kf, np.arange(0, 5, DT), lambda t: cv_truth(t, v=(1.2, 0.0)), rng, sigma=sigma)  # walking away
    t_end = kf.t
    stop = cv_truth(t_end, v=(1.2, 0.0))
    ok = []
    for k in range(1, 30):
        t = t_end + k * DT
        toward = (sensor - stop) / float(np.hypot(*(sensor - stop)))
        z = stop + toward * max(0.0, (k - 8) * DT * 1.2)  # stands 0.5 s, then walks back at 1.2 m/s
        ok.append(kf.update(t, z + sigma * rng.standard_normal(2), np.eye(2) * sigma ** 2, origin=sensor))
    assert kf.stats.occluded == 0 and kf.stats.reinitialised >= 1 and all(ok[-10:])  # stopping, turning back


def test_in_front_needs_a_jump_nearer_on_the_line_of_sight() -> None:
    kf = TargetFilter()
    feed(kf, np.arange(0, 5, DT), cv_truth, np.random.default_rng(6))
    t, z = kf.last_z
    sensor = np.array([-3.0, 0.0])
    toward = (z - sensor) / float(np.hypot(*(z - sensor)))
    side = np.array([-toward[1], toward[0]])
    assert kf.in_front(z - 1.0 * toward, sensor, t + DT)
    assert not kf.in_front(z - 0.3 * toward, sensor, t + DT)  # within the margin plus a walk in one tick
    assert not kf.in_front(z - 1.0 * toward, sensor, t + 0.5)  # half a second on, 1 m nearer: it could walk that
    assert not kf.in_front(z + 1.0 * toward, sensor, t + DT)  # behind it
    assert not kf.in_front(z - 1.0 * toward + 1.0 * side, sensor, t + DT)  # nearer, but off its line of sight
    assert not kf.in_front(z - 1.0 * toward, [math.nan, 0.0], t + DT)


def test_initialise_reset_and_coast_limit():
    kf = TargetFilter(TargetFilterConfig(max_coast_s=1.0))
    assert kf.estimate() is None and kf.velocity is None
    assert kf.time_since_update(0.0) == math.inf
    with pytest.raises(RuntimeError):
        kf.predict(0.0)
    assert kf.update(0.0, [1.0, 1.0], R)
    mean, cov = kf.estimate()
    np.testing.assert_allclose(mean, [1.0, 1.0])
    np.testing.assert_allclose(cov, R)
    assert kf.update(2.0, [5.0, 5.0], R)  # coasted past max_coast_s: the track restarts where it is seen
    assert kf.stats.initialised == 2
    np.testing.assert_allclose(kf.estimate()[0], [5.0, 5.0])
    kf.reset()
    assert kf.estimate() is None
    assert kf.update(3.0, [0.0, 0.0], R)
    assert kf.stats.initialised == 3
    assert not kf.update(3.1, [np.nan, 0.0], R)


def test_nees_is_consistent():
    """Truth drawn from the filter's own model (white acceleration): mean NEES equals the dimension."""
    rng = np.random.default_rng(5)
    cfg = TargetFilterConfig()
    f = np.eye(4)
    f[0, 2] = f[1, 3] = DT
    q = Q_discrete_white_noise(2, DT, cfg.accel_std_mps2 ** 2, block_size=2, order_by_dim=False)
    nees4, nees2 = [], []
    for _ in range(20):
        kf = TargetFilter(cfg)
        x = np.array([2.0, 1.0, 0.4, -0.2])
        for k in range(150):
            t = k * DT
            if k:
                x = f @ x + rng.multivariate_normal(np.zeros(4), q)
            kf.update(t, x[:2] + SIGMA * rng.standard_normal(2), R)
            if k >= 30:
                e = x - kf.state
                nees4.append(float(e @ np.linalg.solve(kf.state_cov, e)))
                nees2.append(float(e[:2] @ np.linalg.solve(kf.state_cov[:2, :2], e[:2])))
    assert 2.0 < np.mean(nees4) < 8.0
    assert 1.0 < np.mean(nees2) < 4.0


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 0.5), st.floats(-20, 20), st.floats(-20, 20), st.floats(0.01, 1.0)),
                min_size=1, max_size=30))
def test_covariance_stays_symmetric_positive_definite(steps):
    kf = TargetFilter()
    t = 0.0
    for dt, x, y, s in steps:
        t += dt
        kf.update(t, [x, y], np.eye(2) * s * s)
        p = kf.state_cov
        np.testing.assert_allclose(p, p.T, atol=1e-12)
        assert np.all(np.linalg.eigvalsh(p) > 0)
        assert np.all(np.isfinite(kf.state))
        mean, cov = kf.predict(t + 1.0)
        assert np.all(np.linalg.eigvalsh(cov - kf.state_cov[:2, :2]) > -1e-12)  # prediction only adds uncertainty



def test_the_predicted_velocity_is_the_state_s_and_grows_less_sure_with_time() -> None:
    f = TargetFilter()
    for k in range(20):
        f.update(k / 15, np.array([k / 15, 0.5 * k / 15]), np.eye(2) * 0.01)
    v0, c0 = f.predict_velocity(f.t)
    v1, c1 = f.predict_velocity(f.t + 1.0)
    assert np.allclose(v0, f.velocity) and np.allclose(v1, f.velocity)
    assert np.allclose(c0, f.state_cov[2:, 2:])
    assert np.all(np.diag(c1) > np.diag(c0))
    # the velocity block of F P F' + Q over 1 s: P's own velocity block plus Q's (F keeps the velocity)
    q = Q_discrete_white_noise(dim=2, dt=1.0, var=f.config.accel_std_mps2 ** 2, block_size=2, order_by_dim=False)
    assert np.allclose(c1, f.state_cov[2:, 2:] + q[2:, 2:])
