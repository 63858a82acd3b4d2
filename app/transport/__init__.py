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
    DEFAULT_LIMITS,
    DEFAULT_MAX_AGE_S,
    DEFAULT_MAX_BYTES,
    DEFAULT_MAX_FUTURE_S,
    EstimateMessage,
    Limits,
    MessageError,
    decode,
)

__all__ = ["TRANSPORT_REASONS", "EstimateMessage", "Inbox", "Limits", "MessageError", "Transport", "TransportError",
           "TransportStats", "decode"]

DEFAULT_QUEUE_LEN = 1024  # payloads waiting for a poll, all senders together
DEFAULT_PEER_QUEUE_LEN = 64  # from one sender: a flooding peer loses its own oldest, not the others' messages
MAX_TRACKED_PEERS = 1024  # senders whose last stamp is kept for the replay check

# Rejections the transport itself makes, after decode's (messages.REASONS): a message claiming to be ours or
# arriving on our own key, an id that disagrees with the channel's sender, a stamp older than the last accepted
# from that sender, one sender over its queue share, the whole queue over its bound, an internal error.
TRANSPORT_REASONS = ("forged_own", "robot_mismatch", "replay", "flood", "queue_full", "internal")


class TransportError(RuntimeError):
    """A transport that cannot be built or used as asked (unknown name or key, bad config, closed)."""


@dataclass
class TransportStats:
    """Counters: ``sent``, ``received`` (accepted), ``rejected`` by reason: a :data:`messages.REASONS` or
    :data:`TRANSPORT_REASONS` entry. Updated from receive threads too: count with :meth:`count` and read with
    :meth:`rejected_snapshot` (a plain dict copied under the lock) from another thread."""

    sent: int = 0
    received: int = 0
    rejected: Counter = field(default_factory=Counter)
    _lock: threading.Lock = field(default_factory=threading.Lock, repr=False, compare=False)

    def count(self, reason: str, n: int = 1) -> None:
        with self._lock:
            self.rejected[reason] += n

    def rejected_snapshot(self) -> dict[str, int]:
        with self._lock:
            return {k: v for k, v in sorted(self.rejected.items()) if v}

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected_snapshot().values())

    def as_dict(self) -> dict:
        return {"sent": self.sent, "received": self.received, "rejected": self.rejected_snapshot()}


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
    owner's loop. Bounded per sender (``peer_maxlen``: beyond it that sender's oldest is dropped, ``flood``) and
    in all (``maxlen``: the oldest of the fullest sender's is dropped, ``queue_full``), so a flood costs the loop
    a bounded amount of work and never pushes the other peers' messages out. ``limits`` and ``max_age_s`` may be
    changed after construction (:meth:`InboxTransport.configure`).
    """

    def __init__(self, robot: str, stats: TransportStats, clock: Callable[[], float],
                 max_age_s: float = DEFAULT_MAX_AGE_S, max_future_s: float = DEFAULT_MAX_FUTURE_S,
                 max_bytes: int = DEFAULT_MAX_BYTES, maxlen: int = DEFAULT_QUEUE_LEN,
                 peer_maxlen: int = DEFAULT_PEER_QUEUE_LEN, limits: Limits = DEFAULT_LIMITS) -> None:
        self.robot = robot
        self.stats = stats
        self.clock = clock
        self.max_age_s = float(max_age_s)
        self.max_future_s = float(max_future_s)
        self.max_bytes = int(max_bytes)
        self.limits = limits
        self._queues: dict[str | None, deque[tuple[int, bytes]]] = {}
        self._size = 0
        self._seq = 0
        self._maxlen = max(1, int(maxlen))
        self._peer_maxlen = max(1, int(peer_maxlen))
        self._last_t: dict[str, float] = {}  # sender -> stamp of the last message accepted from it
        self._lock = threading.Lock()
        self._arrived = threading.Condition(self._lock)

    def wait(self, timeout: float) -> bool:
        """Block (releasing the GIL) until a payload is queued or ``timeout`` s pass; True when one is."""
        with self._arrived:
            return self._arrived.wait_for(lambda: self._size > 0, timeout)

    def push(self, data: bytes, source: str | None = None) -> None:
        """Queue ``data``; ``source`` is the robot the channel says sent it (zenoh: from the key), checked
        against the id inside the message when drained."""
        with self._lock:
            queue = self._queues.setdefault(source, deque())
            if len(queue) >= self._peer_maxlen:
                queue.popleft()
                self._size -= 1
                self.stats.count("flood")
            elif self._size >= self._maxlen:
                max(self._queues.values(), key=len).popleft()
                self._size -= 1
                self.stats.count("queue_full")
            queue.append((self._seq, bytes(data)))
            self._seq += 1
            self._size += 1
            self._arrived.notify_all()

    def drain(self) -> list[EstimateMessage]:
        with self._lock:
            payloads = sorted(((seq, data, source) for source, queue in self._queues.items()
                               for seq, data in queue), key=lambda p: p[0])
            self._queues.clear()
            self._size = 0
        now = self.clock()
        out: list[EstimateMessage] = []
        rejected: Counter = Counter()
        for _, data, source in payloads:
            reason = self._check(data, source, now, out)
            if reason is not None:
                rejected[reason] += 1
        for reason, n in rejected.items():
            self.stats.count(reason, n)
        self.stats.received += len(out)
        return out

    def _check(self, data: bytes, source: str | None, now: float, out: list[EstimateMessage]) -> str | None:
        """Append ``data``'s message to ``out`` if it passes; the rejection reason otherwise."""
        if source is not None and source == self.robot:
            return "forged_own"  # our own key: our own puts never come back (see the zenoh transport)
        try:
            msg = decode(data, now, self.max_age_s, self.max_future_s, self.max_bytes, self.limits)
        except MessageError as exc:
            return exc.reason
        except Exception:  # the receive path must never crash the loop
            return "internal"
        if msg.robot == self.robot:
            return "forged_own"  # our id from someone else
        if source is not None and msg.robot != source:
            return "robot_mismatch"  # a body that disagrees with its key: spoofed or misrouted
        last = self._last_t.get(msg.robot)
        if last is not None and msg.t < last:
            return "replay"  # older than what this sender already told us (an equal stamp is a harmless resend)
        self._last_t[msg.robot] = msg.t
        if len(self._last_t) > MAX_TRACKED_PEERS:  # many made-up ids: forget the longest silent
            del self._last_t[min(self._last_t, key=self._last_t.__getitem__)]
        out.append(msg)
        return None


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

    def configure(self, *, limits: Limits | None = None, max_age_s: float | None = None) -> None:
        """Set what the receive path accepts after construction; not part of the protocol. Why: the mission's
        fleet config must reach transports built by code that does not pass it (the CLI's zenoh factory)."""
        if limits is not None:
            self._inbox.limits = limits
        if max_age_s is not None:
            if not max_age_s > 0:
                raise TransportError(f"max_age_s must be > 0, got {max_age_s}")
            self._inbox.max_age_s = float(max_age_s)

    def close(self) -> None:
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
