"""ROS 2 over zenoh without a ROS installation (issue 19), wire-compatible with rmw_zenoh and
zenoh-bridge-ros2dds. Needs the ``ros2`` extra (``pip install 'target-tracker[ros2]'``: rosbags, eclipse-zenoh).

* :mod:`app.ros2.keys`: key layouts (``rmw_zenoh``, ``bridge``), topic-name rules, the 33-byte attachment,
  rmw_zenoh's liveliness tokens. Standard library only.
* :mod:`app.ros2.types`: CDR and type hashes per distro through rosbags; builders for the messages sent and
  converters of those received to plain values (odometry, IMU, images, camera info); one ``DecodeError``.
* :mod:`app.ros2.node`: :class:`~app.ros2.node.Ros2Node`, a client-mode zenoh session with publishers,
  subscriptions that drop and count bad samples, and liveliness tokens.

Nothing is imported here, so ``import app.ros2.keys`` works without the extra.
"""
