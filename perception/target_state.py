"""The target's states and the horizons between them, defined once (the ``[mission.target]`` config section).

    waiting      never seen yet
    tracking     seen this tick (``reacquiring``: seen again this tick after a spell unseen, by the detector
                 and the target's learnt look)
    coasting     not seen for at most ``coast_s``: the target filter's prediction stands in for a
                 measurement (the robot keeps following it)
    lost         not seen for longer: no estimate; the mission tree's Recover subtree takes over (go to the
                 last known position, search, retry, then hold), and the robot's mode says how far it got

``forget_s`` is the target filter's memory: a measurement after a longer gap starts a new track where it
is seen, instead of being gated against a prediction that has drifted far. Every horizon is on the
mission clock (the frames' time), so it means the same in a fast simulation as on the robot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

WAITING, TRACKING, REACQUIRING, COASTING, LOST = "waiting", "tracking", "reacquiring", "coasting", "lost"
STATES = (WAITING, TRACKING, REACQUIRING, COASTING, LOST)
UNSEEN_STATES = (COASTING, LOST)  # a box after one of these is a reacquisition


@dataclass(frozen=True)
class TargetStateConfig:
    coast_s: float = 0.6  # predict the estimate this long after the last measurement; unseen longer: lost
    forget_s: float = 3.0  # the target filter restarts its track on a measurement after a longer gap
    accel_std_mps2: float = 0.5  # the target filter's process noise (perception.target_filter)


def unseen_state(ever_seen: bool, unseen_s: float, config: TargetStateConfig) -> str:
    """The state of a target that was not seen this tick, ``unseen_s`` after it last was."""
    if not ever_seen:
        return WAITING
    return COASTING if unseen_s <= config.coast_s else LOST


def estimate_is_fresh(since_update_s: float, config: TargetStateConfig) -> bool:
    """Whether the filter's prediction still stands for the target (``since_update_s`` after its last update)."""
    return math.isfinite(since_update_s) and since_update_s <= config.coast_s


def expected_position(last_xy, last_t: float, velocity, now: float, horizon_s: float,
                      moving_mps: float = 0.1) -> np.ndarray:
    """Where a target measured at ``last_xy`` at ``last_t`` should be at ``now``: carried on at its velocity
    (``(mean, cov)`` from the target filter at that measurement, or None) for at most ``horizon_s``. A person
    who walked out of view keeps walking, for a while. A velocity slower than ``moving_mps``, or within two of
    its own standard deviations of zero, leaves the target where it was."""
    xy = np.asarray(last_xy, dtype=np.float64)
    if velocity is None or horizon_s <= 0.0:
        return xy
    v, cov = np.asarray(velocity[0], dtype=np.float64), np.asarray(velocity[1], dtype=np.float64)
    speed = float(np.hypot(v[0], v[1]))
    std = math.sqrt(max(0.0, float(np.trace(cov)) / 2.0))
    if not math.isfinite(speed) or not math.isfinite(std) or speed < max(moving_mps, 2.0 * std):
        return xy
    return xy + v * min(horizon_s, max(0.0, float(now) - float(last_t)))
