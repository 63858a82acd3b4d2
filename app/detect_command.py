"""``target-tracker detect SOURCE``: one detector plugin alone on an image, a folder of images or a video.

Users check this way that their model sees their target in their own footage, before a mission depends on it:
the same plugin, model and options a real rig's mission would build (``blazepose_onnx`` unless ``--detector``
or ``--model`` says otherwise), nothing else.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp", ".pgm", ".ppm")


def add_arguments(p: argparse.ArgumentParser) -> None:
    from app.config import DetectorConfig

    p.add_argument("source", help="an image file, a folder of images (name order) or a video file")
    from app.rig import REAL_PERSON_DETECTOR

    real = REAL_PERSON_DETECTOR["plugin"]
    p.add_argument("--detector", metavar="NAME",
                   help=f"detector plugin (default {real}, a real rig's person detector; {DetectorConfig.plugin} "
                        "with --model; see perception.detectors.registry)")
    p.add_argument("--model", metavar="FILE", help="model file (default: the mission's default for the plugin)")
    p.add_argument("--threads", type=int, default=DetectorConfig.threads, metavar="N", help="inference threads")
    p.add_argument("--json", action="store_true", help='one JSON line per frame: {"frame": k, "boxes": [...]}')


class SourceError(ValueError):
    """The source cannot be read as images or video."""


def frames(source: str | Path) -> Iterator[np.ndarray]:
    """The source's frames (BGR or grey uint8): one image, a folder's images in name order, or a video's frames."""
    import cv2

    path = Path(source)
    if path.is_dir():
        files = sorted(f for f in path.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES)
        if not files:
            raise SourceError(f"{path}: no images in the folder ({', '.join(IMAGE_SUFFIXES)})")
        for f in files:
            image = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
            if image is None:
                raise SourceError(f"{f}: not a readable image")
            yield _as_uint8(image)
        return
    if not path.exists():
        raise SourceError(f"{path}: no such file or folder")
    if path.suffix.lower() in IMAGE_SUFFIXES:
        image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        if image is None:
            raise SourceError(f"{path}: not a readable image")
        yield _as_uint8(image)
        return
    cap = cv2.VideoCapture(str(path))
    try:
        ok, image = cap.read() if cap.isOpened() else (False, None)
        if not ok:
            raise SourceError(f"{path}: not an image or a video OpenCV can read")
        while ok:
            yield _as_uint8(image)
            ok, image = cap.read()
    finally:
        cap.release()


def _as_uint8(image: np.ndarray) -> np.ndarray:
    """16-bit images (thermal) scaled to 8 bits, and alpha dropped, as the detectors take uint8 grey or BGR."""
    if image.dtype != np.uint8:
        lo, hi = float(image.min()), float(image.max())
        image = ((image.astype(np.float32) - lo) * (255.0 / max(hi - lo, 1e-9))).astype(np.uint8)
    return image[..., :3] if image.ndim == 3 and image.shape[2] == 4 else image


def default_detector(model: str | None) -> str:
    """A real rig's person detector, or, for a model of the user's own, the YOLO plugin that reads it."""
    from app.config import DetectorConfig
    from app.rig import REAL_PERSON_DETECTOR

    return DetectorConfig.plugin if model else REAL_PERSON_DETECTOR["plugin"]


def build_detector(name: str, model: str | None, threads: int) -> Any:
    """The plugin as the mission builds it: the mission's default model and thresholds for the plugin unless
    a model is given."""
    import dataclasses

    from app.config import DetectorConfig
    from app.robot_runner import detector_kwargs
    from perception.detectors.registry import create_detector

    return create_detector(name, **detector_kwargs(dataclasses.replace(DetectorConfig(), plugin=name), model, threads))


def run(args: argparse.Namespace) -> int:
    from perception.detectors.base import DetectorError

    try:
        args.detector = args.detector or default_detector(args.model)
        detector = build_detector(args.detector, args.model, args.threads)
        total = n = 0
        for n, image in enumerate(frames(args.source), start=1):
            boxes = [{"label": d.label, "score": round(float(d.score), 4),
                      "xywh": [round(float(v), 1) for v in d.box]} for d in detector.detect(image)]
            total += len(boxes)
            if args.json:
                print(json.dumps({"frame": n - 1, "boxes": boxes}), flush=True)
            else:
                found = ", ".join(f"{b['label']} {b['score']:.2f}" for b in boxes) or "nothing"
                print(f"frame {n - 1}: {found}")
    except (DetectorError, SourceError) as exc:
        print(f"detect: {exc}", file=sys.stderr)
        return 2
    if not args.json:
        print(f"{n} frame{'' if n == 1 else 's'}, {total} boxes ({args.detector})")
    return 0
