"""Robot-to-robot transport of target estimates.

One small :class:`Transport` protocol, two implementations chosen by name in :mod:`app.transport.registry`:
``inprocess`` (the default: tests and single-process simulation) and ``zenoh`` (peer-to-peer over the network,
optional TLS with mutual authentication). Both run every received payload through the same
:func:`app.transport.messages.decode`, count rejections by reason and never raise from the receive path.
"""

from __future__ import annotations

import threading
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from app.transport.messages import (
    DEFAULT_MAX_AGE_S,
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_FUTURE_S,
    EstimateMessage,
    MessageError,
    decode,
)

__all__ = ["EstimateMessage", "Inbox", "MessageError", "Transport", "TransportError", "TransportStats", "decode"]

DEFAULT_QUEUE_LEN = 1024


class TransportError(RuntimeError):
    """A transport that cannot be built or used as asked (unknown name or key, bad config, closed)."""


@dataclass
class TransportStats:
    """Counters: ``sent``, ``received`` (accepted), ``rejected`` by reason: a :data:`messages.REASONS` entry,
    ``robot_mismatch`` (the id in the message is ours, or not the sender's), ``queue_full`` (payloads arrive
    faster than :meth:`Transport.poll` drains them; the oldest is dropped) or ``internal``."""

    sent: int = 0
    received: int = 0
    rejected: Counter = field(default_factory=Counter)

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())

    def as_dict(self) -> dict:
        return {"sent": self.sent, "received": self.received, "rejected": dict(self.rejected)}


@runtime_checkable
class Transport(Protocol):
    robot: str
    stats: TransportStats

    def publish(self, msg: EstimateMessage) -> None: ...

    def poll(self) -> list[EstimateMessage]:
        """Messages from other robots received since the last poll, validated; never raises on bad input."""
        ...

    def peers_alive(self, now: float) -> set[str]:
        """Other robots currently considered alive."""
        ...

    def close(self) -> None: ...


class Inbox:
    """Thread-safe queue of raw payloads, validated when drained (so staleness is judged at poll time).

    Shared by the transports: ``push`` may be called from any thread (zenoh callbacks), ``drain`` from the
    owner's loop. Bounded: beyond ``maxlen`` the oldest payload is dropped and counted as ``queue_full``.
    """

    def __init__(self, robot: str, stats: TransportStats, clock: Callable[[], float],
                 max_age_s: float = DEFAULT_MAX_AGE_S, max_future_s: float = DEFAULT_MAX_FUTURE_S,
                 max_bytes: int = DEFAULT_MAX_BYTES, maxlen: int = DEFAULT_QUEUE_LEN) -> None:
        self.robot = robot
        self.stats = stats
        self.clock = clock
        self.max_age_s = float(max_age_s)
        self.max_future_s = float(max_future_s)
        self.max_bytes = int(max_bytes)
        self._queue: deque[tuple[bytes, str | None]] = deque()
        self._maxlen = int(maxlen)
        self._lock = threading.Lock()
        self._arrived = threading.Condition(self._lock)

    def wait(self, timeout: float) -> bool:
        """Block (releasing the GIL) until a payload is queued or ``timeout`` s pass; True when one is."""
        with self._arrived:
            return self._arrived.wait_for(lambda: bool(self._queue), timeout)

    def push(self, data: bytes, source: str | None = None) -> None:
        """Queue ``data``; ``source`` is the robot the channel says sent it (zenoh: from the key), checked
        against the id inside the message when drained."""
        with self._lock:
            if len(self._queue) >= self._maxlen:
                self._queue.popleft()
                self.stats.rejected["queue_full"] += 1
            self._queue.append((data, source))
            self._arrived.notify_all()

    def drain(self) -> list[EstimateMessage]:
        with self._lock:
            payloads = list(self._queue)
            self._queue.clear()
        now = self.clock()
        out: list[EstimateMessage] = []
        for data, source in payloads:
            try:
                msg = decode(data, now, self.max_age_s, self.max_future_s, self.max_bytes)
            except MessageError as exc:
                self.stats.rejected[exc.reason] += 1
                continue
            except Exception:  # the receive path must never crash the loop
                self.stats.rejected["internal"] += 1
                continue
            if msg.robot == self.robot or (source is not None and msg.robot != source):
                # our own id from someone else, or a body that disagrees with its key: spoofed or misrouted
                self.stats.rejected["robot_mismatch"] += 1
                continue
            self.stats.received += 1
            out.append(msg)
        return out


class InboxTransport:
    """What every transport built on an :class:`Inbox` shares: draining, waiting, and closing as a context.

    Subclasses set ``self._inbox`` and ``self._closed`` and implement ``publish``, ``peers_alive`` and ``close``.
    """

    _inbox: Inbox
    _closed: bool

    def poll(self) -> list[EstimateMessage]:
        return [] if self._closed else self._inbox.drain()

    def wait(self, timeout: float) -> bool:
        """Block until something is waiting for :meth:`poll` (or ``timeout`` s); not part of the protocol.
        Prefer it to a busy :meth:`poll` loop, which starves the receiving thread of the GIL."""
        return False if self._closed else self._inbox.wait(timeout)

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
