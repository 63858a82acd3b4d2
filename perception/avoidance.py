"""The obstacle-avoidance escalation as a small named state machine, timed on the mission clock.

    clear --blocked within danger--> stop --stop_s--> back_off --back_off_s--> other_side --back_off_s--> clear

While it is not ``clear`` the escalation owns the robot's command: stand still, back off straight, then
turn on the spot toward the side that had more room. A corridor blocked only within the slow distance
never escalates (the behaviour slows and steers instead: ``STEER``). The tree's ``AvoidObstacles``
behaviour drives it and reports its stage on the blackboard (``avoid/stage``) and in the robot's mode.
"""

from __future__ import annotations

from dataclasses import dataclass

CLEAR, STEER, STOP, BACK_OFF, OTHER_SIDE = "clear", "steer", "stop", "back_off", "other_side"
ESCALATION = (STOP, BACK_OFF, OTHER_SIDE)  # in order; each lasts its own time

Command = tuple[float, float, float]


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

    def reset(self) -> None:
        self.stage = CLEAR

    def _limit(self) -> float:
        return self.stop_s if self.stage == STOP else self.back_off_s

    def command(self) -> Command:
        return {STOP: (0.0, 0.0, 0.0), BACK_OFF: (-self.back_off_speed_mps, 0.0, 0.0),
                OTHER_SIDE: (0.0, 0.0, self.turn_rate_rps * self.side)}[self.stage]
