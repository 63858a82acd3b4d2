"""Synthetic detection datasets from the simulator, in the standard YOLO layout.

Domain randomisation per scene (room size, floor and wall textures, light, exposure, obstacles
including distractors in the targets' colours and warm radiators) and per view (camera pose,
people and robots placed in and out of view at random range, heading and gait phase, motion blur,
empty frames). Each scene is one simulator; several views are rendered from it, which keeps the
cost per image near the cost of a render.

Layout (ultralytics reads it as is)::

    DIR/data.yaml                      path, train/val/test, nc, names
    DIR/images/{train,val,test}/N.jpg  (RGB; thermal images are PNG)
    DIR/labels/{train,val,test}/N.txt  "class cx cy w h", normalised to [0, 1]
    DIR/meta.json                      seed, counts, label rules, generator version
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from tqdm import tqdm

from perception.frames import BoxTruth
from sim_fixtures.scenario import scenario_from_dict
from sim_fixtures.simulator import Simulator

RGB_CLASSES = ("person", "robot")
THERMAL_CLASSES = ("person",)
VIEWS_PER_SCENE = 12
MIN_VISIBLE_FRACTION = 0.3  # less visible than this: not labelled (too ambiguous to ask for)
MIN_BOX_PX = 6
SPLITS = ("train", "val", "test")
GENERATOR_VERSION = 2  # 2: tops and bottoms of boxes and cylinders are rendered
MAX_RANGE_M = {"human": 9.0, "robot": 6.0}


@dataclass(frozen=True)
class DatasetSpec:
    out: Path
    n: int
    seed: int
    modality: str  # "rgb" | "thermal"
    split: tuple[float, float, float] = (0.8, 0.1, 0.1)
    empty_share: float = 0.08

    @property
    def classes(self) -> tuple[str, ...]:
        return RGB_CLASSES if self.modality == "rgb" else THERMAL_CLASSES


def parse_split(text: str) -> tuple[float, float, float]:
    """'0.8,0.1,0.1' -> fractions that sum to 1; a clear error otherwise."""
    try:
        parts = tuple(float(p) for p in text.split(","))
    except ValueError:
        raise ValueError(f"--split must be three numbers like 0.8,0.1,0.1 (got {text!r})") from None
    if len(parts) != 3 or any(p < 0 for p in parts) or sum(parts) <= 0:
        raise ValueError(f"--split must be three non-negative numbers with a positive sum (got {text!r})")
    total = sum(parts)
    return tuple(p / total for p in parts)  # type: ignore[return-value]


def _colour(rng: np.random.Generator) -> list[int]:
    return [int(v) for v in rng.integers(20, 236, 3)]


def _scene(rng: np.random.Generator, modality: str, seed: int) -> dict[str, Any]:
    """A random but valid scenario: a room, obstacles, a few actors, one camera robot."""
    sx, sy = float(rng.uniform(6.0, 14.0)), float(rng.uniform(5.0, 10.0))
    n_actors = int(rng.choice([1, 1, 2, 2, 3, 4]))
    actors = []
    for _ in range(n_actors):
        kind = "human" if rng.random() < (0.55 if modality == "rgb" else 0.7) else "robot"
        actors.append({"kind": kind, "waypoints_m": [[sx / 2, sy / 2]], "height_m": float(rng.uniform(1.5, 1.95)),
                       "color": _colour(rng)})
    obstacles = []
    for _ in range(int(rng.integers(0, 9))):
        cx, cy = float(rng.uniform(0.8, sx - 0.8)), float(rng.uniform(0.8, sy - 0.8))
        similar = actors[int(rng.integers(len(actors)))]["color"]
        colour = similar if rng.random() < 0.3 else _colour(rng)  # distractors in the targets' colours
        ob: dict[str, Any] = {"center_m": [cx, cy], "color": [int(np.clip(c + rng.integers(-25, 26), 0, 255))
                                                             for c in colour]}
        if rng.random() < 0.55:
            ob.update(kind="box", size_m=[float(rng.uniform(0.2, 1.2)), float(rng.uniform(0.2, 1.2)),
                                          float(rng.uniform(0.3, 2.0))], yaw_deg=float(rng.uniform(0, 90)))
        else:
            ob.update(kind="cylinder", size_m=[float(rng.uniform(0.08, 0.45)), float(rng.uniform(0.3, 2.0))])
        if modality == "thermal" and rng.random() < 0.3:
            ob["temperature_c"] = float(rng.uniform(30.0, 65.0))  # radiators, pipes, warm machines
        obstacles.append(ob)
    sensors = ["stereo"] if modality == "rgb" else ["stereo_ir", "omni_ir"]
    robot: dict[str, Any] = {"name": "camera", "start_pose": [0.5, 0.5, 0.0], "sensors": sensors, "radius_m": 0.05}
    if modality == "rgb":
        robot["stereo"] = {"mount_m": [0.05, 0.0315, float(rng.uniform(0.25, 1.4))],
                           "noise_std": float(rng.uniform(1.0, 5.0)), "hfov_deg": float(rng.uniform(70, 100))}
    else:
        robot["stereo_ir"] = {"mount_m": [0.05, 0.1, float(rng.uniform(0.4, 1.4))],
                              "noise_std": float(rng.uniform(0.8, 3.0)), "hfov_deg": float(rng.uniform(40, 60))}
        robot["omni_ir"] = {"mount_m": [0.0, 0.0, float(rng.uniform(0.5, 1.3))], "xi": float(rng.uniform(0.85, 1.0)),
                            "noise_std": float(rng.uniform(0.8, 3.0))}
    for _ in range(200):
        start = [float(rng.uniform(0.5, sx - 0.5)), float(rng.uniform(0.5, sy - 0.5)), 0.0]
        if _free(start[0], start[1], 0.1, {"world": {"size_m": [sx, sy], "obstacles": obstacles}}, []):
            robot["start_pose"] = start
            break
    raw = {
        "name": "dataset", "seed": seed, "duration_s": 1.0, "dt_s": 0.1,
        "world": {"size_m": [sx, sy], "wall_height_m": float(rng.uniform(2.4, 3.5)),
                  "ambient_c": float(rng.uniform(16.0, 26.0)),
                  "lighting": {"brightness": float(rng.uniform(0.55, 1.45)), "variation": 0.0,
                               "light_azimuth_deg": float(rng.uniform(0, 360)),
                               "light_elevation_deg": float(rng.uniform(20, 80))},
                  "obstacles": obstacles},
        "target": actors[0], "robots": [robot],
    }
    if len(actors) > 1:
        raw["bystanders"] = [{**a, "name": f"actor{i + 1}"} for i, a in enumerate(actors[1:])]
    return raw


def _free(x: float, y: float, r: float, raw: dict[str, Any], taken: list[tuple[float, float, float]]) -> bool:
    sx, sy = raw["world"]["size_m"]
    if not (r < x < sx - r and r < y < sy - r):
        return False
    for ob in raw["world"]["obstacles"]:
        ox, oy = ob["center_m"]
        rad = ob["size_m"][0] if ob["kind"] == "cylinder" else 0.5 * math.hypot(ob["size_m"][0], ob["size_m"][1])
        if math.hypot(x - ox, y - oy) < r + rad:
            return False
    return all(math.hypot(x - tx, y - ty) >= r + tr for tx, ty, tr in taken)


def _view(rng: np.random.Generator, sim: Simulator, raw: dict[str, Any], empty: bool
          ) -> tuple[tuple[float, float, float], dict[str, tuple], float]:
    """Random camera pose and actor placement; most actors in the camera's field of view unless ``empty``."""
    sx, sy = raw["world"]["size_m"]
    for _ in range(200):
        cam = (float(rng.uniform(0.4, sx - 0.4)), float(rng.uniform(0.4, sy - 0.4)), float(rng.uniform(-np.pi, np.pi)))
        if _free(cam[0], cam[1], 0.3, raw, []):
            break
    taken = [(cam[0], cam[1], 0.35)]
    states = {}
    half_fov = math.radians(32.0)  # inside the narrowest randomised field of view
    all_round = "omni" in sim.camera_infos()["camera"] and rng.random() < 0.5  # the ring sees every bearing
    for a in sim.actors:
        placed = None
        for _ in range(100):
            if empty or rng.random() < 0.15:  # behind the camera or anywhere: out of view
                bearing = cam[2] + math.pi + float(rng.uniform(-1.2, 1.2))
            elif all_round:
                bearing = float(rng.uniform(-np.pi, np.pi))
            else:
                bearing = cam[2] + float(rng.uniform(-half_fov, half_fov))
            far = MAX_RANGE_M[a.body.kind]  # keep boxes big enough to ask a detector for
            rng_m = float(rng.uniform(0.9, far) if rng.random() < 0.8 else rng.uniform(0.6, 1.5))
            x, y = cam[0] + rng_m * math.cos(bearing), cam[1] + rng_m * math.sin(bearing)
            if _free(x, y, a.body.radius, raw, taken):
                placed = (x, y)
                break
        if placed is None:  # park it in a corner far from view
            placed = (-100.0, -100.0)
        else:
            taken.append((placed[0], placed[1], a.body.radius))
        states[a.name] = (placed[0], placed[1], float(rng.uniform(-np.pi, np.pi)), bool(rng.random() < 0.7),
                          float(rng.uniform(0, 10)))
    blur = float(rng.uniform(-2.5, 2.5)) if rng.random() < 0.2 else 0.0
    return cam, states, blur


