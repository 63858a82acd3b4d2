"""Ticking one mission node alone, py_trees style: a robot context built from the default config, a scripted
blackboard (the node's inputs written by a test client in the robot's namespace), one tick, then the node's
status and the keys it wrote."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import py_trees
import pytest

from app.config import mission_config
from app.robot_runner import build_context
from behaviours.context import MissionContext
from perception.cameras import PinholeCamera
from perception.detectors.base import Detection


class FixedDetector:
    """Returns the detections a test set (``answer``), counting its calls."""

    names = ("person", "robot")

    def __init__(self, detections: list[Detection] | None = None) -> None:
        self.answer = list(detections or [])
        self.calls = 0

    def detect(self, image: np.ndarray) -> list[Detection]:
        self.calls += 1
        return list(self.answer)


class FixedTracker:
    """Reports the box a test set (``box``; None: the track failed), counting init and update calls."""

    name = "fixed"

    def __init__(self) -> None:
        self.box: tuple[float, float, float, float] | None = None
        self.inits = 0

    def init(self, frame: np.ndarray, box) -> None:
        self.inits += 1
        self.box = tuple(float(v) for v in box)

    reinit = init

    def update(self, frame: np.ndarray):
        return (self.box is not None), self.box


class Board:
    """A test's read-write client of one robot's blackboard namespace."""

    def __init__(self, ctx: MissionContext) -> None:
        self.ctx = ctx
        self.client = py_trees.blackboard.Client(name="test", namespace=ctx.namespace)

    def __setitem__(self, key: str, value: Any) -> None:
        self.client.register_key(key=key, access=py_trees.common.Access.WRITE)
        self.client.set(key, value, overwrite=True)

    def __getitem__(self, key: str) -> Any:
        try:
            return py_trees.blackboard.Blackboard.get(self.ctx.key(key))
        except KeyError:
            return None

    def write(self, **values: Any) -> None:
        for k, v in values.items():
            self[k] = v


def tick(node: py_trees.behaviour.Behaviour) -> py_trees.common.Status:
    """One tick of a node (and its children), as its parent would give it."""
    node.tick_once()
    return node.status


@pytest.fixture
def make_ctx() -> Callable[..., MissionContext]:
    """``make_ctx(settings={...}, detector=..., tracker=..., camera_kw=...)``: a robot's context on a fresh
    blackboard, its shared components seeded, a 640x480 90-degree RGB-D camera named ``left``. The detector runs
    in the tick (``detector.latency_ticks`` 0) unless the settings say otherwise: a behaviour's test ticks it
    once per frame and reads what it did at once (tests/behaviours/test_background_confirm.py has the other)."""

    def make(settings: dict[str, Any] | None = None, detector: Any = None, tracker: Any = None,
             target_class: str = "person", pose=(0.0, 0.0, 0.0)) -> MissionContext:
        py_trees.blackboard.Blackboard.clear()
        settings = dict(settings or {})
        settings["detector"] = {"latency_ticks": 0, **settings.get("detector", {})}
        config = mission_config(settings)
        camera = PinholeCamera.from_hfov(640, 480, 90.0).info("left", (0.05, 0.03, 0.4), 0.0, "rgb", True)
        trk = tracker if tracker is not None else FixedTracker()
        ctx = build_context("robot", camera, config, target_class, pose,
                            detector if detector is not None else FixedDetector(), lambda: trk)
        ctx.seed_blackboard()
        return ctx

    return make
