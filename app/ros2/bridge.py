"""A rig on a ROS 2 graph: the drive (``/cmd_vel``), the localiser's odometry (``/odom``, ``/imu``), and what
the mission says back (the target's pose for Nav2's Following Server, a status line), over one node.

:class:`Ros2Link` holds the node (``app.ros2.node``, a zenoh client of the robot's router) and is shared by
the parts a rig uses: :class:`Ros2CommandSink` (after the safety layer), :class:`Ros2Odometry` (the frame
source's odometry, instead of integrating the commands), :class:`Ros2Announcer` (a mission observer) and the
``ros2_image`` camera kind. Every sample that cannot be used is dropped and counted by the node; the counts
go in the run's report under ``ros2``.
"""

from __future__ import annotations

import contextlib
import json
import math
import threading
import time
from collections.abc import Mapping
from typing import Any

from app.rig_ros2 import Ros2Spec
from app.robot_io import Command
from app.ros2.node import Ros2Error, Ros2Node, Ros2Subscription
from app.ros2.types import IMU, ODOMETRY, POSE_STAMPED, STRING, TWIST, make_pose_stamped, make_string, make_twist
from perception.frames import FrameBundle, ImuSample, Odometry

__all__ = ["Ros2Announcer", "Ros2CommandSink", "Ros2Error", "Ros2Link", "Ros2Odometry"]


class Ros2Link:
    """One node for the whole rig (one zenoh client session; the fleet's peer session is a different one)."""

    def __init__(self, spec: Ros2Spec, clock_ns: Any = time.time_ns) -> None:
        self.spec = spec
        self.node = Ros2Node(spec.endpoint, spec.node_name, domain_id=spec.domain_id, distro=spec.distro,
                             layout=spec.layout, namespace=spec.namespace, clock_ns=clock_ns)
        self.t0_wall = time.time()  # the mission's t = 0 on the wall clock (frame stamps are given against it)

    def close(self) -> None:
        self.node.close()

    def report(self) -> dict[str, Any]:
        """Published, received and dropped counts per topic, and where the node was."""
        out = dict(self.node.report())
        out.update(endpoint=self.spec.endpoint, layout=self.spec.layout, distro=self.spec.distro,
                   domain_id=self.spec.domain_id)
        return out


class Ros2CommandSink:
    """The ``ros2`` drive: each command as a ``geometry_msgs/msg/Twist`` on ``cmd_vel_topic``. ``stop`` sends
    zero (the safety layer's stops, every exit's). ``last_seq`` is the attachment's sequence number of the
    last command sent (rmw_zenoh), which the status line repeats so a command can be matched to its frame."""

    def __init__(self, link: Ros2Link) -> None:
        self.link = link
        self.pub = link.node.publisher(link.spec.cmd_vel_topic, TWIST)
        self.last_seq: int | None = None
        self.sent = 0

    def send(self, robot: str, command: Command) -> None:
        vx, vy, wz = (float(v) for v in command)
        att = self.pub.publish(make_twist(vx, wz, vy, distro=self.link.spec.distro))
        self.last_seq = att.seq if att is not None else self.sent + 1
        self.sent += 1

    def stop(self, robot: str) -> None:
        with contextlib.suppress(Ros2Error):  # the node is closed already: nothing more can be sent
            self.send(robot, (0.0, 0.0, 0.0))

    def close(self) -> None:
        pass  # the link closes the node, after the last stop


