"""Zenoh key expressions, attachments and liveliness tokens of ROS 2 over zenoh (standard library only).

Two layouts, because robots reach zenoh in two ways:

* ``"rmw_zenoh"`` (ROS 2's zenoh middleware): data on ``<domain_id>/<topic without leading and trailing
  slash>/<DDS type name>/<type hash>``, e.g. ``0/chatter/std_msgs::msg::dds_::String_/RIHS01_df66...``.
  Every sample carries the 33-byte :class:`Attachment`; rmw_zenoh subscribers drop samples without one.
  Liveliness tokens (:func:`node_token`, :func:`entity_token`) make the node and its topics visible to
  ``ros2 node list`` and ``ros2 topic list``; they follow rmw_zenoh's docs/design.md and
  ``liveliness_utils.cpp``: ``@ros2_lv/<domain>/<zid>/<node id>/<entity id>/<NN|MP|MS>/<enclave>/<namespace>/
  <node name>[/<topic>/<type>/<hash>/<qos>]``, with every ``/`` inside a field written ``%`` and an empty
  namespace or enclave written ``%``.
* ``"bridge"`` (zenoh-bridge-ros2dds in front of a DDS robot): data on the topic without its leading slash,
  after the bridge's optional namespace (``-n /bot1`` puts the robot's ``/cmd_vel`` on ``bot1/cmd_vel``);
  CDR payload, no attachment, no ROS-side tokens (the bridge declares the DDS entities itself).

Topic names follow ROS 2's rules (letters, digits, ``_`` and ``/``; no token starting with a digit, no ``//``
or ``__``); a relative name (no leading ``/``) is resolved under ``namespace``; a trailing ``/`` is dropped, as
rmw_zenoh does. A bad name raises :class:`TopicNameError` naming the rule it breaks.
"""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass

LAYOUTS = ("rmw_zenoh", "bridge")
ADMIN_SPACE = "@ros2_lv"
NODE, PUBLISHER, SUBSCRIPTION = "NN", "MP", "MS"
ATTACHMENT_FORMAT = "<qqB16s"
ATTACHMENT_SIZE = struct.calcsize(ATTACHMENT_FORMAT)  # 33
GID_SIZE = 16
RMW_ZENOH_DEFAULT_DEPTH = 42  # rmw_zenoh's default history depth: the qos field is left empty for it

_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


class TopicNameError(ValueError):
    """A topic, namespace or node name that ROS 2 would refuse."""


def check_layout(layout: str) -> str:
    if layout not in LAYOUTS:
        raise ValueError(f"unknown key layout {layout!r}; expected one of {list(LAYOUTS)}")
    return layout


def _check_tokens(name: str, tokens: list[str], what: str) -> None:
    for token in tokens:
        if not token:
            raise TopicNameError(f"{what} {name!r} has an empty segment ('//')")
        if "__" in token:
            raise TopicNameError(f"{what} {name!r}: ROS 2 names may not contain '__'")
        if not _TOKEN.fullmatch(token):
            raise TopicNameError(f"{what} {name!r}: segment {token!r} must be letters, digits and '_', "
                                 "not starting with a digit")


def normalise_namespace(namespace: str) -> str:
    """``""``, ``"/"``, ``"bot1"``, ``"/bot1/"`` -> ``""`` or ``"/bot1"`` (absolute, no trailing slash)."""
    if not isinstance(namespace, str):
        raise TopicNameError(f"namespace {namespace!r} must be a string")
    stripped = namespace.strip("/")
    if not stripped:
        return ""
    _check_tokens(namespace, stripped.split("/"), "namespace")
    return "/" + stripped


def resolve_topic(topic: str, namespace: str = "") -> str:
    """The fully qualified name of ``topic`` (``/ns/cmd_vel``): relative names go under ``namespace``."""
    if not isinstance(topic, str) or not topic.strip("/"):
        raise TopicNameError(f"topic name {topic!r} is empty")
    if topic.startswith("~") or "{" in topic:
        raise TopicNameError(f"topic {topic!r}: '~' and substitutions are not supported; give the full name")
    body = topic[:-1] if topic.endswith("/") else topic
    fq = body if body.startswith("/") else f"{normalise_namespace(namespace)}/{body}"
    _check_tokens(topic, fq[1:].split("/"), "topic")
    return fq


def check_domain_id(domain_id: int) -> int:
    if not isinstance(domain_id, int) or isinstance(domain_id, bool) or not 0 <= domain_id <= 232:
        raise ValueError(f"domain_id {domain_id!r} must be an integer in 0..232 (ROS_DOMAIN_ID)")
    return domain_id


def rmw_zenoh_key(domain_id: int, topic: str, dds_type: str, type_hash: str, namespace: str = "") -> str:
    """rmw_zenoh's data key, e.g. ``0/robot1/chatter/std_msgs::msg::dds_::String_/RIHS01_...``."""
    check_domain_id(domain_id)
    for part, what in ((dds_type, "DDS type name"), (type_hash, "type hash")):
        if not part or any(c in part for c in "/*$?# "):
            raise ValueError(f"{what} {part!r} cannot be a key-expression chunk")
    return f"{domain_id}/{resolve_topic(topic, namespace)[1:]}/{dds_type}/{type_hash}"


