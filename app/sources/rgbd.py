"""``rgbd``: an RGB-D camera, a colour capture and its own depth image read together.

``source = [COLOUR, DEPTH]``. The colour side is any capture ``stereo_pair`` takes (a device, a video, a folder
or glob of images). The depth side is a folder or glob of 16-bit images (PNG, TIFF: what RealSense and
Azure recorders export, and TUM RGB-D's format) read unchanged, or a V4L2 device asked for ``Z16 `` with
``CONVERT_RGB`` off (a RealSense's depth node over UVC). Yields ``<name>`` (colour) and ``<name>_depth`` (the
raw depth, uint16), which the ``rgbd`` depth plugin (perception.depth.rgbd) scales and aligns; the mission
sees only the colour image, with its depth map.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from app.sources.base import Read, ReadFailed, SourceError, is_device
from app.sources.images import ImagesSource
from app.sources.stereo_pair import InStep
from app.sources.stereo_sbs import open_frames
from app.sources.thermal_y16 import Raw16Device


class DepthImages(ImagesSource):
    """A folder or glob of depth images, read without conversion (16 bits kept). The first is looked at when
    the camera opens: 8-bit images (a depth map saved for viewing) have lost the range and are refused."""

    def __init__(self, camera: str, source: str, rate_hz: float) -> None:
        super().__init__(camera, source, rate_hz)
        first = cv2.imread(str(self.files[0]), cv2.IMREAD_UNCHANGED)
        if first is not None and (first.ndim != 2 or first.dtype not in (np.uint16, np.float32)):
            raise SourceError(f"camera {camera!r}: {self.files[0]} is not a depth image: it has shape {first.shape} "
                              f"of {first.dtype}, a depth image one channel of uint16 (or float32 metres)")

    def read(self) -> Read:
        if self.index >= len(self.files):
            return None
        k, f = self.index, self.files[self.index]
        self.index += 1
        img = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
        if img is None:
            raise ReadFailed(f"camera {self.camera!r}: cannot decode {f}")
        if img.ndim != 2 or img.dtype not in (np.uint16, np.float32):
            raise ReadFailed(f"camera {self.camera!r}: {f} is not a depth image (shape {img.shape}, {img.dtype})")
        return k / self.rate_hz, {self.camera: img}


class DepthDevice(Raw16Device):
    """A V4L2 depth node: ``Z16 `` frames, 16-bit units of the camera's depth scale."""

    def __init__(self, camera: str, source: str | int, rate_hz: float, open_timeout_s: float = 5.0,
                 read_timeout_s: float = 1.0) -> None:
        super().__init__(camera, source, rate_hz, "Z16 ", open_timeout_s, read_timeout_s)

    def read(self) -> Read:
        got = self.read_raw()
        return None if got is None else (got[0], {self.camera: got[1]})


class RgbdSource(InStep):
    def __init__(self, camera: str, source: Sequence[str | int], rate_hz: float, read_timeout_s: float = 1.0) -> None:
        if isinstance(source, str | int) or len(source) != 2:
            raise SourceError(f"camera {camera!r}: source must be two, [colour, depth], got {source!r}")
        self.camera = camera
        self.names = (camera, f"{camera}_depth")
        colour, depth = source
        self.open_sides([
            lambda: open_frames(camera, colour, rate_hz, read_timeout_s),
            lambda: DepthDevice(camera, depth, rate_hz, read_timeout_s=read_timeout_s) if is_device(depth)
            else DepthImages(camera, str(depth), rate_hz),
        ])
