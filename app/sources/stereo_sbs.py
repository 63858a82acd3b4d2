"""``stereo_sbs``: one frame holding the left and right images side by side, as a ZED gives over plain UVC.

Yields two images, ``<name>_left`` and ``<name>_right`` unless ``names`` gives them, from a device, a
video file, or a folder or glob of side-by-side images.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from app.sources.base import Read, SourceError, is_device
from app.sources.images import ImagesSource
from app.sources.video import VideoSource


def split_sbs(frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Left and right halves (an odd width cannot be a pair: refused)."""
    w = frame.shape[1]
    if w % 2:
        raise ValueError(f"a side-by-side frame has an even width, this one is {w} px")
    return np.ascontiguousarray(frame[:, : w // 2]), np.ascontiguousarray(frame[:, w // 2:])


def open_frames(camera: str, source: str | int, rate_hz: float, read_timeout_s: float) -> ImagesSource | VideoSource:
    """A device or a video file (``video``), or a folder, glob or single image (``images``)."""
    s = str(source)
    still = not is_device(source) and (Path(s).is_dir() or any(c in s for c in "*?[")
                                        or Path(s).suffix.lower() in (".png", ".jpg", ".jpeg", ".bmp"))
    return (ImagesSource(camera, s, rate_hz) if still else
            VideoSource(camera, source, rate_hz, read_timeout_s=read_timeout_s))


class StereoSideBySide:
    modality = "rgb"

    def __init__(self, camera: str, source: str | int, rate_hz: float, names: tuple[str, ...] = (),
                 read_timeout_s: float = 1.0) -> None:
        if names and len(names) != 2:
            raise SourceError(f"camera {camera!r}: names must be two, the left and the right image's")
        self.names = tuple(names) or (f"{camera}_left", f"{camera}_right")
        self.camera = camera
        self.inner = open_frames(camera, source, rate_hz, read_timeout_s)

    def read(self) -> Read:
        got = self.inner.read()
        if got is None:
            return None
        t, images = got
        try:
            left, right = split_sbs(images[self.camera])
        except ValueError as exc:
            raise SourceError(f"camera {self.camera!r}: {exc}") from None
        return t, {self.names[0]: left, self.names[1]: right}

    def close(self) -> None:
        self.inner.close()
