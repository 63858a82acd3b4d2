"""Robot localisation: an EKF over ``[x, y, theta, gyro_bias]`` fusing odometry, the IMU gyro and marker fixes.

Luo et al. fuse wheel odometry (eq. 2, drifts with slip), the ZED Mini IMU and the ceiling camera's
ARToolKit marker in a Kalman filter. Here odometry supplies the body velocity ``(vx, vy)``, the gyro
the yaw rate (less its estimated bias; the wheels' ``wz`` is the fallback when the IMU is silent),
and marker fixes correct the pose. Fixes are gated on the Mahalanobis distance of the innovation
(chi-square 99 % for 3 dof); if several consecutive fixes are rejected but agree with each other,
the filter, not the marker, is wrong (kidnapped robot, long odometry outage), and it re-initialises.

Noise figures are per sample: the simulator (and a real driver) hands one velocity and one gyro
reading per tick, held over that tick, so their errors enter the pose as ``(std * dt)^2`` per step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from perception.frames import ImuSample, MarkerPose, Odometry

_H = np.hstack([np.eye(3), np.zeros((3, 1))])


def wrap_angle(a: float) -> float:
    """Wrap to (-pi, pi]."""
    r = math.remainder(float(a), 2.0 * math.pi)
    return math.pi if r <= -math.pi else r


@dataclass(frozen=True)
class LocaliserConfig:
    # process noise beyond the inputs' own (unmodelled effects: correlated slip, timing), per second
    process_xy_std_mps: float = 0.002  # m / sqrt(s)
    process_theta_std_rps: float = 0.001  # rad / sqrt(s)
    bias_walk_std: float = 1e-4  # rad/s / sqrt(s): gyro bias random walk
    # odometry body velocity, per sample: absolute plus relative to speed (wheel slip)
    odom_velocity_std_mps: float = 0.005
    odom_velocity_rel_std: float = 0.04
    odom_yaw_rate_std_rps: float = 0.01  # wheel yaw rate (used only when the IMU is silent)
    odom_yaw_rate_rel_std: float = 0.2  # of |vx, vy| in rad/s per m/s: slip turns the body too
    gyro_std_rps: float = 0.005  # per sample
    # marker fix noise (ceiling camera + ARToolKit)
    marker_xy_std_m: float = 0.01
    marker_theta_std_rad: float = 0.01
    gate_chi2: float = 11.34  # chi-square 99 % for 3 dof
    reinit_after_rejections: int = 10  # consecutive, mutually consistent rejected fixes (1 s at 10 Hz)
    # initial uncertainty
    initial_xy_std_m: float = 0.05
    initial_theta_std_rad: float = 0.05
    initial_bias_std_rps: float = 0.01
    # outages
    odometry_timeout_s: float = 0.5  # beyond this without odometry, assume standstill...
    lost_velocity_std_mps: float = 0.3  # ...with this much unknown motion (per sqrt(s))
    lost_yaw_rate_std_rps: float = 0.3
    marker_timeout_s: float = 2.0
    stale_position_std_m: float = 0.1  # stale when no fix for marker_timeout_s and the 1-sigma ellipse exceeds this


@dataclass
class LocaliserStats:
    predictions: int = 0
    accepted: int = 0
    rejected: int = 0
    reinitialised: int = 0
    odometry_timeouts: int = 0  # predict steps taken without odometry beyond the timeout
    imu_fallbacks: int = 0  # predict steps that used the wheel yaw rate
    bad_inputs: int = 0  # readings (or times) with a NaN or an infinity, dropped: one would poison the state for good
    frozen_odometry: int = 0  # readings repeated unchanged although they say the robot moves (a frozen driver)


class Localiser:
    def __init__(self, start_pose, config: LocaliserConfig | None = None, t0: float = 0.0) -> None:
        self.config = cfg = config or LocaliserConfig()
        self.ekf = ExtendedKalmanFilter(dim_x=4, dim_z=3)
        p = np.asarray(start_pose, dtype=np.float64).reshape(3)
        self.ekf.x = np.array([[p[0]], [p[1]], [wrap_angle(p[2])], [0.0]])
        self.ekf.P = np.diag([cfg.initial_xy_std_m ** 2, cfg.initial_xy_std_m ** 2, cfg.initial_theta_std_rad ** 2,
                              cfg.initial_bias_std_rps ** 2])
        self.ekf.R = np.diag([cfg.marker_xy_std_m ** 2, cfg.marker_xy_std_m ** 2, cfg.marker_theta_std_rad ** 2])
        self.t = float(t0)
        self.last_odometry: Odometry | None = None
        self.last_odometry_t = float(t0)
        self.odometry_pose_moves = False  # the source reports a dead-reckoned pose (some reading's pose changed)
        self.last_imu: ImuSample | None = None
        self.last_marker_t: float | None = None
        self.stats = LocaliserStats()
        self._rejected_chain: list[np.ndarray] = []  # innovations of consecutive rejected fixes

    # -- state -------------------------------------------------------------------------------------------------
    @property
    def pose(self) -> np.ndarray:
        return self.ekf.x[:3, 0].copy()

    @property
    def cov(self) -> np.ndarray:
        return self.ekf.P[:3, :3].copy()

    @property
    def gyro_bias(self) -> float:
        return float(self.ekf.x[3, 0])

    @property
    def gyro_bias_std(self) -> float:
        return float(math.sqrt(self.ekf.P[3, 3]))

    def position_std(self) -> float:
        """Semi-major axis of the 1-sigma position ellipse."""
        return float(math.sqrt(max(0.0, np.linalg.eigvalsh(self.ekf.P[:2, :2])[-1])))

    def odometry_silent(self, t: float) -> bool:
        return self.last_odometry is None or t - self.last_odometry_t > self.config.odometry_timeout_s

    def stale(self, t: float) -> bool:
        """No trustworthy pose: odometry silent, or no fix for ``marker_timeout_s`` and the uncertainty grown."""
        if self.odometry_silent(t):
            return True
        since = math.inf if self.last_marker_t is None else t - self.last_marker_t
        return since > self.config.marker_timeout_s and self.position_std() > self.config.stale_position_std_m

    # -- prediction --------------------------------------------------------------------------------------------
    def predict(self, t: float, odometry: Odometry | None, imu: ImuSample | None) -> None:
        """Advance to ``t`` with the inputs that describe the interval since the last call.

        Odometry missing: its last velocity is held up to ``odometry_timeout_s``, then the robot is
        assumed to stand still with ``lost_velocity_std_mps`` of unknown motion. IMU missing: the
        wheels' yaw rate is used (it carries no gyro bias).

        A reading with a NaN or an infinity counts as missing (so does a non-finite ``t``: no step), and so does
        odometry repeated unchanged while its own velocity says the robot moves, from a source whose pose has been
        seen to change (one that reports velocity only, its pose left at zero, cannot freeze visibly): a moving
        robot's dead-reckoned pose changes from one reading to the next, so that is a driver that froze, and past
        ``odometry_timeout_s`` of it the pose is stale (the watchdog stops the robot). A frozen reading at
        standstill looks like standing still.
        """
        cfg = self.config
        if not _finite(t):
            self.stats.bad_inputs += 1
            return
        if odometry is not None and not _finite(odometry.x, odometry.y, odometry.theta, odometry.vx, odometry.vy,
                                                odometry.wz):
            self.stats.bad_inputs += 1
            odometry = None
        elif odometry is not None and odometry == self.last_odometry and self.odometry_pose_moves and \
                (math.hypot(odometry.vx, odometry.vy) > 1e-3 or abs(odometry.wz) > 1e-3):
            self.stats.frozen_odometry += 1
            odometry = None
        elif odometry is not None and self.last_odometry is not None and \
                (odometry.x, odometry.y, odometry.theta) != (self.last_odometry.x, self.last_odometry.y,
                                                             self.last_odometry.theta):
            self.odometry_pose_moves = True
        if imu is not None and not _finite(imu.gyro_z, imu.accel_x, imu.accel_y):
            self.stats.bad_inputs += 1
            imu = None
        if odometry is not None:
            self.last_odometry, self.last_odometry_t = odometry, float(t)
        if imu is not None:
            self.last_imu = imu
        dt = float(t) - self.t
        if dt <= 0.0:
            return
        self.t = float(t)
        self.stats.predictions += 1
        lost = self.odometry_silent(t)
        odo = self.last_odometry
        if lost or odo is None:
            self.stats.odometry_timeouts += 1
            vx = vy = 0.0
            sv2 = cfg.lost_velocity_std_mps ** 2 / dt  # per-sqrt(s) density as a per-sample variance
        else:
            vx, vy = odo.vx, odo.vy
            speed = math.hypot(vx, vy)
            sv2 = cfg.odom_velocity_std_mps ** 2 + (cfg.odom_velocity_rel_std * speed) ** 2
        if imu is not None:
            measured_rate, gyro = imu.gyro_z, True
            sw2 = cfg.gyro_std_rps ** 2
        else:
            self.stats.imu_fallbacks += 1
            gyro = False
            if lost or odo is None:
                measured_rate, sw2 = 0.0, cfg.lost_yaw_rate_std_rps ** 2 / dt
            else:
                measured_rate = odo.wz
                sw2 = cfg.odom_yaw_rate_std_rps ** 2 + (cfg.odom_yaw_rate_rel_std * math.hypot(odo.vx, odo.vy)) ** 2
        x_new, f, g = motion_model(self.ekf.x[:, 0], vx, vy, measured_rate, dt, gyro)
        q_in = g @ np.diag([sv2, sv2, sw2]) @ g.T
        q = q_in + np.diag([cfg.process_xy_std_mps ** 2 * dt, cfg.process_xy_std_mps ** 2 * dt,
                            cfg.process_theta_std_rps ** 2 * dt, cfg.bias_walk_std ** 2 * dt])
        self.ekf.F, self.ekf.Q = f, q
        self.ekf.P = f @ self.ekf.P @ f.T + q
        self.ekf.P = 0.5 * (self.ekf.P + self.ekf.P.T)
        self.ekf.x = x_new.reshape(4, 1)

    # -- correction --------------------------------------------------------------------------------------------
    def innovation(self, marker: MarkerPose) -> tuple[np.ndarray, np.ndarray, float]:
        """Innovation (angle wrapped), its covariance and the squared Mahalanobis distance."""
        z = np.array([marker.x, marker.y, marker.theta], dtype=np.float64)
        r = z - self.pose
        r[2] = wrap_angle(r[2])
        s = _H @ self.ekf.P @ _H.T + self.ekf.R
        return r, s, float(r @ np.linalg.solve(s, r))

    def update_marker(self, t: float, marker: MarkerPose | None) -> bool:
        """Fuse one marker fix taken at ``t``; returns whether it was accepted (False for None)."""
        if marker is None:
            return False
        if not _finite(t):
            self.stats.rejected += 1
            return False
        if t > self.t:
            self.predict(t, None, self.last_imu)  # held inputs
        r, s, d2 = self.innovation(marker)
        cfg = self.config
        if not np.all(np.isfinite(r)):
            self.stats.rejected += 1
            return False
        if d2 > cfg.gate_chi2:
            self.stats.rejected += 1
            self._note_rejection(r, s, marker, t)
            return False
        self._rejected_chain.clear()
        z = np.array([[marker.x], [marker.y], [marker.theta]])
        self.ekf.update(z, HJacobian=lambda _x: _H, Hx=lambda x: x[:3], residual=_residual)
        self.ekf.x[2, 0] = wrap_angle(float(self.ekf.x[2, 0]))
        self.ekf.P = 0.5 * (self.ekf.P + self.ekf.P.T)
        self.stats.accepted += 1
        self.last_marker_t = float(t)
        return True

    def _note_rejection(self, r: np.ndarray, s: np.ndarray, marker: MarkerPose, t: float) -> None:
        if self._rejected_chain:
            d = r - self._rejected_chain[-1]
            d[2] = wrap_angle(d[2])
            if float(d @ np.linalg.solve(2.0 * s, d)) > self.config.gate_chi2:
                self._rejected_chain.clear()  # not the same offset: an outlier, start over
        self._rejected_chain.append(r)
        if len(self._rejected_chain) >= max(1, self.config.reinit_after_rejections):
            self.reinitialise(marker, t)

    def reinitialise(self, marker: MarkerPose, t: float) -> None:
        """Jump to a fix: pose from the marker with its noise, gyro bias and its variance kept."""
        bias_var = float(self.ekf.P[3, 3])
        self.ekf.x[:3, 0] = [marker.x, marker.y, wrap_angle(marker.theta)]
        self.ekf.P = np.zeros((4, 4))
        self.ekf.P[:3, :3] = self.ekf.R * 4.0
        self.ekf.P[3, 3] = bias_var
        self._rejected_chain.clear()
        self.stats.reinitialised += 1
        self.last_marker_t = float(t)


def motion_model(state: np.ndarray, vx: float, vy: float, measured_rate: float, dt: float, gyro: bool
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One prediction step: new state (4,), Jacobian F (4, 4) over the state, G (4, 3) over ``[vx, vy, rate]``.

    The yaw rate is ``measured_rate - bias`` for the gyro (``gyro=True``), the measured rate as it is
    otherwise. Position uses the midpoint heading: second order in the turn, within micrometres of the
    exact arc at tick rates.
    """
    x, y, th, b = (float(v) for v in np.asarray(state, dtype=np.float64).reshape(4))
    d_rate_db = -1.0 if gyro else 0.0
    rate = measured_rate + d_rate_db * b
    thm = th + 0.5 * rate * dt
    c, s = math.cos(thm), math.sin(thm)
    dx, dy = dt * (c * vx - s * vy), dt * (s * vx + c * vy)
    f = np.eye(4)
    f[0, 2], f[1, 2] = -dy, dx
    f[0, 3], f[1, 3] = -dy * 0.5 * dt * d_rate_db, dx * 0.5 * dt * d_rate_db
    f[2, 3] = dt * d_rate_db
    g = np.zeros((4, 3))
    g[0, 0], g[0, 1], g[1, 0], g[1, 1] = dt * c, -dt * s, dt * s, dt * c
    g[0, 2], g[1, 2] = -dy * 0.5 * dt, dx * 0.5 * dt
    g[2, 2] = dt
    return np.array([x + dx, y + dy, wrap_angle(th + rate * dt), b]), f, g


def _finite(*values: object) -> bool:
    """Every value a finite number (False for a non-number too)."""
    try:
        return all(math.isfinite(v) for v in values)  # type: ignore[arg-type]
    except TypeError:
        return False


def _residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    r = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    r[2, 0] = wrap_angle(float(r[2, 0]))
    return r
