"""Peer-to-peer transport over eclipse-zenoh (>= 1.10), no router needed.

* Data: each robot puts its encoded :class:`EstimateMessage` on ``fleet/<robot>/estimate`` (to remote sessions
  only) and subscribes to ``fleet/*/estimate`` (from remote sessions only); the robot named by the key must match
  the one in the message, and anything arriving on its own key is a forgery, counted as ``forged_own``.
* Liveness: a liveliness token ``fleet/<robot>/alive`` and a liveliness subscriber on ``fleet/*/alive`` (with
  history, so peers already up are seen). A closed or crashed peer's token goes away at once; a frozen one
  when the link lease (``lease_s``, zenoh ``transport.link.tx.lease``, default here 1 s) expires.
* Network: peer mode, multicast scouting off, endpoints from config (``tcp/127.0.0.1:PORT``); gossip kept on
  so three or more robots find each other through whoever they connect to.
* Security (optional): ``tls/`` endpoints with a root CA, certificate and key; ``mtls=True`` (default when TLS
  is configured) makes both ends present certificates signed by that CA, so a peer from another CA gets
  nothing in or out. ``peer_names`` (the fleet's robot ids, each robot's certificate common name being its id)
  adds zenoh access control: a peer may put estimates and liveliness tokens only under its own name
  (``fleet/<its CN>/...``), so a robot with a valid certificate cannot speak for another one.

Callbacks run on zenoh's threads and only queue bytes; validation happens in :meth:`ZenohTransport.poll`.
"""

from __future__ import annotations

import contextlib
import json
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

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

KEY_PREFIX = "fleet"
DEFAULT_LEASE_S = 1.0


def estimate_key(robot: str) -> str:
    return f"{KEY_PREFIX}/{robot}/estimate"


def alive_key(robot: str) -> str:
    return f"{KEY_PREFIX}/{robot}/alive"


def _robot_from_key(key: str) -> str | None:
    parts = key.split("/")
    return parts[1] if len(parts) == 3 and parts[0] == KEY_PREFIX else None


def _check_robot_id(robot: Any, what: str = "robot id") -> str:
    if not isinstance(robot, str) or not robot or any(c in robot for c in "/*$?# "):
        raise TransportError(f"{what} {robot!r} must be non-empty with no key-expression characters")
    return robot


def access_control(peer_names: Sequence[str]) -> dict[str, Any]:
    """Zenoh ACL binding each robot id to the certificate common name of the same text.

    Deny by default; every named peer may subscribe (and query liveliness) under ``fleet/**`` and receive
    everything this robot sends there, but only its own ``fleet/<name>/**`` is accepted from it for puts,
    deletes and liveliness tokens. A peer whose certificate names no listed robot gets nothing through.
    """
    names = sorted({_check_robot_id(n, "peer name") for n in peer_names})
    if not names:
        raise TransportError("peer_names is empty: list the certificate common names of the fleet's robots")
    rules: list[dict[str, Any]] = [
        {"id": f"own-keys-{n}", "permission": "allow", "flows": ["ingress"],
         "messages": ["put", "delete", "liveliness_token"], "key_exprs": [f"{KEY_PREFIX}/{n}/**"]}
        for n in names
    ]
    rules += [
        {"id": "fleet-interest", "permission": "allow", "flows": ["ingress", "egress"],
         "messages": ["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query", "query", "reply",
                      "declare_queryable"],
         "key_exprs": [f"{KEY_PREFIX}/**"]},
        {"id": "fleet-out", "permission": "allow", "flows": ["egress"],
         "messages": ["put", "delete", "liveliness_token"], "key_exprs": [f"{KEY_PREFIX}/**"]},
    ]
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": [{"id": f"robot-{n}", "cert_common_names": [n]} for n in names],
        "policies": [{"id": f"robot-{n}", "rules": [f"own-keys-{n}", "fleet-interest", "fleet-out"],
                      "subjects": [f"robot-{n}"]} for n in names],
    }


