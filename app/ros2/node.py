"""A ROS 2 participant over zenoh, without ROS: :class:`Ros2Node` (the ``ros2`` extra: rosbags, eclipse-zenoh).

Usage::

    node = Ros2Node("tcp/127.0.0.1:7447", distro="jazzy", layout="rmw_zenoh")
    cmd = node.publisher("/cmd_vel", TWIST)
    odom = node.subscribe("/odom", ODOMETRY)        # latest value in odom.latest(), or pass a callback
    cmd.publish(make_twist(0.2, 0.1))
    last = odom.latest()                            # Received(value=Odom(...), attachment=..., ...) or None
    node.report()                                   # published / received / dropped counts per topic
    node.close()

* Session: zenoh **client** mode to one router endpoint (rmw_zenoh's ``rmw_zenohd`` listens on
  ``tcp/[::]:7447`` and does not relay between peers; a zenoh-bridge-ros2dds or ``zenohd`` works the same),
  multicast scouting off. It is a session of its own: the fleet's peer-mode session never mixes with it.
  No router at the endpoint: :class:`Ros2Error` at once.
* Publishers (layouts in :mod:`app.ros2.keys`): under ``rmw_zenoh`` each sample carries the attachment with a
  sequence number from 1, the source time and a per-publisher 16-byte GID (random per node, or derived from
  ``gid_seed`` for reproducible runs); under ``bridge`` the CDR alone. A message with a NaN or inf raises
  :class:`~app.ros2.types.EncodeError` to the caller: that is the caller's bug, not the network's.
* Subscriptions never raise into zenoh. A sample is dropped and counted under its topic and one reason
  (:data:`DROP_REASONS`): another type or type hash on the topic (a Humble publisher seen from Jazzy shows as
  ``type_hash_mismatch``), no or a malformed attachment under ``rmw_zenoh``, undecodable CDR, a non-finite or
  senseless field, or a callback that raised. ``node.drops()`` and ``node.report()`` give the counts.
* Threads: zenoh runs callbacks on its own threads. Each subscription keeps its latest sample in a slot
  behind a lock (read it from any thread with :meth:`Ros2Subscription.latest`); a callback, if given, runs on
  the zenoh thread and must be quick and thread-safe itself.
* Graph: under ``rmw_zenoh`` the node and each endpoint declare rmw_zenoh's liveliness tokens, so
  ``ros2 node list`` / ``ros2 topic list`` on the robot show them; :meth:`Ros2Node.close` undeclares everything.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import re
import threading
import time
from collections import Counter, defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from app.ros2.keys import (
    DEFAULT_QOS,
    PUBLISHER,
    SUBSCRIPTION,
    Attachment,
    Qos,
    bridge_key,
    check_domain_id,
    check_layout,
    entity_token,
    node_token,
    normalise_namespace,
    resolve_topic,
    rmw_zenoh_key,
)
from app.ros2.types import DecodeError, check_distro, dds_type_name, decode, encode, to_value, type_hash

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
DROP_REASONS = ("wrong_type", "type_hash_mismatch", "no_attachment", "bad_attachment", "undecodable",
                "non_finite", "invalid", "callback_error", "internal")
_ENDPOINT = re.compile(r"(tcp|udp|tls|quic|ws|unixsock-stream)/\S+")


class Ros2Error(RuntimeError):
    """The ROS 2 session cannot be used: no router, a bad endpoint, or the node is closed."""


@dataclass(frozen=True)
class Received:
    """One accepted sample: ``value`` is the plain value (or the rosbags message with ``raw=True``)."""

    value: Any
    key: str
    attachment: Attachment | None  # always set under rmw_zenoh, None under bridge
    received_ns: int


class Ros2Publisher:
    """One topic's publisher; made by :meth:`Ros2Node.publisher`."""

    def __init__(self, node: Ros2Node, topic: str, msg_type: str, key: str, gid: bytes, entity_id: int,
                 qos: Qos) -> None:
        self.node, self.topic, self.msg_type, self.key, self.gid = node, topic, msg_type, key, gid
        self.entity_id, self.qos = entity_id, qos
        self.liveliness_key: str | None = None
        self.seq = 0  # the last sequence number sent (rmw_zenoh starts at 1)
        self._lock = threading.Lock()
        reliability = zenoh.Reliability.RELIABLE if qos.reliable else zenoh.Reliability.BEST_EFFORT
        self._publisher = node._session.declare_publisher(key, reliability=reliability,
                                                          congestion_control=zenoh.CongestionControl.DROP)

    def publish(self, msg: Any) -> Attachment | None:
        """Encode and put ``msg`` (a rosbags message of this topic's type); returns the attachment sent."""
        data = encode(self.msg_type, msg, self.node.distro)
        with self._lock:
            if self.node.closed:
                raise Ros2Error(f"node {self.node.name!r} is closed: cannot publish on {self.topic}")
            attachment = None
            if self.node.layout == "rmw_zenoh":
                self.seq += 1
                attachment = Attachment(self.seq, int(self.node.clock_ns()), self.gid)
                self._publisher.put(data, attachment=attachment.pack())
            else:
                self._publisher.put(data)
        self.node._count_sent(self.topic)
        return attachment

    def _undeclare(self) -> None:
        with contextlib.suppress(Exception):
            self._publisher.undeclare()


