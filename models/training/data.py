"""YOLO-layout dataset reading, letterboxing into RAM, augmentation and batching.

Every image is letterboxed once with :func:`perception.detectors.letterbox.letterbox` (the same function
inference uses) and kept in RAM as uint8 BGR at the model's input size. Augmentations act on that canvas:
a random scale/translate (the pad border stays grey 114, so a shrunk image looks like a letterboxed smaller
one), horizontal flip and HSV/brightness/contrast jitter. All randomness comes from a numpy Generator
seeded per epoch, so a seed fixes the data order and the augmentations.
"""

from __future__ import annotations

import json
import re
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from perception.detectors.letterbox import PAD_VALUE, letterbox, letterbox_boxes

IMG_EXTS = (".jpg", ".jpeg", ".png", ".bmp")


class DatasetError(RuntimeError):
    """A dataset folder is missing, empty or malformed."""


def read_class_names(root: Path) -> list[str]:
    """Class names from ``root/data.yaml`` (``names:`` as a mapping or a list), without a YAML dependency."""
    path = Path(root) / "data.yaml"
    if not path.is_file():
        raise DatasetError(f"no data.yaml in dataset folder {root} (expected a YOLO layout: data.yaml, images/, "
                           f"labels/)")
    text = path.read_text()
    names: dict[int, str] = {}
    m = re.search(r"^names:\s*\[(.*?)\]", text, re.M)
    if m:
        items = [s.strip().strip("'\"") for s in m.group(1).split(",") if s.strip()]
        return items
    in_names = False
    for line in text.splitlines():
        if re.match(r"^names:\s*$", line):
            in_names = True
            continue
        if in_names:
            mm = re.match(r"^\s+(\d+)\s*:\s*(.+?)\s*$", line)
            if mm:
                names[int(mm.group(1))] = mm.group(2).strip("'\"")
            elif line.strip() and not line.startswith(" "):
                break
    if not names:
        raise DatasetError(f"{path} has no class names (names:)")
    return [names[i] for i in sorted(names)]


def read_meta(root: Path) -> dict:
    path = Path(root) / "meta.json"
    return json.loads(path.read_text()) if path.is_file() else {}


def read_labels(path: Path, w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """YOLO label file -> classes (M,) int and xyxy boxes (M, 4) in original pixels."""
    if not path.is_file():
        return np.zeros(0, np.int64), np.zeros((0, 4), np.float32)
    rows = [r.split() for r in path.read_text().splitlines() if r.strip()]
    if not rows:
        return np.zeros(0, np.int64), np.zeros((0, 4), np.float32)
    a = np.asarray(rows, dtype=np.float64).reshape(-1, 5)
    cx, cy, bw, bh = a[:, 1] * w, a[:, 2] * h, a[:, 3] * w, a[:, 4] * h
    boxes = np.stack([cx - bw / 2, cy - bh / 2, cx + bw / 2, cy + bh / 2], 1).astype(np.float32)
    return a[:, 0].astype(np.int64), boxes


@dataclass
class Split:
    """Letterboxed images (N, H, W, 3) uint8 and per-image labels in input pixels (xyxy)."""

    images: np.ndarray
    classes: list[np.ndarray]
    boxes: list[np.ndarray]  # input pixels, xyxy
    content: np.ndarray  # (N, 4) x1, y1, x2, y2 of the image content inside the canvas (the rest is padding)
    files: list[str] = field(default_factory=list)
    orig_boxes: list[np.ndarray] = field(default_factory=list)  # original pixels, xyxy

    def __len__(self) -> int:
        return len(self.images)

    @property
    def n_boxes(self) -> int:
        return int(sum(len(c) for c in self.classes))


def list_images(root: Path, split: str) -> list[Path]:
    d = Path(root) / "images" / split
    if not d.is_dir():
        return []
    return sorted(p for p in d.iterdir() if p.suffix.lower() in IMG_EXTS)


def load_split(root: Path, split: str, imgsz: tuple[int, int], threads: int = 2, progress: bool = True) -> Split:
    """Read and letterbox every image of ``root/images/split`` with its labels."""
    root = Path(root)
    files = list_images(root, split)
    if not files:
        raise DatasetError(f"no images in {root / 'images' / split} (dataset missing or empty)")
    h, w = imgsz
    images = np.empty((len(files), h, w, 3), np.uint8)
    classes: list[np.ndarray] = [np.zeros(0, np.int64)] * len(files)
    boxes: list[np.ndarray] = [np.zeros((0, 4), np.float32)] * len(files)
    orig: list[np.ndarray] = [np.zeros((0, 4), np.float32)] * len(files)
    content = np.zeros((len(files), 4), np.float32)

    def work(i: int) -> None:
        img = cv2.imread(str(files[i]), cv2.IMREAD_COLOR)
        if img is None:
            raise DatasetError(f"cannot read image {files[i]}")
        oh, ow = img.shape[:2]
        lb, t = letterbox(img, imgsz)
        images[i] = lb
        cls, b = read_labels(root / "labels" / split / (files[i].stem + ".txt"), ow, oh)
        classes[i] = cls
        orig[i] = b
        boxes[i] = letterbox_boxes(b, t).astype(np.float32)
        content[i] = (t.pad_x, t.pad_y, t.pad_x + ow * t.scale, t.pad_y + oh * t.scale)

    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(files), desc=f"load {root.name}/{split}", unit="img", leave=False)
    with ThreadPoolExecutor(max(1, threads)) as ex:
        for _ in ex.map(work, range(len(files))):
            if bar is not None:
                bar.update(1)
    if bar is not None:
        bar.close()
    return Split(images, classes, boxes, content, [str(f) for f in files], orig)


