"""The obstacle-avoidance escalation as a small named state machine, timed on the mission clock, and the speed
the robot may drive at with the room it has.

    clear --blocked within the margin--> stop --stop_s--> back_off --back_off_s--> other_side --back_off_s--> clear

The escalation starts only when something on the path is within the margin the robot keeps standing still;
farther off, the robot drives no faster than it can stop in the room it has (``safe_speed``: stage ``slow``),
and within the steering band it slows and turns toward free space (``steer``). While it is not ``clear`` the
escalation owns the robot's command: stand still, back off straight, then turn on the spot toward the side
that had more room. It ends early once the way is free again (``relieve``): a stop as soon as nothing is within
the margin (someone stepped out of the path), a back-off or a turn once the path is clear to the steering band
as well, so that the robot never stands, backs or turns away from a free corridor. The tree's
``AvoidObstacles`` behaviour drives it and reports its stage on the blackboard (``avoid/stage``) and in the
robot's mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

CLEAR, SLOW, ADJUST, STEER, STOP, BACK_OFF, OTHER_SIDE = ("clear", "slow", "adjust", "steer", "stop", "back_off",
                                                         "other_side")
ESCALATION = (STOP, BACK_OFF, OTHER_SIDE)  # in order; each lasts its own time

Command = tuple[float, float, float]


def stopping_distance(speed_mps: float, reaction_s: float, decel_mps2: float, margin_m: float) -> float:
    """Distance from the robot's edge it needs to stand still with ``margin_m`` to spare, driving at ``speed_mps``:
    what it covers before the command takes effect (a frame's age and a tick) and while braking, v^2 / (2 a)."""
    v = max(0.0, speed_mps)
    return margin_m + v * reaction_s + v * v / (2.0 * decel_mps2)


def safe_speed(room_m: float, reaction_s: float, decel_mps2: float, margin_m: float) -> float:
    """The highest speed whose stopping distance fits in ``room_m`` (from the robot's edge): the inverse of
    ``stopping_distance``; 0 when the room is within the margin."""
    extra = room_m - margin_m
    if extra <= 0.0:
        return 0.0
    return decel_mps2 * (-reaction_s + math.sqrt(reaction_s * reaction_s + 2.0 * extra / decel_mps2))


@dataclass
class AvoidEscalation:
    stop_s: float = 0.6
    back_off_s: float = 1.2
    back_off_speed_mps: float = 0.15
    turn_rate_rps: float = 0.9
    stage: str = CLEAR
    since: float = 0.0  # mission time the stage began
    side: float = 1.0  # +1: turn left on ``other_side``, -1: right

    @property
    def active(self) -> bool:
        return self.stage in ESCALATION

    def start(self, now: float, side: float) -> None:
        """The corridor is blocked within the danger distance: stop first."""
        self.stage, self.since, self.side = STOP, now, 1.0 if side >= 0 else -1.0

    def step(self, now: float) -> Command | None:
        """Advance by the mission clock; the command of the current stage, or None once it is over (``clear``)."""
        if not self.active:
            return None
        # a stage ends at its boundary, not at the tick that notices it: after a late tick (or a gap in the
        # frames) the escalation is where its times say, and it is over once their sum has passed
        while self.active and now - self.since >= self._limit():
            self.since += self._limit()
            nxt = ESCALATION.index(self.stage) + 1
            self.stage = ESCALATION[nxt] if nxt < len(ESCALATION) else CLEAR
        return self.command() if self.active else None

    def relieve(self, stop_clear: bool, slow_clear: bool) -> None:
        """End the escalation when the way is free: a stop once nothing is within the stopping distance, a
        back-off or a turn once the path is clear to the slowing distance too (a margin against stopping,
        backing a little and stopping again in front of the same obstacle)."""
        if (self.stage == STOP and stop_clear) or (self.stage in (BACK_OFF, OTHER_SIDE) and slow_clear):
            self.stage = CLEAR

    def reset(self) -> None:
        self.stage = CLEAR

    def _limit(self) -> float:
        return self.stop_s if self.stage == STOP else self.back_off_s

    def command(self) -> Command:
        return {STOP: (0.0, 0.0, 0.0), BACK_OFF: (-self.back_off_speed_mps, 0.0, 0.0),
                OTHER_SIDE: (0.0, 0.0, self.turn_rate_rps * self.side)}[self.stage]