class Ros2Subscription:
    """One topic's subscription; made by :meth:`Ros2Node.subscribe`. Its latest sample sits behind a lock."""

    def __init__(self, node: Ros2Node, topic: str, msg_type: str, key: str, entity_id: int, qos: Qos,
                 callback: Callable[[Received], None] | None, raw: bool) -> None:
        self.node, self.topic, self.msg_type, self.key = node, topic, msg_type, key
        self.entity_id, self.qos, self.raw = entity_id, qos, raw
        self.dds_type, self.type_hash = dds_type_name(msg_type), type_hash(msg_type, node.distro)
        self.liveliness_key: str | None = None
        self.received = 0
        self._callback = callback
        self._latest: Received | None = None
        self._cond = threading.Condition()
        self._subscriber = node._session.declare_subscriber(key, self._on_sample)

    def latest(self) -> Received | None:
        """The newest accepted sample, or None before the first."""
        with self._cond:
            return self._latest

    def wait_for(self, count: int = 1, timeout_s: float = 1.0) -> bool:
        """Block until ``count`` samples have been accepted in all (True) or ``timeout_s`` passes (False)."""
        with self._cond:
            return self._cond.wait_for(lambda: self.received >= count, timeout=timeout_s)

    # zenoh thread: never raise
    def _on_sample(self, sample: Any) -> None:
        try:
            if sample.kind != zenoh.SampleKind.PUT:
                return
            key = str(sample.key_expr)
            attachment = None
            if self.node.layout == "rmw_zenoh":
                _, dds_type, hash_ = key.rsplit("/", 2)
                if dds_type != self.dds_type:
                    return self.node._drop(self.topic, "wrong_type")
                if hash_ != self.type_hash:
                    return self.node._drop(self.topic, "type_hash_mismatch")
                if sample.attachment is None:
                    return self.node._drop(self.topic, "no_attachment")
                try:
                    attachment = Attachment.parse(sample.attachment.to_bytes())
                except ValueError:
                    return self.node._drop(self.topic, "bad_attachment")
            try:
                msg = decode(self.msg_type, sample.payload.to_bytes(), self.node.distro)
                value = msg if self.raw else to_value(self.msg_type, msg)
            except DecodeError as exc:
                return self.node._drop(self.topic, exc.reason)
            received = Received(value, key, attachment, time.time_ns())
            with self._cond:
                self._latest = received
                self.received += 1
                self._cond.notify_all()
            self.node._count_received(self.topic)
            if self._callback is not None:
                try:
                    self._callback(received)
                except Exception:
                    self.node._drop(self.topic, "callback_error")
        except Exception:  # a callback must never raise into zenoh
            self.node._drop(self.topic, "internal")

    def _undeclare(self) -> None:
        with contextlib.suppress(Exception):
            self._subscriber.undeclare()


