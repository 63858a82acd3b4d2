"""Pre-set detector outputs for tree tests: each branch of the mission is tested alone on fixture
streams whose detector answers are scripted, so a test says exactly what the robot was told.

``ScriptedDetector`` answers from the stream's ground truth (the visible box of the chosen actor,
optionally jittered, dropped on given ticks, or replaced by another actor's box), which is the
detector a test wants to control; it is never used by the product.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from perception.detectors.base import Detection
from perception.frames import FrameBundle


class ScriptedDetector:
    """Answers ``detect`` from the ground truth of the bundle most recently given to ``see``."""

    def __init__(self, camera: str = "left", label: str = "robot", actors: tuple[str, ...] = ("target",),
                 drop: Callable[[int], bool] | None = None, jitter_px: float = 0.0, seed: int = 0,
                 min_visible: float = 0.3) -> None:
        self.camera, self.label, self.actors = camera, label, actors
        self.drop = drop or (lambda tick: False)
        self.jitter, self.rng, self.min_visible = jitter_px, np.random.default_rng(seed), min_visible
        self.names = (label,)
        self.bundle: FrameBundle | None = None
        self._seen: dict[int, tuple[np.ndarray, FrameBundle]] = {}  # the frames seen last, by their image
        self.calls = 0

    def see(self, bundle: FrameBundle) -> None:
        self.bundle = bundle
        image = bundle.images.get(self.camera) if bundle.images else None
        if image is not None:  # a detector on the mission's worker thread runs on an earlier frame than the last seen
            self._seen[id(image)] = (image, bundle)
            while len(self._seen) > 8:
                self._seen.pop(next(iter(self._seen)))

    def detect(self, image: np.ndarray) -> list[Detection]:
        self.calls += 1
        image_and_bundle = self._seen.get(id(image))
        b = image_and_bundle[1] if image_and_bundle is not None and image_and_bundle[0] is image else self.bundle
        if b is None or b.truth is None or self.drop(b.tick):
            return []
        out = []
        for truth in b.truth.boxes.get(self.camera, []):
            if truth.actor not in self.actors or truth.box is None or truth.visible_fraction < self.min_visible:
                continue
            x, y, w, h = truth.box
            if self.jitter:
                x, y = x + self.rng.normal(0, self.jitter), y + self.rng.normal(0, self.jitter)
            out.append(Detection((float(x), float(y), float(w), float(h)), 0.9, 0, self.label, "scripted"))
        return out


class ScriptedTracker:
    """A tracker whose answers a test sets: the target's true box, except on ticks where ``fail`` says
    it reports failure or ``jump`` says it slides onto another box (a drifting track)."""

    name = "scripted"

    def __init__(self, detector: ScriptedDetector, fail: Callable[[int], bool] | None = None,
                 jump: Callable[[int], tuple[float, float, float, float] | None] | None = None) -> None:
        self.source = detector  # shares the bundle the detector was shown
        self.fail = fail or (lambda tick: False)
        self.jump = jump or (lambda tick: None)
        self.inits = 0
        self.box = None

    def init(self, frame: np.ndarray, box) -> None:
        self.inits += 1
        self.box = tuple(box)

    reinit = init

    def update(self, frame: np.ndarray):
        b = self.source.bundle
        if b is None or self.fail(b.tick):
            return False, None
        jumped = self.jump(b.tick)
        if jumped is not None:
            self.box = jumped
            return True, jumped
        for truth in b.truth.boxes.get(self.source.camera, []):
            if truth.actor == "target" and truth.box is not None:
                self.box = truth.box
                return True, truth.box
        return True, self.box  # nothing to follow: a real tracker would stay where it was
