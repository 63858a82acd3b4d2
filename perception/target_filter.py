"""Target track in the world frame: a constant-velocity Kalman filter over ``[x, y, vx, vy]``.

Measurements are world positions with covariance (:func:`perception.projection.project_box`).
Each is gated on its squared Mahalanobis distance (chi-square 99 % for 2 dof). A gate alone can
lock a track out for good once the target really is elsewhere (a missed turn, a wrong association
that was later fixed), so rejected measurements that agree with each other are collected and,
after ``reinit_after`` of them, the track restarts from them. A rejected measurement that jumped toward the sensor
(``origin``) on the target's line of sight, nearer than the last accepted one by more than ``occluder_margin_m``
plus a walk at ``max_speed_mps`` since, ranges something between the sensor and the target: a box it walks
behind fills the lower part of its box in the image, and the depth there is the box's. It joins no such run,
and nor do the rejected measurements after it that hit the same place (``occluder_stay_m``), so an occluder
that stays put cannot take the track over: the track coasts instead. A target that stops or turns back while
the prediction runs on is nearer than the prediction, but not nearer than it could walk: its run restarts the
track as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter

_H = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])


@dataclass(frozen=True)
class TargetFilterConfig:
    accel_std_mps2: float = 0.5  # white-acceleration process noise: a walking person's changes of pace and heading
    gate_chi2: float = 9.21  # chi-square 99 % for 2 dof
    max_coast_s: float = 3.0  # beyond this without an update the track is lost; the next measurement restarts it
    initial_velocity_std_mps: float = 1.0  # a person walks at up to ~1.5 m/s
    reinit_after: int = 5  # consecutive, mutually consistent rejections before restarting
    max_speed_mps: float = 2.5  # how far two consecutive rejected measurements may be apart and still agree
    occluder_margin_m: float = 0.3  # a rejected measurement this much nearer on the track's line of sight: occluded
    occluder_offset_m: float = 0.4  # ... where the track lies within this of the measurement's line of sight
    occluder_stay_m: float = 0.25  # later rejected measurements this near the first occluder hit: the same occluder


@dataclass
class TargetFilterStats:
    updates: int = 0
    accepted: int = 0
    rejected: int = 0
    initialised: int = 0  # first measurement, after reset or coasting too long
    reinitialised: int = 0  # restarts from a run of consistent rejected measurements
    occluded: int = 0  # rejected measurements in front of the track (joined no run)


class TargetFilter:
    def __init__(self, config: TargetFilterConfig | None = None) -> None:
        self.config = config or TargetFilterConfig()
        self.kf = KalmanFilter(dim_x=4, dim_z=2)
        self.kf.H = _H.copy()
        self.stats = TargetFilterStats()
        self.t: float | None = None  # time of the state
        self.last_update_t: float | None = None
        self._chain: list[tuple[float, np.ndarray, np.ndarray]] = []  # consecutive rejected (t, z, R)
        self.last_z: tuple[float, np.ndarray] | None = None  # the last accepted measurement (t, z)
        self._occluder: np.ndarray | None = None  # where the first measurement in front of the track hit

    # -- model -------------------------------------------------------------------------------------------------
    def _fq(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        q = Q_discrete_white_noise(dim=2, dt=dt, var=self.config.accel_std_mps2 ** 2, block_size=2,
                                   order_by_dim=False)
        return f, q

    @property
    def initialised(self) -> bool:
        return self.t is not None

    def reset(self) -> None:
        self.t = None
        self.last_update_t = None
        self.last_z = self._occluder = None
        self._chain.clear()

    def _init(self, t: float, z: np.ndarray, r: np.ndarray) -> None:
        v2 = self.config.initial_velocity_std_mps ** 2
        self.kf.x = np.array([[z[0]], [z[1]], [0.0], [0.0]])
        self.kf.P = np.zeros((4, 4))
        self.kf.P[:2, :2] = r
        self.kf.P[2, 2] = self.kf.P[3, 3] = v2
        self.t = self.last_update_t = float(t)
        self.last_z, self._occluder = (float(t), z.copy()), None
        self._chain.clear()

    def _advance(self, t: float) -> None:
        assert self.t is not None
        dt = float(t) - self.t
        if dt > 0.0:
            self.kf.F, self.kf.Q = self._fq(dt)
            self.kf.predict()
            self.t = float(t)

    # -- interface ---------------------------------------------------------------------------------------------
    def update(self, t: float, xy, cov, origin=None) -> bool:
        """Fuse a world position measured at ``t`` from a sensor at ``origin`` (world xy; None: unknown); returns
        whether it was accepted into the track.

        Initialises on the first measurement, after :meth:`reset` and after coasting beyond
        ``max_coast_s``. A measurement older than the state is applied at the state's time (no negative step).
        A NaN or infinite position, covariance or time is rejected: it would poison the track for good.
        """
        z = np.asarray(xy, dtype=np.float64).reshape(2)
        r = np.asarray(cov, dtype=np.float64).reshape(2, 2)
        if not (np.all(np.isfinite(z)) and np.all(np.isfinite(r)) and math.isfinite(t)):
            self.stats.rejected += 1
            return False
        self.stats.updates += 1
        if self.t is None or self.time_since_update(t) > self.config.max_coast_s:
            self._init(t, z, r)
            self.stats.initialised += 1
            self.stats.accepted += 1
            return True
        self._advance(t)
        d2 = self.mahalanobis2(z, r)
        if d2 > self.config.gate_chi2:
            self.stats.rejected += 1
            if origin is not None and (self.in_front(z, origin, t) or self._on_occluder(z)):
                if self._occluder is None:
                    self._occluder = z.copy()
                self.stats.occluded += 1
            else:
                self._note_rejection(float(t), z, r)
            return False
        self._chain.clear()
        self.kf.update(z.reshape(2, 1), R=r)
        self.kf.P = 0.5 * (self.kf.P + self.kf.P.T)
        self.last_update_t = max(float(t), self.last_update_t or float(t))
        self.last_z, self._occluder = (float(t), z.copy()), None
        self.stats.accepted += 1
        return True

    def mahalanobis2(self, xy, cov) -> float:
        """Squared Mahalanobis distance of a measurement from the current state (no prediction)."""
        z = np.asarray(xy, dtype=np.float64).reshape(2)
        y = z - self.kf.x[:2, 0]
        s = self.kf.P[:2, :2] + np.asarray(cov, dtype=np.float64).reshape(2, 2)
        return float(y @ np.linalg.solve(s, y))

    def in_front(self, xy, origin, t: float) -> bool:
        """Whether ``xy``, measured at ``t``, lies between ``origin`` and the target: on the line of sight from
        ``origin`` through it (the last accepted measurement within ``occluder_offset_m`` of that line), and nearer
        than that measurement by more than ``occluder_margin_m`` plus a walk at ``max_speed_mps`` since."""
        o = np.asarray(origin, dtype=np.float64).reshape(-1)[:2]
        if not np.all(np.isfinite(o)) or self.last_z is None:
            return False
        ray = np.asarray(xy, dtype=np.float64).reshape(2) - o
        near = float(np.hypot(ray[0], ray[1]))
        if near < 1e-6:
            return False
        # judged against the last accepted measurement, not the prediction: a target that stopped or turned back
        # while the prediction runs on is "in front" of the prediction too, but no nearer than it could walk
        t_last, z_last = self.last_z
        reach = self.config.occluder_margin_m + self.config.max_speed_mps * max(0.0, float(t) - t_last)
        track = z_last - o
        along = float(track @ ray) / near
        offset = abs(float(ray[0] * track[1] - ray[1] * track[0])) / near
        return along - near > reach and offset <= self.config.occluder_offset_m

    def _on_occluder(self, z: np.ndarray) -> bool:
        """Whether a rejected measurement hits where the first one in front of the track did: an occluder stays
        put while the target behind it walks on, so it stays in front however long the target takes to re-emerge."""
        return self._occluder is not None and float(np.hypot(*(z - self._occluder))) <= self.config.occluder_stay_m

    def _note_rejection(self, t: float, z: np.ndarray, r: np.ndarray) -> None:
        if self._chain:
            t0, z0, r0 = self._chain[-1]
            reach = self.config.max_speed_mps * max(0.0, t - t0)
            d = z - z0
            dist = float(np.hypot(d[0], d[1]))
            excess = max(0.0, dist - reach)  # motion within max speed is free; the rest must be noise
            d_excess = d * (excess / dist) if dist > 0 else d
            if float(d_excess @ np.linalg.solve(r + r0, d_excess)) > self.config.gate_chi2:
                self._chain.clear()
        self._chain.append((t, z, r))
        if len(self._chain) >= max(1, self.config.reinit_after):
            chain = list(self._chain)
            self._init(*chain[0])
            for tk, zk, rk in chain[1:]:
                self._advance(tk)
                self.kf.update(zk.reshape(2, 1), R=rk)
            self.last_update_t = chain[-1][0]
            self.last_z = (chain[-1][0], chain[-1][1].copy())
            self.stats.reinitialised += 1

    def predict(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Mean (2,) and covariance (2, 2) of the position at ``t``; the state is left as it is."""
        if self.t is None:
            raise RuntimeError("TargetFilter.predict before any measurement")
        x, p = self.kf.x, self.kf.P
        dt = float(t) - self.t
        if dt > 0.0:
            f, q = self._fq(dt)
            x, p = f @ x, f @ p @ f.T + q
        return x[:2, 0].copy(), p[:2, :2].copy()

    def estimate(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Position mean and covariance at the state's time, None before any measurement."""
        if self.t is None:
            return None
        return self.kf.x[:2, 0].copy(), self.kf.P[:2, :2].copy()

    @property
    def state(self) -> np.ndarray | None:
        return None if self.t is None else self.kf.x[:, 0].copy()

    @property
    def state_cov(self) -> np.ndarray | None:
        return None if self.t is None else self.kf.P.copy()

    @property
    def velocity(self) -> np.ndarray | None:
        return None if self.t is None else self.kf.x[2:, 0].copy()

    def predict_velocity(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Velocity and its covariance at ``t`` (the model keeps the velocity; its uncertainty grows)."""
        assert self.t is not None, "predict_velocity before the first update"
        dt = max(0.0, float(t) - self.t)
        f, q = self._fq(dt)
        p = f @ self.kf.P @ f.T + q
        return self.kf.x[2:, 0].copy(), p[2:, 2:].copy()

    def time_since_update(self, t: float) -> float:
        return math.inf if self.last_update_t is None else float(t) - self.last_update_t

    def lost(self, t: float) -> bool:
        return self.time_since_update(t) > self.config.max_coast_s
