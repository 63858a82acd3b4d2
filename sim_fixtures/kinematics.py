"""Three-wheel holonomic (Festo Robotino) kinematics, odometry and the robot's own motion sensors.

Follows Luo et al., "Stereo Vision-based Autonomous Target Detection and Tracking on an Omnidirectional
Mobile Robot": eq. 1 maps motor-side wheel speeds to the world-frame velocity, eq. 2 integrates it
(odometry). The simulator moves the robot with slipping wheels, so odometry drifts as in the paper and
the localisation filter has something to correct with the IMU and the ceiling-camera marker fixes.

Conventions: poses are ``[x, y, theta]`` in the world frame, body velocities ``[vx, vy, wz]`` in the
body frame, wheel speeds ``[omega1, omega2, omega3]`` in rad/s on the motor side of the gearbox.
Angles wrap to (-pi, pi]. Every random draw comes from the ``numpy.random.Generator`` passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sim_fixtures.scenario import RobotNoise

_SQRT3 = math.sqrt(3.0)
_EPS = 1e-9


@dataclass(frozen=True)
class HolonomicGeometry:
    """Robotino geometry and drive limits (defaults: the paper's robot)."""

    wheel_radius_m: float = 0.040  # R_w
    center_to_wheel_m: float = 0.130  # L
    gear_ratio: float = 1.0 / 16.0  # g
    max_wheel_speed_rps: float = 500.0  # motor-side rad/s limit on commanded wheel speeds
    max_accel_mps2: float = 1.5  # limit on the change of the body linear velocity [vx, vy]
    max_ang_accel_rps2: float = 6.0


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap to (-pi, pi] so that headings compare and difference without 2*pi jumps."""
    r = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)
    return float(r) if np.ndim(r) == 0 else r


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def kinematic_matrix(geom: HolonomicGeometry) -> np.ndarray:
    """3x3 M with ``[vx, vy, wz] = M @ omega``: eq. 1 of Luo et al. without the body-to-world rotation."""
    inv3l = 1.0 / (3.0 * geom.center_to_wheel_m)
    base = np.array([
        [-1.0 / _SQRT3, 0.0, 1.0 / _SQRT3],
        [1.0 / 3.0, -2.0 / 3.0, 1.0 / 3.0],
        [inv3l, inv3l, inv3l],
    ])
    return geom.wheel_radius_m * geom.gear_ratio * base


def body_velocity_from_wheels(omega: ArrayLike, geom: HolonomicGeometry) -> np.ndarray:
    """Body velocity ``[vx, vy, wz]`` produced by motor-side wheel speeds ``omega`` (rad/s)."""
    return kinematic_matrix(geom) @ np.asarray(omega, dtype=float).reshape(3)


def wheels_from_body_velocity(v_body: ArrayLike, geom: HolonomicGeometry) -> np.ndarray:
    """Motor-side wheel speeds that realise ``v_body``: the exact inverse of eq. 1 (M is invertible)."""
    return np.linalg.solve(kinematic_matrix(geom), np.asarray(v_body, dtype=float).reshape(3))


def world_velocity(theta: float, v_body: ArrayLike) -> np.ndarray:
    """Eq. 1's rotation: body velocity to ``[xdot, ydot, thetadot]`` in the world frame at heading theta."""
    v = np.asarray(v_body, dtype=float).reshape(3)
    xy = _rot(theta) @ v[:2]
    return np.array([xy[0], xy[1], v[2]])


def integrate_pose(pose: ArrayLike, v_body: ArrayLike, dt: float) -> np.ndarray:
    """Pose after holding body velocity ``v_body`` for ``dt``: the exact arc, so large steps do not spiral out."""
    p = np.asarray(pose, dtype=float).reshape(3)
    vx, vy, wz = np.asarray(v_body, dtype=float).reshape(3)
    a = wz * dt
    if abs(a) < 1e-6:  # series of sin(a)/a and (1 - cos a)/a, exact to rounding here
        s, c = 1.0 - a * a / 6.0, a / 2.0 - a**3 / 24.0
    else:
        s, c = math.sin(a) / a, (1.0 - math.cos(a)) / a
    d_body = dt * np.array([s * vx - c * vy, c * vx + s * vy])
    d = _rot(p[2]) @ d_body
    return np.array([p[0] + d[0], p[1] + d[1], wrap_angle(p[2] + a)])


@dataclass
class StepResult:
    """One simulator tick of the drive: truth, what the encoders saw, and where the robot would end up."""

    true_velocity_body: np.ndarray  # what the body really did this step (after slip)
    encoder_wheel_speeds: np.ndarray  # what the encoders measured (rad/s motor side)
    next_pose: np.ndarray  # proposed true pose after dt (the simulator may reject it on collision)


class HolonomicRobot:
    """True motion of one Robotino: drive limits, wheel slip and the resulting pose.

    ``velocity_body`` is the drive state (commanded velocity after acceleration and wheel-speed limits,
    what the motors track); ``true_velocity_body`` is what the body did in the last step once the wheels
    slipped. Call :meth:`step` then :meth:`commit` once per tick.
    """

    def __init__(self, start_pose: ArrayLike, geom: HolonomicGeometry, noise: RobotNoise,
                 rng: np.random.Generator) -> None:
        p = np.asarray(start_pose, dtype=float).reshape(3)
        self.pose: np.ndarray = np.array([p[0], p[1], wrap_angle(p[2])])
        self.geom = geom
        self.noise = noise
        self.rng = rng
        self.velocity_body: np.ndarray = np.zeros(3)
        self.true_velocity_body: np.ndarray = np.zeros(3)
        self._m = kinematic_matrix(geom)
        self._m_inv = np.linalg.inv(self._m)

    def _feasible(self, v_body: np.ndarray) -> bool:
        return bool(np.max(np.abs(self._m_inv @ v_body)) <= self.geom.max_wheel_speed_rps * (1.0 + 1e-9))

    def _limit(self, cmd_body: np.ndarray, dt: float) -> np.ndarray:
        """Drive velocity for this step: reachable within the wheel limit and the acceleration limits."""
        g = self.geom
        wheels = self._m_inv @ cmd_body
        peak = float(np.max(np.abs(wheels)))
        if peak > g.max_wheel_speed_rps:  # scale all wheels alike so the direction of motion is kept
            cmd_body = cmd_body * (g.max_wheel_speed_rps / peak)
        dv = cmd_body - self.velocity_body
        lin, ang = float(np.hypot(dv[0], dv[1])), abs(float(dv[2]))
        t_lin = min(1.0, g.max_accel_mps2 * dt / lin) if lin > 0.0 else 1.0
        t_ang = min(1.0, g.max_ang_accel_rps2 * dt / ang) if ang > 0.0 else 1.0
        v = self.velocity_body + np.array([t_lin * dv[0], t_lin * dv[1], t_ang * dv[2]])
        if not self._feasible(v):
            # Ramping linear and angular parts separately can leave the wheel box; a common fraction stays on
            # the segment between two feasible velocities, so inside the (convex) box and within both limits.
            v = self.velocity_body + min(t_lin, t_ang) * dv
        return v

    def step(self, cmd_body: ArrayLike, dt: float) -> StepResult:
        """Advance the drive by ``dt`` under body-velocity command ``cmd_body``; the pose changes only on commit."""
        if dt <= 0.0:
            raise ValueError(f"dt must be positive, got {dt}")
        cmd = np.asarray(cmd_body, dtype=float).reshape(3)
        self.velocity_body = self._limit(cmd, dt)
        encoders = self._m_inv @ self.velocity_body
        # Always draw, even with zero slip, so the random stream does not depend on the noise level.
        ground = encoders * (1.0 + self.noise.wheel_slip * self.rng.standard_normal(3))
        self.true_velocity_body = self._m @ ground
        next_pose = integrate_pose(self.pose, self.true_velocity_body, dt)
        return StepResult(self.true_velocity_body.copy(), encoders, next_pose)

    def commit(self, pose: ArrayLike, blocked: bool = False) -> None:
        """Accept the simulator's verdict: the new true pose, or on collision stop in place."""
        if blocked:
            self.velocity_body = np.zeros(3)
            self.true_velocity_body = np.zeros(3)
            return
        p = np.asarray(pose, dtype=float).reshape(3)
        self.pose = np.array([p[0], p[1], wrap_angle(p[2])])


class Odometry:
    """Eq. 2: dead reckoning from the encoder wheel speeds through eq. 1; drifts because the wheels slip."""

    def __init__(self, start_pose: ArrayLike, geom: HolonomicGeometry) -> None:
        p = np.asarray(start_pose, dtype=float).reshape(3)
        self.pose: np.ndarray = np.array([p[0], p[1], wrap_angle(p[2])])
        self.velocity_body: np.ndarray = np.zeros(3)
        self.geom = geom

    def update(self, encoder_wheel_speeds: ArrayLike, dt: float) -> None:
        """Integrate one encoder sample held over ``dt`` (same exact arc as the truth, so no slip means no drift)."""
        if dt <= 0.0:
            raise ValueError(f"dt must be positive, got {dt}")
        self.velocity_body = body_velocity_from_wheels(encoder_wheel_speeds, self.geom)
        self.pose = integrate_pose(self.pose, self.velocity_body, dt)


class Imu:
    """Gyro z and body-frame x/y accelerometer (gravity removed), each with a constant bias and white noise.

    The biases are drawn once at construction (std ``gyro_bias_rps`` / ``accel_bias_mps2``), as a real
    IMU's turn-on bias, so a filter has to estimate them rather than average them away.
    """

    def __init__(self, noise: RobotNoise, rng: np.random.Generator) -> None:
        self.noise = noise
        self.rng = rng
        self.gyro_bias: float = float(noise.gyro_bias_rps * rng.standard_normal())
        self.accel_bias: np.ndarray = noise.accel_bias_mps2 * rng.standard_normal(2)

    def measure(self, theta_prev: float, v_body_prev: ArrayLike, theta_now: float, v_body_now: ArrayLike,
                dt: float) -> tuple[float, float, float]:
        """``(gyro_z, accel_x, accel_y)`` for the step from ``*_prev`` to ``*_now``.

        Yaw rate is the wrapped heading change over dt (so a blocked step reads zero); acceleration is
        ``R(theta_now)^T (v_world_now - v_world_prev) / dt``, which includes the centripetal part of turning.
        """
        if dt <= 0.0:
            raise ValueError(f"dt must be positive, got {dt}")
        vp = np.asarray(v_body_prev, dtype=float).reshape(3)
        vn = np.asarray(v_body_now, dtype=float).reshape(3)
        rate = wrap_angle(theta_now - theta_prev) / dt
        dv_world = _rot(theta_now) @ vn[:2] - _rot(theta_prev) @ vp[:2]
        acc = _rot(theta_now).T @ dv_world / dt
        n = self.rng.standard_normal(3)
        gyro = rate + self.gyro_bias + self.noise.gyro_noise_rps * n[0]
        ax = acc[0] + self.accel_bias[0] + self.noise.accel_noise_mps2 * n[1]
        ay = acc[1] + self.accel_bias[1] + self.noise.accel_noise_mps2 * n[2]
        return float(gyro), float(ax), float(ay)


class MarkerLocalizer:
    """Ceiling camera + ARToolKit marker (Luo et al.): absolute pose fixes at ``marker_rate_hz`` with Gaussian noise.

    A fix is given at the first call in each period ``[k / rate, (k + 1) / rate)``, so the fix rate does not
    depend on the simulator's dt (10 fixes per second at dt = 1/30 and at dt = 1/15).
    """

    def __init__(self, noise: RobotNoise, rng: np.random.Generator) -> None:
        if noise.marker_rate_hz <= 0.0:
            raise ValueError(f"marker_rate_hz must be positive, got {noise.marker_rate_hz}")
        self.noise = noise
        self.rng = rng
        self._last_period: int | None = None

    def measure(self, t: float, true_pose: ArrayLike) -> np.ndarray | None:
        """A noisy ``[x, y, theta]`` fix if a new period has begun since the last fix, else None."""
        period = math.floor(t * self.noise.marker_rate_hz + _EPS)  # EPS: t = k * dt must not fall a period short
        if self._last_period is not None and period == self._last_period:
            return None
        self._last_period = period
        p = np.asarray(true_pose, dtype=float).reshape(3)
        n = self.rng.standard_normal(3)
        return np.array([
            p[0] + self.noise.marker_xy_std_m * n[0],
            p[1] + self.noise.marker_xy_std_m * n[1],
            wrap_angle(p[2] + self.noise.marker_theta_std_rad * n[2]),
        ])