def build_zenoh_config(listen: Sequence[str] = (), connect: Sequence[str] = (), lease_s: float = DEFAULT_LEASE_S,
                       tls_root_ca: str | Path | None = None, tls_cert: str | Path | None = None,
                       tls_key: str | Path | None = None, mtls: bool = True, verify_name: bool = True,
                       gossip: bool = True, extra: dict[str, Any] | None = None,
                       peer_names: Sequence[str] = ()) -> dict[str, Any]:
    """The zenoh configuration (as a dict) these options mean; see the module docstring."""
    for ep in [*listen, *connect]:
        if not isinstance(ep, str) or "/" not in ep:
            raise TransportError(f"bad endpoint {ep!r}; expected e.g. 'tcp/127.0.0.1:7447' or 'tls/127.0.0.1:7447'")
    if lease_s <= 0:
        raise TransportError(f"lease_s must be > 0, got {lease_s}")
    cfg: dict[str, Any] = {
        "mode": "peer",
        "listen": {"endpoints": list(listen)},
        "connect": {"endpoints": list(connect)},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": bool(gossip)}},
        "transport": {"link": {"tx": {"lease": max(1, round(lease_s * 1000))}}},
    }
    tls_given = [v is not None for v in (tls_root_ca, tls_cert, tls_key)]
    uses_tls = any(ep.startswith("tls/") for ep in [*listen, *connect])
    if any(tls_given) or uses_tls:
        if not all(tls_given) and (mtls or not tls_root_ca):
            raise TransportError("TLS needs tls_root_ca, tls_cert and tls_key (tls_root_ca alone only with mtls=False)")
        for name, path in (("tls_root_ca", tls_root_ca), ("tls_cert", tls_cert), ("tls_key", tls_key)):
            if path is not None and not Path(path).is_file():
                raise TransportError(f"{name}: no such file {str(path)!r}")
        tls: dict[str, Any] = {"root_ca_certificate": str(tls_root_ca), "enable_mtls": bool(mtls),
                               "verify_name_on_connect": bool(verify_name)}
        if tls_cert is not None:
            tls.update(listen_certificate=str(tls_cert), listen_private_key=str(tls_key),
                       connect_certificate=str(tls_cert), connect_private_key=str(tls_key))
        cfg["transport"]["link"]["tls"] = tls
    if peer_names:
        if not (mtls and tls_cert is not None):
            raise TransportError("peer_names binds robot ids to certificate names: it needs TLS with mtls=True and "
                                 "this robot's certificate")
        cfg["access_control"] = access_control(peer_names)
    if extra:
        _merge(cfg, extra)
    return cfg


def _merge(into: dict[str, Any], extra: dict[str, Any]) -> None:
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = v