class Ros2Odometry:
    """The robot's own odometry as the frame source's: ``advance(t)`` gives the newest ``/odom`` sample not
    given before, or None (the localiser holds the last velocity, then calls the pose stale after
    ``odometry_timeout_s`` and the tree's watchdog stops the robot: a silent driver stops the robot)."""

    def __init__(self, link: Ros2Link) -> None:
        spec = link.spec
        self.link = link
        self.odom: Ros2Subscription = link.node.subscribe(spec.odom_topic, ODOMETRY)
        self.imu_sub: Ros2Subscription | None = link.node.subscribe(spec.imu_topic, IMU) if spec.imu_topic else None
        self._seen = 0
        self._imu_seen = 0
        self.frame_id = "odom"
        self._lock = threading.Lock()

    def wait_start(self, timeout_s: float) -> tuple[float, float, float] | None:
        """The first odometry's pose (the mission's start pose in the odometry frame), or None in time."""
        if not self.odom.wait_for(1, timeout_s):
            return None
        got = self.odom.latest()
        assert got is not None
        self.frame_id = got.value.frame_id or "odom"
        return float(got.value.x), float(got.value.y), float(got.value.yaw)

    def advance(self, t: float) -> Odometry | None:
        with self._lock:
            got, n = self.odom.latest(), self.odom.received
            if got is None or n == self._seen:
                return None
            self._seen = n
        o = got.value
        return Odometry(float(o.x), float(o.y), float(o.yaw), float(o.vx), float(o.vy), float(o.wz))

    def imu(self) -> ImuSample | None:
        """The newest IMU sample not given before (gravity is not removed: the localiser uses the yaw rate)."""
        if self.imu_sub is None:
            return None
        with self._lock:
            got, n = self.imu_sub.latest(), self.imu_sub.received
            if got is None or n == self._imu_seen:
                return None
            self._imu_seen = n
        v = got.value
        return ImuSample(float(v.angular_velocity[2]), float(v.linear_acceleration[0]),
                         float(v.linear_acceleration[1]))


class Ros2Announcer:
    """A mission observer: after each tick, the target's estimate as a ``PoseStamped`` in the odometry frame
    (facing away from the robot, as a follower approaches it; Nav2's Following Server's ``pose_topic``) and a
    status ``String``: a JSON object with the mode, the lock state, the tick, the frame's time and the
    command's sequence number."""

    def __init__(self, link: Ros2Link, robot: str, frame_id: Any = "odom",
                 sink: Ros2CommandSink | None = None) -> None:
        spec = link.spec
        self.link, self.robot, self.sink = link, robot, sink
        self._frame_id = frame_id  # a str, or a callable giving the odometry's frame once it is known
        self.pose_pub = link.node.publisher(spec.target_pose_topic, POSE_STAMPED)
        self.status_pub = link.node.publisher(spec.status_topic, STRING)
        self.poses = 0

    @property
    def frame_id(self) -> str:
        return self._frame_id() if callable(self._frame_id) else self._frame_id

    def start(self, world: Any, runs: Mapping[str, Any], cameras: Mapping[str, Any]) -> None:
        pass

    def tick(self, lines: Mapping[str, dict[str, Any]], bundles: Mapping[str, FrameBundle], runs: Any) -> None:
        line = lines.get(self.robot)
        if line is None:
            return
        distro = self.link.spec.distro
        stamp = self.link.t0_wall + float(line["t"])
        est = line.get("target_est")
        if est is not None and all(math.isfinite(v) for v in est[:2]):
            rx, ry = line.get("robot_pose", [est[0], est[1], 0.0])[:2]
            heading = math.atan2(est[1] - ry, est[0] - rx)
            self.pose_pub.publish(make_pose_stamped(float(est[0]), float(est[1]), heading, self.frame_id, stamp,
                                                    distro=distro))
            self.poses += 1
        status = {"robot": self.robot, "tick": line["tick"], "t": line["t"], "stamp": stamp, "mode": line["mode"],
                  "target": line.get("target_status"), "locked": line.get("target_status") == "tracking",
                  "cmd": line["cmd"], "cmd_seq": self.sink.last_seq if self.sink is not None else None}
        self.status_pub.publish(make_string(json.dumps(status), distro=distro))

    def close(self, report: dict[str, Any]) -> None:
        report["ros2"] = self.link.report()