class Ros2Node:
    """A ROS 2 node named ``name`` on a zenoh client session to ``endpoint``; see the module docstring.

    ``namespace`` is the node's ROS namespace under ``rmw_zenoh`` (relative topic names resolve under it) and
    the bridge's namespace under ``bridge`` (it prefixes every key). ``zenoh_config`` is merged over the
    generated zenoh configuration (e.g. TLS settings); ``clock_ns`` stamps attachments.
    """

    def __init__(self, endpoint: str = DEFAULT_ENDPOINT, name: str = "target_tracker", *, domain_id: int = 0,
                 distro: str = "jazzy", layout: str = "rmw_zenoh", namespace: str = "",
                 gid_seed: int | str | None = None, clock_ns: Callable[[], int] = time.time_ns,
                 zenoh_config: dict[str, Any] | None = None) -> None:
        if not isinstance(endpoint, str) or not _ENDPOINT.fullmatch(endpoint):
            raise Ros2Error(f"bad zenoh endpoint {endpoint!r}; expected e.g. {DEFAULT_ENDPOINT!r}")
        self.endpoint, self.name, self.domain_id = endpoint, name, domain_id
        self.distro, self.layout = check_distro(distro), check_layout(layout)
        self.namespace = normalise_namespace(namespace)
        self.clock_ns = clock_ns
        self.closed = False
        node_token(check_domain_id(domain_id), "0", 0, name, self.namespace)  # validate before opening
        self._gid_salt = os.urandom(16) if gid_seed is None else hashlib.blake2b(str(gid_seed).encode()).digest()
        self._lock = threading.Lock()
        self._next_entity_id = 1  # 0 is the node's own id
        self._sent: Counter[str] = Counter()
        self._received: Counter[str] = Counter()
        self._drops: defaultdict[str, Counter[str]] = defaultdict(Counter)
        self._publishers: list[Ros2Publisher] = []
        self._subscriptions: list[Ros2Subscription] = []
        self._tokens: list[Any] = []
        self.liveliness_keys: list[str] = []
        config: dict[str, Any] = {"mode": "client", "connect": {"endpoints": [endpoint]},
                                  "scouting": {"multicast": {"enabled": False}}}
        if zenoh_config:
            _merge(config, zenoh_config)
        try:
            self._session = zenoh.open(zenoh.Config.from_json5(json.dumps(config)))
        except Exception as exc:
            raise Ros2Error(f"no zenoh router reachable at {endpoint} (client mode): {exc}. Start one "
                            "(`ros2 run rmw_zenoh_cpp rmw_zenohd`, zenoh-bridge-ros2dds or zenohd)") from None
        self.zid = str(self._session.info.zid())
        if layout == "rmw_zenoh":
            self._declare_token(node_token(domain_id, self.zid, 0, name, self.namespace))

    # -- endpoints
    def publisher(self, topic: str, msg_type: str, qos: Qos = DEFAULT_QOS) -> Ros2Publisher:
        """A publisher of ``msg_type`` (e.g. ``geometry_msgs/msg/Twist``) on ``topic``."""
        fq, key, entity_id = self._endpoint(topic, msg_type)
        gid = hashlib.blake2b(self._gid_salt + f"{entity_id}/{fq}/{msg_type}".encode(), digest_size=16).digest()
        pub = Ros2Publisher(self, fq, msg_type, key, gid, entity_id, qos)
        self._publishers.append(pub)
        pub.liveliness_key = self._endpoint_token(PUBLISHER, entity_id, fq, msg_type, qos)
        return pub

    def subscribe(self, topic: str, msg_type: str, callback: Callable[[Received], None] | None = None,
                  qos: Qos = DEFAULT_QOS, raw: bool = False) -> Ros2Subscription:
        """A subscription to ``topic``: values go to its latest slot and to ``callback`` (zenoh thread).

        Values are plain (:data:`app.ros2.types.CONVERTERS`: ``Odom``, ``ImageFrame``...) unless ``raw``.
        Under ``rmw_zenoh`` it listens to every type on the topic, so that another type is counted, not lost.
        """
        fq, key, entity_id = self._endpoint(topic, msg_type)
        if self.layout == "rmw_zenoh":
            key = key.rsplit("/", 2)[0] + "/*/*"
        sub = Ros2Subscription(self, fq, msg_type, key, entity_id, qos, callback, raw)
        self._subscriptions.append(sub)
        sub.liveliness_key = self._endpoint_token(SUBSCRIPTION, entity_id, fq, msg_type, qos)
        return sub

    def _endpoint(self, topic: str, msg_type: str) -> tuple[str, str, int]:
        if self.closed:
            raise Ros2Error(f"node {self.name!r} is closed")
        fq = resolve_topic(topic, self.namespace if self.layout == "rmw_zenoh" else "")
        if self.layout == "rmw_zenoh":
            key = rmw_zenoh_key(self.domain_id, fq, dds_type_name(msg_type), type_hash(msg_type, self.distro))
        else:
            type_hash(msg_type, self.distro)  # validates the type
            key = bridge_key(fq, self.namespace)
        with self._lock:
            entity_id, self._next_entity_id = self._next_entity_id, self._next_entity_id + 1
        return fq, key, entity_id

    def _endpoint_token(self, kind: str, entity_id: int, fq: str, msg_type: str, qos: Qos) -> str | None:
        if self.layout != "rmw_zenoh":
            return None
        key = entity_token(kind, self.domain_id, self.zid, 0, entity_id, self.name, fq, dds_type_name(msg_type),
                           type_hash(msg_type, self.distro), qos, self.namespace)
        self._declare_token(key)
        return key

    def _declare_token(self, key: str) -> None:
        self._tokens.append(self._session.liveliness().declare_token(key))
        self.liveliness_keys.append(key)

    # -- counts (any thread)
    def _count_sent(self, topic: str) -> None:
        with self._lock:
            self._sent[topic] += 1

    def _count_received(self, topic: str) -> None:
        with self._lock:
            self._received[topic] += 1

    def _drop(self, topic: str, reason: str) -> None:
        with self._lock:
            self._drops[topic][reason] += 1

    def drops(self) -> dict[str, dict[str, int]]:
        """Dropped samples: topic -> reason (one of :data:`DROP_REASONS`) -> count."""
        with self._lock:
            return {topic: dict(reasons) for topic, reasons in self._drops.items()}

    def report(self) -> dict[str, Any]:
        """The counts for a run report (JSON-ready)."""
        with self._lock:
            return {"endpoint": self.endpoint, "layout": self.layout, "distro": self.distro,
                    "domain_id": self.domain_id, "node": self.name, "namespace": self.namespace,
                    "published": dict(self._sent), "received": dict(self._received),
                    "dropped": {topic: dict(reasons) for topic, reasons in self._drops.items()}}

    # -- lifetime
    def close(self) -> None:
        """Undeclare the tokens (so graph tools see the node leave at once), endpoints, then the session."""
        if self.closed:
            return
        with contextlib.ExitStack() as stack:  # hold every publisher's lock: no put races the close
            for pub in self._publishers:
                stack.enter_context(pub._lock)
            self.closed = True
        for token in self._tokens:
            with contextlib.suppress(Exception):
                token.undeclare()
        for entity in [*self._subscriptions, *self._publishers]:
            entity._undeclare()
        with contextlib.suppress(Exception):
            self._session.close()

    def __enter__(self) -> Ros2Node:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _merge(into: dict[str, Any], extra: dict[str, Any]) -> None:
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = v