@dataclass(frozen=True)
class AugConfig:
    hsv_h: float = 0.015  # fraction of the hue circle
    hsv_s: float = 0.6
    hsv_v: float = 0.35
    contrast: float = 0.25
    fliplr: float = 0.5
    flipud_ring: float = 0.5  # up-down flips, only for 360-degree ring images (black corners): people lie radially
    scale: tuple[float, float] = (0.7, 1.4)
    translate: float = 0.1  # fraction of the canvas size
    noise: float = 4.0  # max std of additive Gaussian noise in grey levels
    min_area_frac: float = 0.35  # a box cropped to less of its area than this is dropped
    min_side_px: float = 3.0


def _hsv_jitter(img: np.ndarray, rng: np.random.Generator, cfg: AugConfig) -> np.ndarray:
    r = rng.uniform(-1, 1, 3) * np.array([cfg.hsv_h, cfg.hsv_s, cfg.hsv_v]) + 1
    hue, sat, val = cv2.split(cv2.cvtColor(img, cv2.COLOR_BGR2HSV))
    x = np.arange(256, dtype=np.float32)
    lut_hue = ((x * r[0]) % 180).astype(np.uint8)
    lut_sat = np.clip(x * r[1], 0, 255).astype(np.uint8)
    lut_val = np.clip(x * r[2], 0, 255).astype(np.uint8)
    hsv = cv2.merge((cv2.LUT(hue, lut_hue), cv2.LUT(sat, lut_sat), cv2.LUT(val, lut_val)))
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)


def is_ring(img: np.ndarray, content: np.ndarray) -> bool:
    """A 360-degree ring image (omnidirectional camera): the four corners of the content are black."""
    x1, y1, x2, y2 = (int(round(v)) for v in content)
    corners = img[[y1 + 1, y1 + 1, y2 - 2, y2 - 2], [x1 + 1, x2 - 2, x1 + 1, x2 - 2]]
    return bool(corners.max() <= 3)


