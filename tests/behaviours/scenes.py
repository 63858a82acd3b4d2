"""Frames for ticking the perception nodes alone: FrameBundles built by hand (a blank or textured image, a depth
map drawn from geometry) and, where a realistic image matters (appearance, pHash), a simulator frame of two
people standing side by side, rendered once per test session."""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np

from perception.frames import FrameBundle, ImuSample, Odometry

W, H = 640, 480
STILL = Odometry(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
NO_TURN = ImuSample(0.0, 0.0, 0.0)
CENTRE_BOX = (290.0, 190.0, 60.0, 100.0)  # centre pixel (319.5, 239.5): the 640x480 camera's principal point


def textured_image(seed: int = 0) -> np.ndarray:
    """A 480x640 BGR uint8 image of coarse random blocks (pHash and histograms have something to work on)."""
    rng = np.random.default_rng(seed)
    blocks = rng.integers(0, 256, size=(H // 16, W // 16, 3), dtype=np.uint8)
    return np.ascontiguousarray(np.repeat(np.repeat(blocks, 16, axis=0), 16, axis=1))


def bundle(t: float = 0.0, tick: int = 0, image: np.ndarray | None = None, *, images: dict | None = None,
           depth: np.ndarray | None = None, odometry: Odometry | None = STILL, imu: ImuSample | None = NO_TURN,
           marker=None, scans: dict | None = None) -> FrameBundle:
    """One robot's frame: ``image`` as the "left" camera's (a textured image by default) unless ``images`` says
    otherwise."""
    if images is None:
        images = {"left": textured_image() if image is None else image}
    return FrameBundle(t=t, tick=tick, robot="robot", images=images, depth=depth, odometry=odometry, imu=imu,
                       marker=marker, scans=dict(scans or {}))


def flat_depth(background_m: float = np.nan, patches: tuple = ()) -> np.ndarray:
    """A float32 z-depth map: ``background_m`` everywhere, then each ``(box, depth_m)`` patch over its pixels."""
    depth = np.full((H, W), background_m, np.float32)
    for (x, y, w, h), d in patches:
        depth[int(y):int(y + h), int(x):int(x + w)] = d
    return depth


@dataclasses.dataclass(frozen=True)
class PeopleScene:
    """Two rendered frames of a red-shirted target and a blue-shirted bystander standing 1 m apart, 2.5 m in
    front of the robot (which stands at ``pose``); ``target`` and ``bystander`` are their true boxes."""

    frames: tuple[FrameBundle, ...]
    target: tuple[float, float, float, float]
    bystander: tuple[float, float, float, float]
    pose: tuple[float, float, float]

    def frame(self, k: int, t: float | None = None, tick: int | None = None) -> FrameBundle:
        b = self.frames[k % len(self.frames)]
        return dataclasses.replace(b, t=b.t if t is None else t, tick=b.tick if tick is None else tick)

    def image(self, k: int = 0) -> np.ndarray:
        return self.frames[k % len(self.frames)].images["left"]


@lru_cache(maxsize=1)
def people() -> PeopleScene:
    from sim_fixtures.builder import build_scenario, human, tracker
    from sim_fixtures.simulator import Simulator

    pose = (1.0, 3.0, 0.0)
    sc = build_scenario(target=human([(3.5, 3.4)], color=(200, 30, 30), loop=False), robots=[tracker(pose)],
                        bystanders=[human([(3.5, 2.4)], color=(30, 60, 200), name="blue", loop=False)],
                        duration_s=1.0, dt_s=1 / 15)
    sim = Simulator(sc)
    frames = [sim.reset()["tracker"]]
    frames.append(sim.step({"tracker": (0.0, 0.0, 0.0)})["tracker"])
    boxes = {b.actor: b.box for b in frames[0].truth.boxes["left"]}
    return PeopleScene(tuple(frames), tuple(boxes["target"]), tuple(boxes["blue"]), pose)
