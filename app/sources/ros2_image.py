"""``ros2_image``: camera frames from a ROS 2 topic, ``sensor_msgs/msg/Image`` or ``CompressedImage``.

``source`` is the topic (``/camera/image_raw``; a topic ending in ``/compressed`` is taken as a
CompressedImage unless ``compressed`` says otherwise). The camera's intrinsics come from the rig
(``hfov_deg`` or ``calibration``) or, given neither, from ``sensor_msgs/msg/CameraInfo`` on
``camera_info_topic`` (by default the image topic's sibling ``camera_info``, as image_transport names it).
The rig's ``[ros2]`` node carries the subscriptions (``link``).

A frame's time is its header stamp when the stamps are on this machine's clock (within ``clock_skew_s`` of
it at the first frame), so that the status topic reports the frame's own stamp; otherwise (a bag replayed,
a camera on its own clock) the stamps are shifted onto it at the first frame, keeping their spacing. Each
``read`` waits for a frame newer than the last one given, at most ``read_timeout_s``.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import cv2
import numpy as np

from app.sources.base import Read, ReadFailed, SourceError

log = logging.getLogger(__name__)


def camera_info_topic_for(topic: str) -> str:
    """``/camera/image_raw`` -> ``/camera/camera_info`` (and ``/camera/image/compressed`` the same)."""
    parts = topic.rstrip("/").split("/")
    if parts[-1] == "compressed":
        parts = parts[:-1]
    return "/".join(parts[:-1] + ["camera_info"]) or "/camera_info"


class Ros2ImageSource:
    modality = "rgb"

    def __init__(self, camera: str, source: str, rate_hz: float, link: Any = None, compressed: str = "auto",
                 camera_info_topic: str = "", open_timeout_s: float = 5.0, read_timeout_s: float = 1.0,
                 clock_skew_s: float = 1.0) -> None:
        from app.ros2.types import CAMERA_INFO, COMPRESSED_IMAGE, IMAGE

        if link is None:
            raise SourceError(f"camera {camera!r}: a ros2_image camera needs the rig's [ros2] table")
        if compressed not in ("auto", "yes", "no"):
            raise SourceError(f"camera {camera!r}: compressed must be 'auto', 'yes' or 'no', got {compressed!r}")
        self.names = (camera,)
        self.camera, self.topic = camera, str(source)
        self.link, self.read_timeout_s, self.clock_skew_s = link, float(read_timeout_s), float(clock_skew_s)
        is_compressed = compressed == "yes" or (compressed == "auto" and self.topic.rstrip("/").endswith("/compressed"))
        self.msg_type = COMPRESSED_IMAGE if is_compressed else IMAGE
        self.info_topic = camera_info_topic or camera_info_topic_for(self.topic)
        node = link.node
        try:
            self.frames = node.subscribe(self.topic, self.msg_type)
            self.info_sub = node.subscribe(self.info_topic, CAMERA_INFO)
        except ValueError as exc:  # a topic name the node refuses
            raise SourceError(f"camera {camera!r}: {exc}") from None
        if not self.frames.wait_for(1, open_timeout_s):
            raise SourceError(f"camera {camera!r}: no {self.msg_type} on {self.topic!r} within {open_timeout_s:g} s")
        self._given = 0
        self._offset: float | None = None  # stamp -> mission time

    def intrinsics(self, wait_s: float = 2.0) -> Any:
        """The latest CameraInfo (app.ros2.types.CameraIntrinsics), waited for up to ``wait_s``; None if none."""
        self.info_sub.wait_for(1, wait_s)
        got = self.info_sub.latest()
        return None if got is None else got.value

    def _time(self, stamp: float) -> float:
        if self._offset is None:
            now = time.time()
            on_this_clock = stamp > 0 and abs(now - stamp) <= self.clock_skew_s
            if not on_this_clock:
                log.info("camera %r: frame stamps are %.3f s off this clock; shifting them onto it", self.camera,
                         now - stamp)
            self._offset = -self.link.t0_wall if on_this_clock else (now - stamp) - self.link.t0_wall
        return stamp + self._offset

    def read(self) -> Read:
        if not self.frames.wait_for(self._given + 1, self.read_timeout_s):
            raise ReadFailed(f"camera {self.camera!r}: no frame on {self.topic!r} within {self.read_timeout_s:g} s")
        got = self.frames.latest()
        assert got is not None
        self._given = self.frames.received
        frame = got.value
        img = np.asarray(frame.image)
        if img.dtype == np.uint16:  # a 16-bit image (mono16): its upper byte, as an 8-bit camera would give
            img = (img >> 8).astype(np.uint8)
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        return self._time(float(frame.stamp)), {self.camera: np.ascontiguousarray(img)}

    def close(self) -> None:
        pass  # the subscriptions go with the rig's node