def augment(img: np.ndarray, cls: np.ndarray, boxes: np.ndarray, content: np.ndarray,
            rng: np.random.Generator, cfg: AugConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One augmented copy of a letterboxed image and its input-pixel boxes."""
    h, w = img.shape[:2]
    boxes = boxes.copy()
    # photometric (before geometry so the grey padding stays 114)
    grey = bool(np.all(img[..., 0] == img[..., 1]))  # thermal: keep it grey
    out = img
    if grey:
        out = img.astype(np.float32)
        a = 1 + rng.uniform(-cfg.contrast, cfg.contrast)
        b = rng.uniform(-cfg.hsv_v, cfg.hsv_v) * 80
        out = np.clip((out - 128) * a + 128 + b, 0, 255).astype(np.uint8)
    else:
        out = _hsv_jitter(img, rng, cfg)
        a = 1 + rng.uniform(-cfg.contrast, cfg.contrast)
        out = cv2.convertScaleAbs(out, alpha=a, beta=128 * (1 - a))
    if cfg.noise > 0 and rng.random() < 0.3:
        n = rng.normal(0, rng.uniform(0, cfg.noise), out.shape[:2]).astype(np.float32)
        out = np.clip(out.astype(np.float32) + n[..., None], 0, 255).astype(np.uint8)
    # restore the padding so it is exactly what inference sees
    x1, y1, x2, y2 = (int(round(v)) for v in content)
    canvas = np.full_like(out, PAD_VALUE)
    canvas[y1:y2, x1:x2] = out[y1:y2, x1:x2]
    out = canvas
    # geometric: flip, scale about the centre, translate
    flip = rng.random() < cfg.fliplr
    flipud = rng.random() < cfg.flipud_ring and is_ring(img, content)
    s = float(np.exp(rng.uniform(np.log(cfg.scale[0]), np.log(cfg.scale[1]))))
    tx = rng.uniform(-cfg.translate, cfg.translate) * w
    ty = rng.uniform(-cfg.translate, cfg.translate) * h
    sx = -s if flip else s
    sy = -s if flipud else s
    m = np.array([[sx, 0, w / 2 - sx * w / 2 + tx], [0, sy, h / 2 - sy * h / 2 + ty]], np.float32)
    out = cv2.warpAffine(out, m, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=(PAD_VALUE,) * 3)

    def tf(b: np.ndarray) -> np.ndarray:
        xs = b[:, [0, 2]] * m[0, 0] + m[0, 2]
        ys = b[:, [1, 3]] * m[1, 1] + m[1, 2]
        return np.stack([xs.min(1), ys.min(1), xs.max(1), ys.max(1)], 1)

    area_region = tf(np.asarray(content, np.float32).reshape(1, 4))[0]
    region = np.array([max(0, area_region[0]), max(0, area_region[1]), min(w, area_region[2]),
                       min(h, area_region[3])], np.float32)
    if len(boxes):
        nb = tf(boxes)
        area0 = (nb[:, 2] - nb[:, 0]) * (nb[:, 3] - nb[:, 1])
        nb[:, [0, 2]] = nb[:, [0, 2]].clip(region[0], region[2])
        nb[:, [1, 3]] = nb[:, [1, 3]].clip(region[1], region[3])
        bw, bh = nb[:, 2] - nb[:, 0], nb[:, 3] - nb[:, 1]
        keep = (bw >= cfg.min_side_px) & (bh >= cfg.min_side_px) & (bw * bh >= cfg.min_area_frac * area0)
        return out, cls[keep], nb[keep].astype(np.float32)
    return out, cls, boxes.reshape(0, 4)


def to_tensor_batch(imgs: list[np.ndarray]) -> np.ndarray:
    """BGR uint8 HWC images -> (B, 3, H, W) float32 RGB in [0, 1] (what ``to_input_tensor`` does per image)."""
    a = np.stack(imgs)[..., ::-1].transpose(0, 3, 1, 2)
    return np.ascontiguousarray(a, dtype=np.float32) * np.float32(1 / 255)


def targets_of(classes: list[np.ndarray], boxes: list[np.ndarray]) -> np.ndarray:
    """(M, 6): image index in batch, class, x1, y1, x2, y2."""
    rows = [np.concatenate([np.full((len(c), 1), i, np.float32), c.reshape(-1, 1).astype(np.float32),
                            b.reshape(-1, 4)], 1) for i, (c, b) in enumerate(zip(classes, boxes, strict=True))]
    return np.concatenate(rows, 0) if rows else np.zeros((0, 6), np.float32)


def iterate_batches(split: Split, batch: int, seed: int, epoch: int, cfg: AugConfig | None,
                    drop_last: bool = True):
    """Yield (images (B,3,H,W) float32, targets (M,6)) for one epoch; order and augmentation fixed by seed+epoch."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, epoch, 0xB47C]))
    n = len(split)
    order = rng.permutation(n) if cfg is not None else np.arange(n)
    stop = (n // batch) * batch if drop_last and n >= batch else n
    for s in range(0, stop, batch):
        idx = order[s:s + batch]
        imgs, cls, bxs = [], [], []
        for i in idx:
            if cfg is None:
                im, c, b = split.images[i], split.classes[i], split.boxes[i]
            else:
                im, c, b = augment(split.images[i], split.classes[i], split.boxes[i], split.content[i], rng, cfg)
            imgs.append(im)
            cls.append(c)
            bxs.append(b)
        yield to_tensor_batch(imgs), targets_of(cls, bxs)
