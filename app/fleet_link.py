"""Between the fleet behaviours and a transport: observations out as estimate messages, messages in as
observations (the behaviours never see the wire format), the mission's fleet limits applied to what comes in,
and a rate-limited console notice of what the transports rejected."""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from app.transport import Transport
from app.transport.messages import (
    DEFAULT_MAX_POSITION_M,
    DEFAULT_MAX_STD_M,
    DEFAULT_MIN_STD_M,
    MAX_RAY_DIRECTION,
    EstimateMessage,
    Limits,
    MessageError,
    check_plausible,
)
from perception.fleet_fusion import Observation
from perception.triangulation import Ray

NOTICE_PERIOD_S = 5.0  # at most one console notice of rejections this often (wall time)


def to_message(obs: Observation) -> EstimateMessage:
    return EstimateMessage(
        robot=obs.robot, t=obs.t, sensor=obs.sensor,
        mean=None if obs.xy is None else tuple(float(v) for v in obs.xy[:2]),
        cov=None if obs.cov is None else np.asarray(obs.cov, float)[:2, :2].tolist(),
        ray=None if obs.ray is None else (tuple(obs.ray.origin), tuple(obs.ray.direction)),
        pose=None if obs.pose is None else tuple(float(v) for v in obs.pose[:3]), claim=obs.claim)


def to_observation(msg: EstimateMessage) -> Observation:
    ray = None if msg.ray is None else Ray(np.asarray(msg.ray[0], float), np.asarray(msg.ray[1], float))
    return Observation(msg.robot, msg.t, msg.sensor, None if msg.mean is None else np.asarray(msg.mean, float),
                       None if msg.cov is None else np.asarray(msg.cov, float), ray,
                       None if msg.pose is None else np.asarray(msg.pose, float), msg.claim)


def sendable(obs: Observation, limits: Limits) -> Observation | None:
    """``obs`` as peers will accept it: a covariance tighter than ``limits.min_std_m`` widened to it (a more
    cautious claim), and an estimate, ray or pose they would refuse left out, so that one implausible part does
    not get the whole message, pose included, refused by every peer. None when nothing is left."""
    xy, cov, ray, pose = obs.xy, obs.cov, obs.ray, obs.pose
    if xy is not None:
        xy, cov = _plausible_estimate(np.asarray(xy, float)[:2], np.asarray(cov, float)[:2, :2], limits)
    if ray is not None:
        origin, direction = np.asarray(ray.origin, float), np.asarray(ray.direction, float)
        norm = float(np.linalg.norm(direction)) if np.all(np.isfinite(direction)) else math.inf
        if not (np.all(np.isfinite(origin)) and np.all(np.abs(origin) <= limits.max_position_m)
                and 1e-9 <= norm <= MAX_RAY_DIRECTION):
            ray = None
    if pose is not None:
        p = np.asarray(pose, float)
        if not (np.all(np.isfinite(p[:3])) and np.all(np.abs(p[:2]) <= limits.max_position_m)):
            pose = None
    if xy is None and ray is None and pose is None:
        return None
    if xy is obs.xy and cov is obs.cov and ray is obs.ray and pose is obs.pose:
        return obs
    return Observation(obs.robot, obs.t, obs.sensor, xy, cov, ray, pose, obs.claim)


def _plausible_estimate(xy: np.ndarray, cov: np.ndarray, limits: Limits):
    if not (np.all(np.isfinite(xy)) and np.all(np.isfinite(cov)) and np.all(np.abs(xy) <= limits.max_position_m)):
        return None, None
    sym = 0.5 * (cov + cov.T)
    lam, vec = np.linalg.eigh(sym)
    if lam[-1] > limits.max_std_m**2 or lam[0] <= 0.0:
        return None, None  # too vague to help, or not a covariance
    floor = limits.min_std_m**2
    if lam[0] < floor * 1.001:  # a margin: the receiver computes the eigenvalues again, its own way
        sym = vec @ np.diag(np.maximum(lam, floor * 1.001)) @ vec.T
        sym = 0.5 * (sym + sym.T)
    return xy, sym


def fleet_limits(fc: Any) -> Limits:
    """The plausibility limits a fleet config asks for: ``max_position_m``, ``min_std_m``, ``max_std_m`` (a config
    without them: the defaults). A ConfigError naming the keys for values that make no sense."""
    from app.config import ConfigError

    values = {k: getattr(fc, k, d) for k, d in (("max_position_m", DEFAULT_MAX_POSITION_M),
                                                ("min_std_m", DEFAULT_MIN_STD_M), ("max_std_m", DEFAULT_MAX_STD_M))}
    try:
        return Limits(**values)
    except (TypeError, ValueError) as exc:
        raise ConfigError([f"fleet.max_position_m/min_std_m/max_std_m: {exc}"], "fleet") from None


