"""Stand-ins for a ROS 2 robot's side, as separate processes for tests/test_ros2_rig.py: a zenoh router (what
``rmw_zenohd`` or ``zenoh-bridge-ros2dds`` is to target-tracker) and a robot driver (a base that listens on
``/cmd_vel`` and publishes ``/odom``).

The driver is written against zenoh and rosbags directly, not against ``app.ros2``, so that it checks
target-tracker's wire format independently: it builds the rmw_zenoh key expressions from the design
document's rule, decodes every command with rosbags and checks its attachment.

    python -m tests.ros2_robot router --listen tcp/127.0.0.1:PORT
    python -m tests.ros2_robot driver --connect tcp/127.0.0.1:PORT --layout rmw_zenoh --out log.json
        [--silent-after S] [--duration S]

The driver integrates the commands it receives (a unicycle with the commanded vx, vy, wz, times ``--slip``:
a base that does less than asked, so that its odometry and the commands disagree), publishes the pose and
the twist it carried out at 50 Hz, and on SIGTERM or the end of its duration writes every command it received (wall
time, the attachment's fields, the values) and every pose it published to ``--out``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import signal
import struct
import sys
import threading
import time
from typing import Any

import numpy as np
import zenoh
from rosbags.typesys import Stores, get_typestore

DISTRO = {"humble": Stores.ROS2_HUMBLE, "jazzy": Stores.ROS2_JAZZY}


def session(mode: str, endpoint: str) -> zenoh.Session:
    conf = zenoh.Config()
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("listen/endpoints" if mode == "router" else "connect/endpoints", json.dumps([endpoint]))
    conf.insert_json5("scouting/multicast/enabled", "false")
    return zenoh.open(conf)


def key(layout: str, distro: str, domain: int, topic: str, msg_type: str) -> str:
    """rmw_zenoh: ``<domain>/<topic>/<pkg>::msg::dds_::<Type>_/<hash>``; the bridge: the topic alone."""
    name = topic.strip("/")
    if layout == "bridge":
        return name
    pkg, _, typ = msg_type.split("/")
    ts = get_typestore(DISTRO[distro])
    h = ts.hash_rihs01(msg_type) if distro != "humble" else "TypeHashNotSupported"
    return f"{domain}/{name}/{pkg}::msg::dds_::{typ}_/{h}"


def router(args: argparse.Namespace) -> int:
    s = session("router", args.listen)
    print("router up", flush=True)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    with contextlib.suppress(KeyboardInterrupt):
        stop.wait()
    s.close()
    return 0


def driver(args: argparse.Namespace) -> int:
    ts = get_typestore(DISTRO[args.distro])
    T = ts.types
    s = session("client", args.connect)
    lock = threading.Lock()
    cmd = [0.0, 0.0, 0.0]
    received: list[dict[str, Any]] = []
    poses: list[list[float]] = []
    gid = bytes(range(16, 32))

    def on_cmd(sample: zenoh.Sample) -> None:
        entry: dict[str, Any] = {"t": time.time(), "key": str(sample.key_expr)}
        att = sample.attachment.to_bytes() if sample.attachment is not None else None
        if args.layout == "rmw_zenoh":
            entry["attachment_ok"] = att is not None and len(att) == 33 and att[16] == 16
            if entry["attachment_ok"]:
                seq, stamp_ns, _, _ = struct.unpack("<qqB16s", att)
                entry.update(seq=seq, stamp_ns=stamp_ns)
        else:
            entry["attachment_ok"] = att is None
        try:
            msg = ts.deserialize_cdr(sample.payload.to_bytes(), "geometry_msgs/msg/Twist")
        except Exception as exc:  # noqa: BLE001 - a bad sample is what this test looks for
            entry["error"] = f"{type(exc).__name__}: {exc}"
        else:
            entry["cmd"] = [msg.linear.x, msg.linear.y, msg.angular.z]
            with lock:
                cmd[:] = entry["cmd"]
        with lock:
            received.append(entry)

    sub = s.declare_subscriber(key(args.layout, args.distro, args.domain, "/cmd_vel", "geometry_msgs/msg/Twist"),
                               on_cmd)
    pub = s.declare_publisher(key(args.layout, args.distro, args.domain, "/odom", "nav_msgs/msg/Odometry"))
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    x = y = yaw = 0.0
    t0 = last = time.monotonic()
    seq = 0
    print("driver up", flush=True)
    while not stop.is_set() and time.monotonic() - t0 < args.duration:
        time.sleep(0.02)
        now = time.monotonic()
        dt, last = now - last, now
        with lock:
            vx, vy, wz = (args.slip * v for v in cmd)  # wheels that slip: the robot does less than asked
        mid = yaw + 0.5 * wz * dt
        x += (vx * math.cos(mid) - vy * math.sin(mid)) * dt
        y += (vx * math.sin(mid) + vy * math.cos(mid)) * dt
        yaw = math.atan2(math.sin(yaw + wz * dt), math.cos(yaw + wz * dt))
        if args.silent_after is not None and now - t0 > args.silent_after:
            continue
        wall_ns = time.time_ns()
        stamp = T["builtin_interfaces/msg/Time"](sec=wall_ns // 10**9, nanosec=wall_ns % 10**9)
        header = T["std_msgs/msg/Header"](stamp=stamp, frame_id="odom")
        q = T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0), orientation=q)
        cov = np.zeros(36)
        twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=vx, y=vy, z=0.0),
                                             angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=wz))
        odom = T["nav_msgs/msg/Odometry"](
            header=header, child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=cov),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=cov))
        payload = bytes(ts.serialize_cdr(odom, "nav_msgs/msg/Odometry"))
        seq += 1
        if args.layout == "rmw_zenoh":
            pub.put(payload, attachment=struct.pack("<qqB16s", seq, wall_ns, 16, gid))
        else:
            pub.put(payload)
        poses.append([time.time(), x, y, yaw])
    sub.undeclare()
    pub.undeclare()
    s.close()
    with lock, open(args.out, "w") as f:
        json.dump({"received": received, "poses": poses}, f)
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="role", required=True)
    r = sub.add_parser("router")
    r.add_argument("--listen", required=True)
    d = sub.add_parser("driver")
    d.add_argument("--connect", required=True)
    d.add_argument("--layout", choices=("rmw_zenoh", "bridge"), default="rmw_zenoh")
    d.add_argument("--distro", choices=tuple(DISTRO), default="jazzy")
    d.add_argument("--domain", type=int, default=0)
    d.add_argument("--out", required=True)
    d.add_argument("--silent-after", type=float)
    d.add_argument("--duration", type=float, default=30.0)
    d.add_argument("--slip", type=float, default=1.0, help="the share of each command the base carries out")
    args = p.parse_args(argv)
    return router(args) if args.role == "router" else driver(args)


if __name__ == "__main__":
    sys.exit(main())
