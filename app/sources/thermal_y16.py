"""``thermal_y16``: radiometric 16-bit frames over V4L2, as a PureThermal board gives a FLIR Lepton.

The device is asked for ``Y16 `` with ``CONVERT_RGB`` off, so each pixel arrives as centikelvin; the
mission's thermal detector wants a grey image whose levels stand for a known temperature span, so
:func:`grey_from_celsius` maps ``temp_range_c`` onto 0-255 (the camera's ``temp_range_c`` says which).
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from app.sources.base import Read, ReadFailed, SourceError
from app.sources.video import VideoSource, open_capture


def celsius_from_centikelvin(raw: np.ndarray) -> np.ndarray:
    """Radiometric Y16 (1/100 K) to degrees C, float32."""
    return np.asarray(raw, dtype=np.float32) / np.float32(100.0) - np.float32(273.15)


def grey_from_celsius(temp_c: np.ndarray, temp_range_c: tuple[float, float]) -> np.ndarray:
    """Linear map of ``temp_range_c`` (lo, hi) onto grey 0-255, clipped; NaN is cold (0)."""
    lo, hi = (float(v) for v in temp_range_c)
    if not hi > lo:
        raise ValueError(f"temp_range_c must rise, got {temp_range_c}")
    scaled = (np.nan_to_num(np.asarray(temp_c, dtype=np.float32), nan=lo) - lo) * (255.0 / (hi - lo))
    return np.clip(np.rint(scaled), 0, 255).astype(np.uint8)


def as_y16(frame: np.ndarray, width: int, height: int) -> np.ndarray:
    """The frame as (height, width) uint16, whether the backend gave it so or as a raw byte buffer."""
    if frame.dtype == np.uint16:
        return frame.reshape(frame.shape[0], -1) if frame.ndim == 3 else frame
    flat = np.ascontiguousarray(frame).reshape(-1)
    if flat.size != 2 * width * height:
        raise ValueError(f"a Y16 frame of {width}x{height} has {2 * width * height} bytes, this one {flat.size}")
    return flat.view(np.uint16).reshape(height, width)


class Raw16Device(VideoSource):
    """A V4L2 node that gives 16-bit pixels (``fourcc``: ``Y16 `` radiometric thermal, ``Z16 `` depth), asked for
    with ``CONVERT_RGB`` off and timed by the wall clock; ``read_raw`` gives each frame as (height, width)
    uint16, and a frame of the wrong size is a skipped frame (``ReadFailed``), not the end of the camera."""

    def __init__(self, camera: str, source: str | int, rate_hz: float, fourcc: str, open_timeout_s: float = 5.0,
                 read_timeout_s: float = 1.0) -> None:
        self.names = (camera,)
        self.camera, self.source, self.rate_hz = camera, source, float(rate_hz)
        self.device = True  # timed by the wall clock
        setup = ((cv2.CAP_PROP_FOURCC, float(cv2.VideoWriter.fourcc(*fourcc))), (cv2.CAP_PROP_CONVERT_RGB, 0.0))
        self.cap = open_capture(camera, source, open_timeout_s, read_timeout_s, setup)
        self.fps, self.n_frames, self.index = self.rate_hz, 0, 0
        self.width = int(self.cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.height = int(self.cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self.t0 = time.monotonic()

    def read_raw(self) -> tuple[float, np.ndarray] | None:
        got = self.grab()
        if got is None:
            return None
        t, frame = got
        try:
            return t, as_y16(frame, self.width, self.height)
        except ValueError as exc:
            raise ReadFailed(f"camera {self.camera!r}: {exc}") from None


class ThermalY16Source(Raw16Device):
    modality = "thermal"

    def __init__(self, camera: str, source: str | int, rate_hz: float,
                 temp_range_c: tuple[float, float] = (20.0, 40.0), open_timeout_s: float = 5.0,
                 read_timeout_s: float = 1.0) -> None:
        if len(temp_range_c) != 2 or not float(temp_range_c[1]) > float(temp_range_c[0]):
            raise SourceError(f"camera {camera!r}: temp_range_c must be [low, high] with high > low")
        self.temp_range_c = (float(temp_range_c[0]), float(temp_range_c[1]))
        super().__init__(camera, source, rate_hz, "Y16 ", open_timeout_s, read_timeout_s)

    def read(self) -> Read:
        got = self.read_raw()
        if got is None:
            return None
        t, raw = got
        return t, {self.camera: grey_from_celsius(celsius_from_centikelvin(raw), self.temp_range_c)}
