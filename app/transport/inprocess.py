"""The default transport: an in-process hub several robots attach to (tests, single-process simulation).

Publishing encodes the message and hands the bytes to every *other* attached robot, so received messages
go through exactly the validation a network transport applies. Liveness is by publication: a robot that has
not published for ``lease_s`` (on the bus clock's time line) is not in :meth:`InProcessTransport.peers_alive`.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from app.transport import (
    DEFAULT_PEER_QUEUE_LEN,
    DEFAULT_QUEUE_LEN,
    Inbox,
    InboxTransport,
    TransportError,
    TransportStats,
)
from app.transport.messages import (
    DEFAULT_LIMITS,
    DEFAULT_MAX_AGE_S,
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_FUTURE_S,
    EstimateMessage,
    Limits,
)

DEFAULT_LEASE_S = 1.0


class InProcessBus:
    """The hub: robot id -> inbox, and when each robot last published."""

    def __init__(self) -> None:
        self._inboxes: dict[str, Inbox] = {}
        self._last_seen: dict[str, float] = {}
        self._lock = threading.Lock()

    def attach(self, robot: str, inbox: Inbox) -> None:
        with self._lock:
            if robot in self._inboxes:
                raise TransportError(f"robot {robot!r} is already attached to this bus")
            self._inboxes[robot] = inbox

    def detach(self, robot: str) -> None:
        with self._lock:
            self._inboxes.pop(robot, None)
            self._last_seen.pop(robot, None)

    def deliver(self, sender: str, data: bytes, now: float) -> int:
        """Give ``data`` to every robot but ``sender``; returns how many got it."""
        with self._lock:
            self._last_seen[sender] = now
            targets = [inbox for robot, inbox in self._inboxes.items() if robot != sender]
        for inbox in targets:
            inbox.push(data, sender)
        return len(targets)

    def inject(self, robot: str, data: bytes, source: str | None = None) -> None:
        """Put raw bytes straight into ``robot``'s inbox (fault injection for tests)."""
        with self._lock:
            inbox = self._inboxes[robot]
        inbox.push(data, source)

    def last_seen(self) -> dict[str, float]:
        with self._lock:
            return dict(self._last_seen)

    @property
    def robots(self) -> set[str]:
        with self._lock:
            return set(self._inboxes)


class InProcessTransport(InboxTransport):
    """One robot's end of an :class:`InProcessBus`. ``clock`` gives the time used for liveness and for
    stale/future checks (default ``time.time``; pass the simulator's clock in simulation); the receive limits
    as in :class:`app.transport.Inbox`."""

    def __init__(self, robot: str, bus: InProcessBus | None = None, clock: Callable[[], float] = time.time,
                 lease_s: float = DEFAULT_LEASE_S, max_age_s: float = DEFAULT_MAX_AGE_S,
                 max_future_s: float = DEFAULT_MAX_FUTURE_S, max_bytes: int = DEFAULT_MAX_BYTES,
                 queue_len: int = DEFAULT_QUEUE_LEN, peer_queue_len: int = DEFAULT_PEER_QUEUE_LEN,
                 limits: Limits = DEFAULT_LIMITS) -> None:
        if not isinstance(robot, str) or not robot:
            raise TransportError("robot id must be a non-empty string")
        if lease_s <= 0:
            raise TransportError(f"lease_s must be > 0, got {lease_s}")
        self.robot = robot
        self.bus = bus if bus is not None else InProcessBus()
        self.clock = clock
        self.lease_s = float(lease_s)
        self.stats = TransportStats()
        self._inbox = Inbox(robot, self.stats, clock, max_age_s, max_future_s, max_bytes, queue_len, peer_queue_len,
                            limits)
        self._closed = False
        self.bus.attach(robot, self._inbox)

    def publish(self, msg: EstimateMessage) -> None:
        if self._closed:
            raise TransportError(f"transport for {self.robot!r} is closed")
        if msg.robot != self.robot:
            raise TransportError(f"robot {self.robot!r} cannot publish a message signed {msg.robot!r}")
        self.bus.deliver(self.robot, msg.encode(), self.clock())
        self.stats.sent += 1

    def peers_alive(self, now: float | None = None) -> set[str]:
        now = self.clock() if now is None else now
        return {r for r, t in self.bus.last_seen().items() if r != self.robot and now - t <= self.lease_s}

    def close(self) -> None:
        if not self._closed:
            self._closed = True
            self.bus.detach(self.robot)

