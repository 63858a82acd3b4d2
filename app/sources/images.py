"""``images``: a folder or a glob of image files, in name order, the k-th timed ``k / rate_hz``.

Sorting by name is what recorders and ``ffmpeg -i %06d.png`` give; a file that cannot be decoded is a
skipped frame, not the end.
"""

from __future__ import annotations

import glob
from pathlib import Path

import cv2

from app.sources.base import Read, ReadFailed, SourceError

SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm")


def image_files(source: str) -> list[Path]:
    """The images a folder holds (by suffix), or those a glob matches, sorted by name."""
    p = Path(source)
    if p.is_dir():
        return sorted((f for f in p.iterdir() if f.suffix.lower() in SUFFIXES), key=lambda f: f.name)
    return sorted((Path(f) for f in glob.glob(source) if Path(f).is_file()), key=lambda f: f.name)


class ImagesSource:
    modality = "rgb"

    def __init__(self, camera: str, source: str, rate_hz: float, grey: bool = False) -> None:
        self.names = (camera,)
        self.camera, self.rate_hz, self.grey = camera, float(rate_hz), bool(grey)
        self.files = image_files(str(source))
        if not self.files:
            raise SourceError(f"camera {camera!r}: cannot open {source!r}: no images there")
        if self.grey:
            self.modality = "thermal"
        self.index = 0

    def read(self) -> Read:
        if self.index >= len(self.files):
            return None
        k, f = self.index, self.files[self.index]
        self.index += 1
        img = cv2.imread(str(f), cv2.IMREAD_GRAYSCALE if self.grey else cv2.IMREAD_COLOR)
        if img is None:
            raise ReadFailed(f"camera {self.camera!r}: cannot decode {f}")
        return k / self.rate_hz, {self.camera: img}

    def close(self) -> None:
        pass
