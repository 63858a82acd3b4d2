"""Between the fleet behaviours and a transport: observations out as estimate messages, messages in as
observations (the behaviours never see the wire format)."""

from __future__ import annotations

import numpy as np

from app.transport import Transport
from app.transport.messages import EstimateMessage
from perception.fleet_fusion import Observation
from perception.triangulation import Ray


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


class FleetLink:
    """Wraps a :class:`app.transport.Transport` for the fleet behaviours."""

    def __init__(self, transport: Transport) -> None:
        self.transport = transport

    @property
    def stats(self):
        return self.transport.stats

    def publish(self, obs: Observation) -> None:
        self.transport.publish(to_message(obs))

    def poll(self) -> list[Observation]:
        return [to_observation(m) for m in self.transport.poll()]

    def peers_alive(self, now: float) -> set[str]:
        return self.transport.peers_alive(now)

    def close(self) -> None:
        self.transport.close()
