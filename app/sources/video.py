"""``video``: a video file or a V4L2 device through ``cv2.VideoCapture``.

A file's frames are timed by their index over its frame rate (the rig's ``rate_hz`` where the file has
none), so a replay runs on the footage's own clock however fast the loop is; a device's by the wall clock
since it opened. cv2's own open and read time-outs are asked for where the backend supports them (FFmpeg,
GStreamer); the rig source's deadline covers the others.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from app.sources.base import Read, ReadFailed, SourceError, check_file, device_arg, is_device


def open_capture(camera: str, source: str | int, open_timeout_s: float, read_timeout_s: float,
                 setup: tuple[tuple[int, float], ...] = ()) -> cv2.VideoCapture:
    """Open ``source`` (V4L2 for a device) with cv2's time-outs, apply ``setup`` properties; SourceError if not."""
    check_file(camera, source)
    params = [cv2.CAP_PROP_OPEN_TIMEOUT_MSEC, int(1000 * open_timeout_s),
              cv2.CAP_PROP_READ_TIMEOUT_MSEC, int(1000 * read_timeout_s)]
    api = cv2.CAP_V4L2 if is_device(source) else cv2.CAP_ANY
    try:
        cap = cv2.VideoCapture(device_arg(source), api, params)
    except cv2.error as exc:
        raise SourceError(f"camera {camera!r}: cannot open {source!r} ({exc.err})") from None
    if not cap.isOpened():
        raise SourceError(f"camera {camera!r}: cannot open {source!r}")
    for prop, value in setup:
        cap.set(prop, value)
    return cap


class VideoSource:
    """Frames from a file or a device; a failed read of a file before its last frame is a skipped frame."""

    modality = "rgb"

    def __init__(self, camera: str, source: str | int, rate_hz: float, open_timeout_s: float = 5.0,
                 read_timeout_s: float = 1.0) -> None:
        self.names = (camera,)
        self.camera, self.source, self.rate_hz = camera, source, float(rate_hz)
        self.device = is_device(source)
        self.cap = open_capture(camera, source, open_timeout_s, read_timeout_s)
        fps = float(self.cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = fps if fps > 0 and not self.device else self.rate_hz
        self.n_frames = int(self.cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0) if not self.device else 0
        self.index = 0
        self.t0 = time.monotonic()

    def grab(self) -> tuple[float, np.ndarray] | None:
        """The next raw frame and its time; None at the end of a file."""
        if self.n_frames and self.index >= self.n_frames:
            return None
        k = self.index
        self.index += 1
        ok, img = self.cap.read()
        t = time.monotonic() - self.t0 if self.device else k / self.fps
        if not ok or img is None:
            if self.device or self.n_frames:
                raise ReadFailed(f"camera {self.camera!r}: frame {k} of {self.source!r} could not be read")
            return None  # a file that does not say how long it is: the first failed read is its end
        return t, img

    def read(self) -> Read:
        got = self.grab()
        if got is None:
            return None
        t, img = got
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        return t, {self.camera: np.ascontiguousarray(img)}

    def close(self) -> None:
        self.cap.release()