def _labels(boxes: list[BoxTruth], classes: tuple[str, ...], w: int, h: int) -> list[str]:
    lines = []
    for b in boxes:
        cls_name = "person" if b.kind == "human" else "robot"
        if cls_name not in classes or b.box is None or b.visible_fraction < MIN_VISIBLE_FRACTION:
            continue
        x, y, bw, bh = b.box
        if bw < MIN_BOX_PX or bh < MIN_BOX_PX:
            continue
        cx, cy = (x + bw / 2) / w, (y + bh / 2) / h
        lines.append(f"{classes.index(cls_name)} {cx:.6f} {cy:.6f} {bw / w:.6f} {bh / h:.6f}")
    return lines


def _split_of(index: int, n: int, split: tuple[float, float, float], order: np.ndarray) -> str:
    rank = order[index]
    cut1 = round(split[0] * n)
    cut2 = cut1 + round(split[1] * n)
    return "train" if rank < cut1 else ("val" if rank < cut2 else "test")


def generate(spec: DatasetSpec, progress: bool = True) -> dict[str, Any]:
    """Render ``spec.n`` labelled images; returns the counts written to meta.json."""
    if spec.modality not in ("rgb", "thermal"):
        raise ValueError(f"--modality must be rgb or thermal (got {spec.modality!r})")
    if spec.n < 1:
        raise ValueError(f"--n must be at least 1 (got {spec.n})")
    out = Path(spec.out)
    for kind in ("images", "labels"):
        for split in SPLITS:
            (out / kind / split).mkdir(parents=True, exist_ok=True)
    root = np.random.SeedSequence([spec.seed, 0xDA7A])
    order = np.random.default_rng(root.spawn(1)[0]).permutation(spec.n)
    counts = {s: {"images": 0, "empty": 0, "boxes": {c: 0 for c in spec.classes}} for s in SPLITS}
    ext = ".jpg" if spec.modality == "rgb" else ".png"
    cams = ("left",) if spec.modality == "rgb" else ("ir_left", "omni")
    written = 0
    scene_index = 0
    bar = tqdm(total=spec.n, desc=f"dataset {spec.modality}", unit="img", disable=not progress)
    while written < spec.n:
        scene_seed = np.random.SeedSequence([spec.seed, scene_index])
        rng = np.random.default_rng(scene_seed)
        raw = _scene(rng, spec.modality, int(scene_seed.generate_state(1)[0]))
        scene_index += 1
        sim = Simulator(scenario_from_dict(raw, "dataset scene"))
        for _ in range(VIEWS_PER_SCENE):
            if written >= spec.n:
                break
            empty = rng.random() < spec.empty_share
            cam, states, blur = _view(rng, sim, raw, empty)
            bundle = sim.render_view({"camera": cam}, states, t=float(rng.uniform(0, 60)),
                                     yaw_rates={"camera": blur})["camera"]
            for cam_name in cams:
                if written >= spec.n:
                    break
                img = bundle.images[cam_name]
                h, w = img.shape[:2]
                lines = _labels(bundle.truth.boxes.get(cam_name, []), spec.classes, w, h)
                split = _split_of(written, spec.n, spec.split, order)
                stem = f"{written:06d}"
                if ext == ".jpg":
                    cv2.imwrite(str(out / "images" / split / f"{stem}.jpg"), img, [cv2.IMWRITE_JPEG_QUALITY, 93])
                else:
                    cv2.imwrite(str(out / "images" / split / f"{stem}.png"), img, [cv2.IMWRITE_PNG_COMPRESSION, 3])
                (out / "labels" / split / f"{stem}.txt").write_text("".join(line + "\n" for line in lines))
                c = counts[split]
                c["images"] += 1
                c["empty"] += not lines
                for line in lines:
                    c["boxes"][spec.classes[int(line.split()[0])]] += 1
                written += 1
                bar.update(1)
    bar.close()
    names = "\n".join(f"  {i}: {n}" for i, n in enumerate(spec.classes))
    (out / "data.yaml").write_text(
        f"# target-tracker synthetic {spec.modality} dataset, seed {spec.seed}\n"
        f"path: {out.resolve()}\ntrain: images/train\nval: images/val\ntest: images/test\n"
        f"nc: {len(spec.classes)}\nnames:\n{names}\n")
    meta = {"generator_version": GENERATOR_VERSION, "modality": spec.modality, "seed": spec.seed, "n": spec.n,
            "split": list(spec.split), "classes": list(spec.classes), "scenes": scene_index,
            "views_per_scene": VIEWS_PER_SCENE, "min_visible_fraction": MIN_VISIBLE_FRACTION,
            "min_box_px": MIN_BOX_PX, "counts": counts}
    (out / "meta.json").write_text(json.dumps(meta, indent=2) + "\n")
    return meta