class ZenohTransport(InboxTransport):
    """One robot's zenoh peer session. Options as in :func:`build_zenoh_config`, plus ``clock`` (for the
    stale/future checks), the message limits (``limits``: plausibility, :class:`app.transport.messages.Limits`),
    ``queue_len`` (all senders) and ``peer_queue_len`` (one sender; see :class:`app.transport.Inbox`) and
    ``zenoh_config`` (extra raw zenoh settings merged over the generated ones)."""

    def __init__(self, robot: str, listen: Sequence[str] = (), connect: Sequence[str] = (),
                 lease_s: float = DEFAULT_LEASE_S, tls_root_ca: str | None = None, tls_cert: str | None = None,
                 tls_key: str | None = None, mtls: bool = True, verify_name: bool = True, gossip: bool = True,
                 clock: Callable[[], float] = time.time, max_age_s: float = DEFAULT_MAX_AGE_S,
                 max_future_s: float = DEFAULT_MAX_FUTURE_S, max_bytes: int = DEFAULT_MAX_BYTES,
                 queue_len: int = DEFAULT_QUEUE_LEN, zenoh_config: dict[str, Any] | None = None,
                 peer_names: Sequence[str] = (), peer_queue_len: int = DEFAULT_PEER_QUEUE_LEN,
                 limits: Limits = DEFAULT_LIMITS) -> None:
        try:
            import zenoh
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise TransportError("the zenoh transport needs eclipse-zenoh: "
                                 "pip install 'target-tracker[fleet]'") from exc
        self.robot = _check_robot_id(robot)
        if peer_names and robot not in peer_names:
            raise TransportError(f"peer_names {list(peer_names)} does not list this robot, {robot!r}: its peers "
                                 "would refuse everything it sends")
        self.clock = clock
        self.lease_s = float(lease_s)
        self.stats = TransportStats()
        self.config = build_zenoh_config(listen, connect, lease_s, tls_root_ca, tls_cert, tls_key, mtls,
                                         verify_name, gossip, zenoh_config, peer_names)
        self._inbox = Inbox(robot, self.stats, clock, max_age_s, max_future_s, max_bytes, queue_len, peer_queue_len,
                            limits)
        self._alive: set[str] = set()
        self._alive_lock = threading.Lock()
        self._own_key = estimate_key(robot)
        self._closed = False
        self._token = self._alive_sub = self._subscriber = self._publisher = None
        try:
            self._session = zenoh.open(zenoh.Config.from_json5(json.dumps(self.config)))
        except Exception as exc:  # one line: the CLI prints it as the whole error (zenoh's may span several)
            raise TransportError(f"zenoh session for {robot!r} failed to open: {' '.join(str(exc).split())}") \
                from exc
        try:
            # Remote only, both ways: our own puts never come back, so whatever arrives on our key is forged.
            self._publisher = self._session.declare_publisher(self._own_key, express=True,
                                                              allowed_destination=zenoh.Locality.REMOTE)
            self._subscriber = self._session.declare_subscriber(f"{KEY_PREFIX}/*/estimate", self._on_sample,
                                                                allowed_origin=zenoh.Locality.REMOTE)
            liveliness = self._session.liveliness()
            self._token = liveliness.declare_token(alive_key(robot))
            self._alive_sub = liveliness.declare_subscriber(f"{KEY_PREFIX}/*/alive", self._on_alive, history=True)
        except Exception as exc:
            self.close()  # whatever was declared, and the session: no zenoh thread outlives a failed open
            raise TransportError(f"zenoh transport for {robot!r} failed: {' '.join(str(exc).split())}") from exc

    # -- zenoh callbacks (zenoh threads): never raise
    def _on_sample(self, sample: Any) -> None:
        try:
            self._inbox.push(sample.payload.to_bytes(), _robot_from_key(str(sample.key_expr)))
        except Exception:  # a callback must never raise into zenoh
            self.stats.count("internal")

    def _on_alive(self, sample: Any) -> None:
        try:
            import zenoh

            robot = _robot_from_key(str(sample.key_expr))
            if robot is None or robot == self.robot:
                return
            with self._alive_lock:
                if sample.kind == zenoh.SampleKind.DELETE:
                    self._alive.discard(robot)
                else:
                    self._alive.add(robot)
        except Exception:  # a callback must never raise into zenoh
            self.stats.count("internal")

    # -- Transport
    def publish(self, msg: EstimateMessage) -> None:
        if self._closed:
            raise TransportError(f"transport for {self.robot!r} is closed")
        if msg.robot != self.robot:
            raise TransportError(f"robot {self.robot!r} cannot publish a message signed {msg.robot!r}")
        self._publisher.put(msg.encode())
        self.stats.sent += 1

    def publish_raw(self, data: bytes, as_robot: str | None = None) -> None:
        """Put raw bytes on this robot's key, or on ``as_robot``'s (fault and forgery injection for tests; not
        part of :class:`Transport`). Remote sessions only, as :meth:`publish`."""
        import zenoh

        if as_robot is None:
            self._publisher.put(bytes(data))
        else:
            self._session.put(estimate_key(_check_robot_id(as_robot)), bytes(data),
                              allowed_destination=zenoh.Locality.REMOTE)

    def peers_alive(self, now: float | None = None) -> set[str]:
        """Peers whose liveliness token is up (``now`` is accepted for the protocol; zenoh's lease decides)."""
        with self._alive_lock:
            return set(self._alive)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        # closing must not fail half way: the token goes first so peers see us leave at once
        for entity in (self._token, self._alive_sub, self._subscriber, self._publisher):
            if entity is not None:
                with contextlib.suppress(Exception):
                    entity.undeclare()
        with contextlib.suppress(Exception):
            self._session.close()

