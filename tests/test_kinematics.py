"""Robotino kinematics (Luo et al. eq. 1 and 2), drive limits, odometry drift, IMU and marker fixes."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_fixtures.kinematics import (
    HolonomicGeometry,
    HolonomicRobot,
    Imu,
    MarkerLocalizer,
    Odometry,
    body_velocity_from_wheels,
    integrate_pose,
    kinematic_matrix,
    wheels_from_body_velocity,
    world_velocity,
    wrap_angle,
)
from sim_fixtures.scenario import RobotNoise

GEOM = HolonomicGeometry()
RW, L, G = 0.040, 0.130, 1.0 / 16.0
QUIET = RobotNoise(wheel_slip=0.0, gyro_noise_rps=0.0, gyro_bias_rps=0.0, accel_noise_mps2=0.0,
                   accel_bias_mps2=0.0, marker_xy_std_m=0.0, marker_theta_std_rad=0.0)


def paper_eq1(theta: float, omega: np.ndarray) -> np.ndarray:
    """Eq. 1 typed in from the paper, independently of the module."""
    rot = np.array([[math.cos(theta), -math.sin(theta), 0.0], [math.sin(theta), math.cos(theta), 0.0],
                    [0.0, 0.0, 1.0]])
    k = np.array([[-1 / math.sqrt(3), 0.0, 1 / math.sqrt(3)], [1 / 3, -2 / 3, 1 / 3],
                  [1 / (3 * L), 1 / (3 * L), 1 / (3 * L)]])
    return rot @ (RW * k * G) @ omega


def run_robot(robot: HolonomicRobot, cmd, dt: float, n: int) -> list:
    out = []
    for _ in range(n):
        r = robot.step(cmd, dt)
        robot.commit(r.next_pose)
        out.append(r)
    return out


# --- eq. 1 -------------------------------------------------------------------------------------------------

def test_matrix_matches_paper():
    w = np.array([3.0, -7.0, 11.0])
    np.testing.assert_allclose(kinematic_matrix(GEOM) @ w, paper_eq1(0.0, w), rtol=1e-12)
    np.testing.assert_allclose(world_velocity(0.7, body_velocity_from_wheels(w, GEOM)), paper_eq1(0.7, w),
                               rtol=1e-12)


def test_pure_rotation():
    v = body_velocity_from_wheels([100.0, 100.0, 100.0], GEOM)
    assert v[0] == pytest.approx(0.0, abs=1e-12)
    assert v[1] == pytest.approx(0.0, abs=1e-12)
    assert v[2] == pytest.approx(RW * G * 100.0 / L)


def test_pure_translation_body_x():
    v = body_velocity_from_wheels([-100.0, 0.0, 100.0], GEOM)
    assert v[0] == pytest.approx(2 * RW * G * 100.0 / math.sqrt(3))
    assert v[0] > 0
    assert v[1] == pytest.approx(0.0, abs=1e-12)
    assert v[2] == pytest.approx(0.0, abs=1e-12)


def test_pure_translation_body_y():
    v = body_velocity_from_wheels([50.0, -100.0, 50.0], GEOM)
    assert v[0] == pytest.approx(0.0, abs=1e-12)
    assert v[1] == pytest.approx(RW * G * 100.0)
    assert v[2] == pytest.approx(0.0, abs=1e-12)


def test_world_velocity_rotates_by_theta():
    np.testing.assert_allclose(world_velocity(math.pi / 2, [1.0, 0.0, 0.3]), [0.0, 1.0, 0.3], atol=1e-12)
    np.testing.assert_allclose(world_velocity(math.pi, [0.0, 2.0, -0.1]), [0.0, -2.0, -0.1], atol=1e-12)
    th = 0.4
    np.testing.assert_allclose(world_velocity(th, [1.0, 0.5, 0.0]),
                               [math.cos(th) - 0.5 * math.sin(th), math.sin(th) + 0.5 * math.cos(th), 0.0])


wheel = st.floats(-500.0, 500.0, allow_nan=False)
speed = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=100, deadline=None)
@given(st.tuples(wheel, wheel, wheel))
def test_wheels_roundtrip(w):
    back = wheels_from_body_velocity(body_velocity_from_wheels(w, GEOM), GEOM)
    np.testing.assert_allclose(back, w, rtol=1e-9, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(st.tuples(speed, speed, st.floats(-5.0, 5.0, allow_nan=False)))
def test_body_roundtrip(v):
    back = body_velocity_from_wheels(wheels_from_body_velocity(v, GEOM), GEOM)
    np.testing.assert_allclose(back, v, rtol=1e-9, atol=1e-12)


def test_wrap_angle_half_open():
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    np.testing.assert_allclose(wrap_angle(np.array([0.0, 2 * math.pi + 0.1])), [0.0, 0.1], atol=1e-12)


# --- integrate_pose ----------------------------------------------------------------------------------------

def test_pure_rotation_keeps_position():
    p = integrate_pose([1.0, 2.0, 0.3], [0.0, 0.0, 2.0], 1.0)
    np.testing.assert_allclose(p[:2], [1.0, 2.0], atol=1e-12)
    assert p[2] == pytest.approx(2.3)
    assert integrate_pose([0.0, 0.0, 3.0], [0.0, 0.0, 1.0], 0.5)[2] == pytest.approx(3.5 - 2 * math.pi)


@pytest.mark.parametrize("n_steps", [1, 7, 100])
def test_quarter_circle_closed_form(n_steps):
    v, w = 0.6, 0.8
    r = v / w
    t = (math.pi / 2) / w
    p = np.array([1.0, -1.0, 0.0])
    for _ in range(n_steps):
        p = integrate_pose(p, [v, 0.0, w], t / n_steps)
    np.testing.assert_allclose(p, [1.0 + r, -1.0 + r, math.pi / 2], atol=1e-12)


def test_circle_with_sideways_speed_and_heading():
    # body velocity (0, v) at heading pi/2 means world -x; turning with w, centre is at -R * body_x
    v, w = 0.5, -1.0
    p = integrate_pose([0.0, 0.0, math.pi / 2], [0.0, v, w], (math.pi / 2) / abs(w))
    r = v / abs(w)
    np.testing.assert_allclose(p, [-r, r, 0.0], atol=1e-12)


def test_small_yaw_rate_is_straight_line():
    p = integrate_pose([0.0, 0.0, math.pi / 4], [1.0, 0.0, 1e-12], 2.0)
    np.testing.assert_allclose(p[:2], [math.sqrt(2), math.sqrt(2)], atol=1e-9)


# --- robot drive ------------------------------------------------------------------------------------------

def test_acceleration_limits():
    robot = HolonomicRobot([0.0, 0.0, 0.0], GEOM, QUIET, np.random.default_rng(0))
    dt = 0.1
    r = robot.step([1.0, 0.0, 0.0], dt)
    assert robot.velocity_body[0] == pytest.approx(GEOM.max_accel_mps2 * dt)
    np.testing.assert_allclose(r.true_velocity_body, robot.velocity_body, atol=1e-12)
    rng = np.random.default_rng(1)
    prev = robot.velocity_body.copy()
    for _ in range(300):
        cmd = rng.uniform([-1.0, -1.0, -4.0], [1.0, 1.0, 4.0])
        robot.commit(robot.step(cmd, 1 / 30).next_pose)
        d = robot.velocity_body - prev
        assert math.hypot(d[0], d[1]) <= GEOM.max_accel_mps2 / 30 + 1e-12
        assert abs(d[2]) <= GEOM.max_ang_accel_rps2 / 30 + 1e-12
        prev = robot.velocity_body.copy()


def test_reaches_command_when_feasible():
    robot = HolonomicRobot([0.0, 0.0, 0.0], GEOM, QUIET, np.random.default_rng(0))
    run_robot(robot, [0.3, -0.2, 0.5], 0.05, 40)
    np.testing.assert_allclose(robot.velocity_body, [0.3, -0.2, 0.5], atol=1e-12)


def test_wheel_speed_clipping_keeps_direction():
    robot = HolonomicRobot([0.0, 0.0, 0.0], GEOM, QUIET, np.random.default_rng(0))
    cmd = np.array([10.0, 5.0, 0.0])
    results = run_robot(robot, cmd, 0.05, 400)
    for r in results:
        assert np.max(np.abs(r.encoder_wheel_speeds)) <= GEOM.max_wheel_speed_rps * (1 + 1e-9)
    assert np.max(np.abs(results[-1].encoder_wheel_speeds)) == pytest.approx(GEOM.max_wheel_speed_rps)
    v = robot.velocity_body
    assert v[2] == pytest.approx(0.0, abs=1e-12)
    assert v[1] / v[0] == pytest.approx(0.5)
    assert np.hypot(v[0], v[1]) < np.hypot(cmd[0], cmd[1])


def test_blocked_commit_keeps_pose_and_zeroes_velocity():
    robot = HolonomicRobot([1.0, 2.0, 0.5], GEOM, RobotNoise(), np.random.default_rng(3))
    run_robot(robot, [0.5, 0.0, 0.2], 0.1, 10)
    before = robot.pose.copy()
    r = robot.step([0.5, 0.0, 0.2], 0.1)
    assert not np.allclose(r.next_pose, before)
    np.testing.assert_array_equal(robot.pose, before)  # step alone does not move the robot
    robot.commit(r.next_pose, blocked=True)
    np.testing.assert_array_equal(robot.pose, before)
    np.testing.assert_array_equal(robot.velocity_body, np.zeros(3))
    np.testing.assert_array_equal(robot.true_velocity_body, np.zeros(3))
    # restarts from rest under the acceleration limit
    robot.step([0.5, 0.0, 0.0], 0.1)
    assert robot.velocity_body[0] == pytest.approx(GEOM.max_accel_mps2 * 0.1)


def test_slip_perturbs_ground_speed_by_its_std():
    robot = HolonomicRobot([0.0, 0.0, 0.0], GEOM, RobotNoise(wheel_slip=0.03), np.random.default_rng(5))
    run_robot(robot, [0.5, 0.0, 0.0], 0.1, 10)
    m_inv = np.linalg.inv(kinematic_matrix(GEOM))
    ratios = []
    for r in run_robot(robot, [0.5, 0.0, 0.0], 0.1, 2000):
        ground = m_inv @ r.true_velocity_body
        nz = np.abs(r.encoder_wheel_speeds) > 1.0
        ratios.extend(ground[nz] / r.encoder_wheel_speeds[nz] - 1.0)
    ratios = np.array(ratios)
    assert abs(ratios.mean()) < 0.003
    assert ratios.std() == pytest.approx(0.03, rel=0.05)


# --- odometry ----------------------------------------------------------------------------------------------

def drive_with_odometry(seed: int, slip: float, marks_m=(2.0, 10.0)) -> list[float]:
    """Drive a gentle curve; return odometry position error when the true distance first passes each mark."""
    robot = HolonomicRobot([1.0, 1.0, 0.2], GEOM, RobotNoise(wheel_slip=slip), np.random.default_rng(seed))
    odo = Odometry([1.0, 1.0, 0.2], GEOM)
    dist, errs, dt = 0.0, [], 0.1
    while len(errs) < len(marks_m):
        r = robot.step([0.8, 0.1, 0.15], dt)
        dist += float(np.hypot(*(r.next_pose[:2] - robot.pose[:2])))
        robot.commit(r.next_pose)
        odo.update(r.encoder_wheel_speeds, dt)
        if dist >= marks_m[len(errs)]:
            errs.append(float(np.hypot(*(odo.pose[:2] - robot.pose[:2]))))
    return errs


def test_odometry_exact_without_slip():
    robot = HolonomicRobot([0.5, -0.5, 3.0], GEOM, RobotNoise(wheel_slip=0.0), np.random.default_rng(0))
    odo = Odometry([0.5, -0.5, 3.0], GEOM)
    rng = np.random.default_rng(9)
    for _ in range(200):
        r = robot.step(rng.uniform([-1.0, -1.0, -3.0], [1.0, 1.0, 3.0]), 1 / 30)
        robot.commit(r.next_pose)
        odo.update(r.encoder_wheel_speeds, 1 / 30)
        np.testing.assert_allclose(odo.velocity_body, robot.velocity_body, atol=1e-12)
    np.testing.assert_allclose(odo.pose[:2], robot.pose[:2], atol=1e-9)
    assert wrap_angle(odo.pose[2] - robot.pose[2]) == pytest.approx(0.0, abs=1e-9)


def test_odometry_drift_grows_with_distance():
    errs = np.array([drive_with_odometry(seed, 0.03) for seed in range(40)])
    e2, e10 = errs[:, 0].mean(), errs[:, 1].mean()
    assert e2 > 0.0
    assert e10 > 2.0 * e2


def test_odometry_follows_blocked_wheels():
    # wheels spinning against a wall: encoders still count, the truth stays put, odometry runs away
    robot = HolonomicRobot([0.0, 0.0, 0.0], GEOM, RobotNoise(wheel_slip=0.0), np.random.default_rng(0))
    odo = Odometry([0.0, 0.0, 0.0], GEOM)
    for _ in range(10):
        r = robot.step([0.5, 0.0, 0.0], 0.1)
        robot.commit(r.next_pose, blocked=True)
        odo.update(r.encoder_wheel_speeds, 0.1)
    np.testing.assert_array_equal(robot.pose, np.zeros(3))
    assert odo.pose[0] == pytest.approx(10 * 0.15 * 0.1)


# --- IMU ---------------------------------------------------------------------------------------------------

def test_imu_gyro_at_rest_mean_is_bias_std_is_noise():
    noise = RobotNoise()
    imu = Imu(noise, np.random.default_rng(11))
    g = np.array([imu.measure(0.3, [0, 0, 0], 0.3, [0, 0, 0], 0.01)[0] for _ in range(20000)])
    assert g.mean() == pytest.approx(imu.gyro_bias, abs=4 * noise.gyro_noise_rps / math.sqrt(len(g)))
    assert g.std() == pytest.approx(noise.gyro_noise_rps, rel=0.03)
    assert abs(imu.gyro_bias) > 0.0


def test_imu_biases_drawn_with_configured_std():
    noise = RobotNoise()
    imus = [Imu(noise, np.random.default_rng(s)) for s in range(2000)]
    gb = np.array([i.gyro_bias for i in imus])
    ab = np.array([i.accel_bias for i in imus])
    assert gb.std() == pytest.approx(noise.gyro_bias_rps, rel=0.08)
    assert ab.std(axis=0) == pytest.approx([noise.accel_bias_mps2] * 2, rel=0.08)
    assert abs(gb.mean()) < 4 * noise.gyro_bias_rps / math.sqrt(len(gb))


def test_imu_known_speed_change():
    imu = Imu(QUIET, np.random.default_rng(0))
    th = 1.1
    gz, ax, ay = imu.measure(th, [0.0, 0.0, 0.0], th, [0.2, -0.1, 0.0], 0.1)
    assert (gz, ax, ay) == pytest.approx((0.0, 2.0, -1.0), abs=1e-12)
    gz, ax, ay = imu.measure(math.pi - 0.01, [0.0, 0.0, 0.0], -math.pi + 0.01, [0.0, 0.0, 0.0], 0.1)
    assert gz == pytest.approx(0.2)  # heading change across the wrap is +0.02, not -2*pi


def test_imu_centripetal_on_circle():
    imu = Imu(QUIET, np.random.default_rng(0))
    v, w, dt = 0.5, 0.4, 1e-3
    gz, ax, ay = imu.measure(0.2, [v, 0.0, w], 0.2 + w * dt, [v, 0.0, w], dt)
    assert gz == pytest.approx(w)
    assert ax == pytest.approx(0.0, abs=1e-3)
    assert ay == pytest.approx(v * w, rel=1e-3)  # left turn: pointing at the centre, +y in the body


def test_imu_accel_bias_and_noise():
    noise = RobotNoise()
    imu = Imu(noise, np.random.default_rng(4))
    a = np.array([imu.measure(0.0, [0.1, 0, 0], 0.0, [0.1, 0, 0], 0.02)[1:] for _ in range(20000)])
    np.testing.assert_allclose(a.mean(axis=0), imu.accel_bias, atol=4 * noise.accel_noise_mps2 / math.sqrt(len(a)))
    np.testing.assert_allclose(a.std(axis=0), [noise.accel_noise_mps2] * 2, rtol=0.03)


# --- marker ------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("dt", [1 / 30, 1 / 15, 1 / 10, 0.025])
def test_marker_ten_fixes_per_second(dt):
    loc = MarkerLocalizer(RobotNoise(), np.random.default_rng(0))
    n = int(round(1.0 / dt))
    fixes = [loc.measure(k * dt, [1.0, 2.0, 0.0]) for k in range(n)]  # t in [0, 1)
    assert fixes[0] is not None
    assert sum(f is not None for f in fixes) == 10


def test_marker_none_between_fixes():
    loc = MarkerLocalizer(RobotNoise(), np.random.default_rng(0))
    dt = 1 / 30
    got = [loc.measure(k * dt, [0.0, 0.0, 0.0]) is not None for k in range(9)]
    assert got == [True, False, False, True, False, False, True, False, False]
    t_acc, count = 0.0, 0
    for _ in range(300):  # accumulated time, as a simulator loop would do it
        count += loc.measure(1.0 + t_acc, [0.0, 0.0, 0.0]) is not None
        t_acc += dt
    assert count == 100


def test_marker_noise_std():
    noise = RobotNoise()
    loc = MarkerLocalizer(noise, np.random.default_rng(2))
    truth = np.array([3.0, -1.0, math.pi - 0.005])
    fixes = np.array([loc.measure(k / noise.marker_rate_hz, truth) for k in range(5000)])
    err = fixes - truth
    err[:, 2] = wrap_angle(err[:, 2])
    assert np.all(fixes[:, 2] <= math.pi) and np.all(fixes[:, 2] > -math.pi)
    np.testing.assert_allclose(err.mean(axis=0), 0.0, atol=4 * 0.01 / math.sqrt(len(err)))
    np.testing.assert_allclose(err.std(axis=0), [noise.marker_xy_std_m, noise.marker_xy_std_m,
                                                 noise.marker_theta_std_rad], rtol=0.04)


# --- determinism -------------------------------------------------------------------------------------------

def sensor_trace(seed: int) -> list:
    rng = np.random.default_rng(seed)
    noise = RobotNoise()
    robot = HolonomicRobot([1.0, 1.0, 0.0], GEOM, noise, rng)
    odo, imu, loc = Odometry([1.0, 1.0, 0.0], GEOM), Imu(noise, rng), MarkerLocalizer(noise, rng)
    out, dt = [], 1 / 30
    for k in range(90):
        th0, v0 = robot.pose[2], robot.true_velocity_body.copy()
        r = robot.step([0.4, 0.1 * math.sin(k / 10), 0.3], dt)
        robot.commit(r.next_pose, blocked=(k % 40 == 39))
        odo.update(r.encoder_wheel_speeds, dt)
        out.append((robot.pose.copy(), r.encoder_wheel_speeds.copy(), odo.pose.copy(),
                    imu.measure(th0, v0, robot.pose[2], robot.true_velocity_body, dt), loc.measure(k * dt, robot.pose)))
    return out


def _flat(trace: list) -> np.ndarray:
    return np.concatenate([np.concatenate([p, e, o, imu, m if m is not None else [np.nan] * 3])
                           for p, e, o, imu, m in trace])


def test_same_seed_same_sequence():
    a, b, c = _flat(sensor_trace(7)), _flat(sensor_trace(7)), _flat(sensor_trace(8))
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(np.nan_to_num(a), np.nan_to_num(c))
