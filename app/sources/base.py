"""What a camera source plugin is, and the read deadline every source gets.

A plugin opens its camera in its constructor (raising :class:`SourceError` that names the camera and the
source, so a rig that cannot run fails at start-up) and then yields frames from ``read``: ``(t, images)``,
``t`` the source's own time in seconds (None: use the rig's rate), ``images`` by image name. ``read``
returns None at the end of a file and raises :class:`ReadFailed` for one frame that did not come; the rig
source skips and counts that frame. A camera that hangs must not hang the robot, so reads run behind
:class:`TimedReader`'s deadline.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

Images = dict[str, np.ndarray]
Read = tuple[float | None, Images] | None


class SourceError(RuntimeError):
    """A camera that cannot be opened (or is misconfigured): one line naming the camera and its source."""


class ReadFailed(Exception):
    """One frame that did not come (a broken or truncated file, a device that timed out)."""


class CameraSource(Protocol):
    names: tuple[str, ...]  # the images each read yields (one camera, or a stereo pair's two)
    modality: str  # "rgb" | "thermal"

    def read(self) -> Read: ...

    def close(self) -> None: ...


def is_device(source: str | int) -> bool:
    """A V4L2 device: an index (``0`` or ``"0"``) or a ``/dev/video*`` path."""
    return isinstance(source, int) or str(source).isdigit() or str(source).startswith("/dev/video")


def device_arg(source: str | int) -> str | int:
    """What ``cv2.VideoCapture`` takes for a device (an int index or the path) or a file (the path)."""
    return int(source) if isinstance(source, int) or str(source).isdigit() else str(source)


def check_file(camera: str, source: str | int) -> None:
    """A file source that is not there is refused at start-up, not discovered as an empty stream."""
    if not is_device(source) and "://" not in str(source) and not Path(str(source)).is_file():
        raise SourceError(f"camera {camera!r}: cannot open {source!r}: no such file")


class TimedReader:
    """Calls a blocking ``read`` on a daemon thread and waits at most ``timeout_s`` for it.

    A read past its deadline raises :class:`ReadFailed`; the next call waits on that same read (a stuck
    driver is never asked twice), so a camera that stalls costs the loop ``timeout_s`` a tick, not forever.
    """

    def __init__(self, read: Callable[[], Any], timeout_s: float, what: str) -> None:
        self.timeout_s, self.what = float(timeout_s), what
        self._read = read
        self._requests: queue.Queue[bool] = queue.Queue()
        self._results: queue.Queue[tuple[bool, Any]] = queue.Queue()
        self._busy = False
        self._thread = threading.Thread(target=self._loop, name=f"read {what}", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        while self._requests.get():
            try:
                self._results.put((True, self._read()))
            except BaseException as exc:  # handed to the caller's thread
                self._results.put((False, exc))

    def __call__(self) -> Any:
        if not self._busy:
            self._requests.put(True)
            self._busy = True
        try:
            ok, value = self._results.get(timeout=self.timeout_s)
        except queue.Empty:
            raise ReadFailed(f"{self.what}: no frame within {self.timeout_s:g} s") from None
        self._busy = False
        if not ok:
            raise value
        return value

    @property
    def busy(self) -> bool:
        """A read is still running (it passed its deadline): the thread still owns the camera."""
        return self._busy

    def close(self) -> None:
        self._requests.put(False)