def count_rejection(stats: Any, reason: str) -> None:
    """Count on a :class:`app.transport.TransportStats`, or on any ``stats`` with a ``rejected`` Counter."""
    count = getattr(stats, "count", None)
    if callable(count):
        count(reason)
    else:
        stats.rejected[reason] += 1


def rejected_counts(stats: Any) -> dict[str, int]:
    """A copy of ``stats``' rejections by reason (non-zero only), safe against a receive thread counting."""
    snap = getattr(stats, "rejected_snapshot", None)
    return snap() if callable(snap) else {k: v for k, v in sorted(dict(stats.rejected).items()) if v}


class FleetLink:
    """Wraps a :class:`app.transport.Transport` for the fleet behaviours.

    ``limits`` (plausibility) and ``max_age_s`` (older messages are ``stale``) come from the mission's fleet
    config: they are handed to the transport's own receive path when it takes them (``configure``), and applied
    here as well, so a transport built without them (the CLI's zenoh factory, a test double) is held to them too.
    ``clock`` is the fleet's time line, for the age check.
    """

    def __init__(self, transport: Transport, clock: Callable[[], float] | None = None,
                 max_age_s: float | None = None, limits: Limits | None = None) -> None:
        self.transport = transport
        self.clock = clock
        self.max_age_s = max_age_s
        self.limits = limits
        configure = getattr(transport, "configure", None)
        if callable(configure) and (limits is not None or max_age_s is not None):
            configure(limits=limits, max_age_s=max_age_s)

    @property
    def stats(self):
        return self.transport.stats

    def sendable(self, obs: Observation) -> Observation | None:
        """``obs`` as the peers will accept it (see :func:`sendable`); as it is without limits."""
        return obs if self.limits is None else sendable(obs, self.limits)

    def publish(self, obs: Observation) -> None:
        self.transport.publish(to_message(obs))

    def poll(self) -> list[Observation]:
        messages = self.transport.poll()
        now = self.clock() if self.clock is not None and self.max_age_s is not None else None
        out: list[Observation] = []
        for m in messages:
            reason = self._reject(m, now)
            if reason is None:
                out.append(to_observation(m))
            else:
                count_rejection(self.transport.stats, reason)
        return out

    def _reject(self, msg: EstimateMessage, now: float | None) -> str | None:
        if self.limits is not None:
            try:
                check_plausible(msg, self.limits)
            except MessageError as exc:
                return exc.reason
        if now is not None and now - msg.t > self.max_age_s:
            return "stale"
        return None

    def peers_alive(self, now: float) -> set[str]:
        return self.transport.peers_alive(now)

    def close(self) -> None:
        self.transport.close()


def _stderr(line: str) -> None:
    from tqdm import tqdm  # through tqdm: a progress bar on the console stays whole

    tqdm.write(line, file=sys.stderr)


class RejectionNotice:
    """One console line naming the fleet messages rejected since the last notice, by robot and reason, at most
    every ``period_s`` of wall time. Why: rejections were only in the report, so a robot under a flood or a
    forger looked healthy while the mission ran."""

    def __init__(self, links: Mapping[str, Any], period_s: float = NOTICE_PERIOD_S,
                 write: Callable[[str], None] = _stderr, clock: Callable[[], float] = time.monotonic) -> None:
        self.links = dict(links)
        self.period_s = float(period_s)
        self.write = write
        self.clock = clock
        self._shown: dict[str, dict[str, int]] = {name: {} for name in self.links}
        self._last = -math.inf

    def check(self, final: bool = False) -> str | None:
        """Write (and return) the notice when there is something new and the period has passed (``final``:
        whatever the period, at the end of a run)."""
        now = self.clock()
        if not self.links or (not final and now - self._last < self.period_s):
            return None
        parts = []
        for name, link in self.links.items():
            counts = rejected_counts(link.stats)
            new = {k: v - self._shown[name].get(k, 0) for k, v in counts.items() if v > self._shown[name].get(k, 0)}
            if new:
                parts.append(f"{name} {sum(new.values())} ({', '.join(f'{k} {v}' for k, v in new.items())})")
                self._shown[name] = counts
        if not parts:
            return None
        self._last = now
        line = f"fleet: messages rejected since the last notice: {'; '.join(parts)}"
        self.write(line)
        return line
