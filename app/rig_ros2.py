"""A rig's ``[ros2]`` table: where the robot's ROS 2 graph is and what its topics are called.

::

    [ros2]
    endpoint = "tcp/127.0.0.1:7447"   # the zenoh router: rmw_zenohd, or zenoh-bridge-ros2dds (client mode)
    domain_id = 0                     # ROS_DOMAIN_ID (rmw_zenoh keys start with it)
    distro = "jazzy"                  # jazzy (RIHS01 type hashes) | humble (TypeHashNotSupported)
    layout = "rmw_zenoh"              # rmw_zenoh | bridge (zenoh-bridge-ros2dds's keys: no type, no attachment)
    namespace = ""                    # bridge: its --namespace; rmw_zenoh: the node's namespace
    node_name = "target_tracker"
    cmd_vel_topic = "/cmd_vel"        # geometry_msgs/msg/Twist out (with [drive] sink = "ros2")
    odom_topic = "/odom"              # nav_msgs/msg/Odometry in: the localiser's odometry ("" = none)
    imu_topic = ""                    # sensor_msgs/msg/Imu in, optional
    target_pose_topic = "/target_tracker/target_pose"  # geometry_msgs/msg/PoseStamped out, odometry frame
    status_topic = "/target_tracker/status"            # std_msgs/msg/String out: mode and lock, as JSON
    odom_wait_s = 5.0                 # at start, wait this long for the first odometry (its pose is the start)

Every problem is named by its key, as the rest of the rig's.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, fields
from typing import Any

DISTROS = ("humble", "jazzy")
LAYOUTS = ("rmw_zenoh", "bridge")
# a ROS 2 topic: slash-separated tokens of letters, digits and underscores, not starting with a digit
TOPIC = re.compile(r"^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*$")
NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
ENDPOINT = re.compile(r"^(tcp|udp|tls|quic|ws|unixsock-stream)/.+")


@dataclass(frozen=True)
class Ros2Spec:
    endpoint: str = "tcp/127.0.0.1:7447"
    domain_id: int = 0
    distro: str = "jazzy"
    layout: str = "rmw_zenoh"
    namespace: str = ""
    node_name: str = "target_tracker"
    cmd_vel_topic: str = "/cmd_vel"
    odom_topic: str = "/odom"
    imu_topic: str = ""
    target_pose_topic: str = "/target_tracker/target_pose"
    status_topic: str = "/target_tracker/status"
    odom_wait_s: float = 5.0


KEYS = tuple(f.name for f in fields(Ros2Spec))
TOPIC_KEYS = ("cmd_vel_topic", "odom_topic", "imu_topic", "target_pose_topic", "status_topic")


def ros2_spec(raw: Any, problems: list[str]) -> Ros2Spec | None:
    """The ``[ros2]`` table checked key by key (defaults where a key is absent); None if any is wrong."""
    import difflib

    if raw is None:
        raw = {}
    if not isinstance(raw, dict):
        problems.append(f"ros2: expected a table, got {type(raw).__name__}")
        return None
    own: list[str] = []
    for key in raw:
        if key not in KEYS:
            close = difflib.get_close_matches(key, KEYS, n=1, cutoff=0.5)
            hint = f" (did you mean '{close[0]}'?)" if close else f" (known: {', '.join(KEYS)})"
            own.append(f"ros2.{key}: unknown key{hint}")
    d = Ros2Spec()
    out: dict[str, Any] = {}
    for key in KEYS:
        if key not in raw:
            continue
        v, default = raw[key], getattr(d, key)
        if isinstance(default, str) and not isinstance(v, str):
            own.append(f"ros2.{key}: expected a string, got {type(v).__name__} ({v!r})")
            continue
        out[key] = v
    spec_kw = {**{k: getattr(d, k) for k in KEYS}, **out}
    dom = spec_kw["domain_id"]
    if isinstance(dom, bool) or not isinstance(dom, int) or not 0 <= dom <= 232:
        own.append(f"ros2.domain_id: expected an integer 0 to 232 (ROS_DOMAIN_ID), got {dom!r}")
    wait = spec_kw["odom_wait_s"]
    if isinstance(wait, bool) or not isinstance(wait, int | float) or not math.isfinite(wait) or wait < 0:
        own.append(f"ros2.odom_wait_s: expected a finite number of seconds >= 0, got {wait!r}")
    if isinstance(spec_kw["distro"], str) and spec_kw["distro"] not in DISTROS:
        own.append(f"ros2.distro: expected one of {', '.join(DISTROS)}, got {spec_kw['distro']!r}")
    if isinstance(spec_kw["layout"], str) and spec_kw["layout"] not in LAYOUTS:
        own.append(f"ros2.layout: expected one of {', '.join(LAYOUTS)}, got {spec_kw['layout']!r}")
    if isinstance(spec_kw["endpoint"], str) and not ENDPOINT.match(spec_kw["endpoint"]):
        own.append(f"ros2.endpoint: expected a zenoh endpoint like 'tcp/127.0.0.1:7447', got {spec_kw['endpoint']!r}")
    if isinstance(spec_kw["node_name"], str) and not NAME.match(spec_kw["node_name"]):
        own.append(f"ros2.node_name: not a ROS 2 node name (letters, digits, _): {spec_kw['node_name']!r}")
    ns = spec_kw["namespace"]
    if isinstance(ns, str) and ns and not TOPIC.match(ns.strip("/") or "x"):
        own.append(f"ros2.namespace: not a ROS 2 namespace: {ns!r}")
    for key in TOPIC_KEYS:
        t = spec_kw[key]
        if isinstance(t, str) and t and not TOPIC.match(t):
            own.append(f"ros2.{key}: not a ROS 2 topic name: {t!r}")
    for key in ("cmd_vel_topic", "target_pose_topic", "status_topic"):
        if isinstance(spec_kw[key], str) and not spec_kw[key]:
            own.append(f"ros2.{key}: must name a topic")
    problems.extend(own)
    if own:
        return None
    spec_kw["odom_wait_s"] = float(wait)
    return Ros2Spec(**spec_kw)
