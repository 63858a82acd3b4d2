"""``stereo_pair``: two captures, a left and a right camera, read together as one stereo camera.

``source = [LEFT, RIGHT]``, each a device, a video file, or a folder or glob of images (as ``stereo_sbs``
takes one). Yields two images, ``<name>_left`` and ``<name>_right`` unless ``names`` gives them. Both sides
are read in one ``read``, so one deadline covers the pair; a failed read of either side is one skipped
frame, and both sides are still read that tick so they stay frame for frame in step. The first side to
end ends the pair.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from app.sources.base import Images, Read, ReadFailed, SourceError
from app.sources.images import ImagesSource
from app.sources.stereo_sbs import open_frames
from app.sources.video import VideoSource


def read_in_step(sides: Sequence[ImagesSource | VideoSource]) -> list[tuple[float | None, Images]] | None:
    """One read of every side, all of them even when one fails, so they stay frame for frame in step: None
    when any has ended, ReadFailed naming each that failed, else every side's (t, images)."""
    got: list[Read] = []
    failed: list[str] = []
    for side in sides:
        try:
            got.append(side.read())
        except ReadFailed as exc:
            failed.append(str(exc))
            got.append(())  # type: ignore[arg-type]  # read, but no frame: neither None (the end) nor one
    if any(g is None for g in got):
        return None
    if failed:
        raise ReadFailed("; ".join(failed))
    return got  # type: ignore[return-value]


class InStep:
    """A camera made of two captures read together (``read_in_step``), one image from each under ``names``."""

    modality = "rgb"
    camera: str
    names: tuple[str, ...]

    def open_sides(self, openers: Sequence[Callable[[], ImagesSource | VideoSource]]) -> None:
        """Open every side, closing those already open if one fails."""
        self.sides: list[ImagesSource | VideoSource] = []
        try:
            for opener in openers:
                self.sides.append(opener())
        except BaseException:
            self.close()
            raise

    def read(self) -> Read:
        """Both sides every tick; either failing skips the frame, either ending ends the camera."""
        got = read_in_step(self.sides)
        if got is None:
            return None
        (t, first), (_, second) = got
        return t, {self.names[0]: first[self.camera], self.names[1]: second[self.camera]}

    def close(self) -> None:
        for side in getattr(self, "sides", []):
            side.close()


class StereoPair(InStep):
    def __init__(self, camera: str, source: Sequence[str | int], rate_hz: float, names: tuple[str, ...] = (),
                 read_timeout_s: float = 1.0) -> None:
        if isinstance(source, str | int) or len(source) != 2:
            raise SourceError(f"camera {camera!r}: source must be two, [left, right], got {source!r}")
        if names and len(names) != 2:
            raise SourceError(f"camera {camera!r}: names must be two, the left and the right image's")
        self.names = tuple(names) or (f"{camera}_left", f"{camera}_right")
        self.camera = camera
        self.open_sides([lambda s=s: open_frames(camera, s, rate_hz, read_timeout_s) for s in source])