def bridge_key(topic: str, namespace: str = "") -> str:
    """zenoh-bridge-ros2dds's key: ``[<namespace>/]<topic without leading slash>``."""
    return (normalise_namespace(namespace) + resolve_topic(topic))[1:]


def mangle(name: str) -> str:
    """A name as one liveliness-token chunk: every ``/`` becomes ``%``; empty becomes ``%``."""
    return name.replace("/", "%") if name else "%"


@dataclass(frozen=True)
class Qos:
    """The QoS that matters here: reliable or best effort, and the history depth (keep last)."""

    reliable: bool = True
    depth: int = 10

    def __post_init__(self) -> None:
        if not isinstance(self.depth, int) or self.depth < 1:
            raise ValueError(f"QoS depth {self.depth!r} must be a positive integer")

    def keyexpr(self) -> str:
        """rmw_zenoh's compact QoS chunk (``qos_to_keyexpr``): fields equal to its defaults (reliable,
        volatile, keep last 42, infinite deadline, lifespan and lease, automatic liveliness) are left empty."""
        reliability = "" if self.reliable else "2"  # RMW_QOS_POLICY_RELIABILITY_BEST_EFFORT
        depth = "" if self.depth == RMW_ZENOH_DEFAULT_DEPTH else str(self.depth)
        return f"{reliability}::,{depth}:,:,:,,"


DEFAULT_QOS = Qos()  # rclcpp's default: reliable, keep last 10
SENSOR_QOS = Qos(reliable=False, depth=5)  # rclcpp's SensorDataQoS, for camera topics


def _check_node_name(name: str) -> str:
    if not isinstance(name, str) or not _NODE_NAME.fullmatch(name) or "__" in name:
        raise TopicNameError(f"node name {name!r} must be letters, digits and '_', not starting with a digit")
    return name


def node_token(domain_id: int, zid: str, node_id: int, node_name: str, namespace: str = "",
               enclave: str = "") -> str:
    """The ``NN`` liveliness token of a node (its entity id is its node id, as in rmw_zenoh)."""
    ns = normalise_namespace(namespace)
    check_domain_id(domain_id)
    return (f"{ADMIN_SPACE}/{domain_id}/{zid}/{node_id}/{node_id}/{NODE}/{mangle(enclave)}/{mangle(ns)}/"
            f"{_check_node_name(node_name)}")


def entity_token(kind: str, domain_id: int, zid: str, node_id: int, entity_id: int, node_name: str,
                 topic: str, dds_type: str, type_hash: str, qos: Qos = DEFAULT_QOS, namespace: str = "",
                 enclave: str = "") -> str:
    """The ``MP`` (publisher) or ``MS`` (subscription) liveliness token of a topic endpoint."""
    if kind not in (PUBLISHER, SUBSCRIPTION):
        raise ValueError(f"entity kind {kind!r} must be {PUBLISHER!r} or {SUBSCRIPTION!r}")
    ns = normalise_namespace(namespace)
    fq = resolve_topic(topic, ns)
    return (f"{ADMIN_SPACE}/{domain_id}/{zid}/{node_id}/{entity_id}/{kind}/{mangle(enclave)}/{mangle(ns)}/"
            f"{_check_node_name(node_name)}/{mangle(fq)}/{mangle(dds_type)}/{mangle(type_hash)}/{qos.keyexpr()}")


@dataclass(frozen=True)
class Attachment:
    """rmw_zenoh's per-sample attachment: sequence number, source time (ns since the epoch), publisher GID."""

    seq: int
    timestamp_ns: int
    gid: bytes

    def pack(self) -> bytes:
        """The 33 bytes: ``struct.pack('<qqB16s', seq, timestamp_ns, 16, gid)``."""
        if len(self.gid) != GID_SIZE:
            raise ValueError(f"a GID is {GID_SIZE} bytes, got {len(self.gid)}")
        return struct.pack(ATTACHMENT_FORMAT, self.seq, self.timestamp_ns, GID_SIZE, bytes(self.gid))

    @classmethod
    def parse(cls, data: bytes | memoryview) -> Attachment:
        """The attachment in ``data``; ValueError unless it is exactly 33 bytes with a GID length of 16."""
        if len(data) != ATTACHMENT_SIZE:
            raise ValueError(f"attachment is {len(data)} bytes, expected {ATTACHMENT_SIZE}")
        seq, ts, gid_len, gid = struct.unpack(ATTACHMENT_FORMAT, bytes(data))
        if gid_len != GID_SIZE:
            raise ValueError(f"attachment GID length byte is {gid_len}, expected {GID_SIZE}")
        return cls(seq=seq, timestamp_ns=ts, gid=gid)
