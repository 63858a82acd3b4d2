"""Train an LBP cascade of boosted classifiers (the Haider thesis's detector) on a YOLO-layout dataset.

    python -m models.training.train_cascade --data runs/datasets/rgb_cascade --out models/person_lbp_cascade.xml

Positives are the class's boxes (default ``person``), widened or heightened about their centre to
the window's aspect ratio (never stretched), cut out (replicating the border where a box leaves
the image), resized to the window and also mirrored. Negatives are windows of the same images whose
IoU with every box of the class is below ``--neg-iou`` (0.3): other objects, including the robots,
are negatives too.

Two backends write the same XML format, read by ``cv2.CascadeClassifier`` and the ``cascade``
detector plugin:

- ``opencv``: ``opencv_createsamples`` and ``opencv_traincascade -featureType LBP``. OpenCV 4 dropped
  both apps: they come with OpenCV 3.x packages (``apt-get install libopencv-dev`` on Debian 10 or
  Ubuntu 18.04), not with Debian 12's OpenCV 4.6. Negatives go to the tool as images with the
  class's boxes painted over in the image's median grey.
- ``python`` (:mod:`models.training.lbp_cascade`): the same algorithm in numpy, deterministic given
  ``--seed`` (negatives are mined by cv2's single-threaded detector, results sorted).
``auto`` (default) takes ``opencv`` when both tools are on PATH.

``--time-limit-min`` stops training (python: between weak classifiers or images while mining; opencv:
the tool is killed) and keeps the stages finished so far: the python backend writes the cascade
after every stage, and ``--resume`` trains on from it; the tool saves ``stageN.xml`` files, and a
re-run on the same ``-data`` folder with ``-numStages`` set to the number of finished stages
assembles them into ``cascade.xml``. This module never imports torch.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np

from models.training.data import DatasetError, list_images, read_class_names, read_labels
from models.training.lbp_cascade import (
    Cascade,
    all_codes,
    feature_rects,
    integrals,
    load_check,
    train_stage,
    window_count,
)
from perception.detection_metrics import box_iou

TOOLS = ("opencv_createsamples", "opencv_traincascade")
INSTALL_HINT = ("`apt-get install libopencv-dev` provides them where the distribution's OpenCV is 3.x (Debian 10, "
                "Ubuntu 18.04); OpenCV 4 dropped them from its apps, so Debian 12's libopencv-dev (OpenCV 4.6) "
                "does not. Or use --backend python: the same LBP cascade training in numpy.")
SCAN_SCALE = 1.2  # scale step when mining hard negatives


class ToolMissing(RuntimeError):
    """opencv_createsamples or opencv_traincascade is not on PATH."""


class TrainError(ValueError):
    """Bad arguments or a dataset the cascade cannot be trained from."""


def check_tools(names: Sequence[str] = TOOLS, path: str | None = None) -> dict[str, str]:
    """The full path of each tool; ToolMissing naming every missing one and how to get it otherwise."""
    found = {n: shutil.which(n, path=path) for n in names}
    missing = [n for n, p in found.items() if p is None]
    if missing:
        raise ToolMissing(f"{' and '.join(missing)} not found on PATH. {INSTALL_HINT}")
    return {n: str(p) for n, p in found.items()}


# -- samples ------------------------------------------------------------------------------------------------------
@dataclass
class Samples:
    positives: np.ndarray  # (P, H, W) uint8, in a fixed order (each crop followed by its mirror when flipped)
    images: list[Path]  # every image of the split, sorted
    boxes: list[np.ndarray]  # per image, the class's boxes (xyxy pixels): no negative may overlap them
    n_boxes: int = 0


def window_box(box: Sequence[float], aspect: float) -> tuple[float, float, float, float]:
    """The box grown about its centre to height / width = ``aspect`` (x, y, w, h)."""
    x1, y1, x2, y2 = (float(v) for v in box)
    w, h = max(x2 - x1, 1.0), max(y2 - y1, 1.0)
    if h / w < aspect:
        h = w * aspect
    else:
        w = h / aspect
    cx, cy = (x1 + x2) / 2, (y1 + y2) / 2
    return cx - w / 2, cy - h / 2, w, h


def crop(grey: np.ndarray, rect: Sequence[float], window: tuple[int, int]) -> np.ndarray:
    """``rect`` (x, y, w, h) of ``grey`` resized to ``window`` (W, H); borders replicated outside the image."""
    x, y, w, h = (int(round(v)) for v in rect)
    pad = max(0, -x, -y, x + w - grey.shape[1], y + h - grey.shape[0])
    if pad:
        grey = cv2.copyMakeBorder(grey, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
        x, y = x + pad, y + pad
    patch = grey[y:y + h, x:x + w]
    interp = cv2.INTER_AREA if w >= window[0] else cv2.INTER_LINEAR
    return cv2.resize(patch, window, interpolation=interp)


def read_grey(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise TrainError(f"cannot read the image {path}")
    return img


def collect(data: Path, split: str, class_name: str, window: tuple[int, int], min_height: int = 0,
            flip: bool = True, max_images: int | None = None, progress: bool = True) -> Samples:
    """Positive crops and the per-image boxes of ``class_name`` from ``data``'s ``split``."""
    from tqdm import tqdm

    names = read_class_names(data)
    if class_name not in names:
        raise TrainError(f"class {class_name!r} is not in {data / 'data.yaml'} (classes: {', '.join(names)})")
    cls = names.index(class_name)
    images = list_images(data, split)[:max_images]
    if not images:
        raise TrainError(f"no images in {data / 'images' / split}")
    aspect = window[1] / window[0]
    pos, all_boxes = [], []
    n_boxes = 0
    for path in tqdm(images, desc="positives", unit="img", disable=not progress, file=sys.stderr):
        grey = read_grey(path)
        classes, boxes = read_labels(data / "labels" / split / f"{path.stem}.txt", grey.shape[1], grey.shape[0])
        mine = boxes[classes == cls].astype(np.float64)
        all_boxes.append(mine)
        for b in mine:
            n_boxes += 1
            if b[3] - b[1] < min_height:
                continue
            c = crop(grey, window_box(b, aspect), window)
            pos.append(c)
            if flip:
                pos.append(np.ascontiguousarray(c[:, ::-1]))
    if not pos:
        raise TrainError(f"no {class_name!r} boxes of at least {min_height} px in {data / 'labels' / split}")
    return Samples(np.stack(pos), images, all_boxes, n_boxes)


class NegativeSource:
    """Negative windows from the dataset's images, cycling through them in a seeded order.

    Before the first stage the windows are random (log-uniform scale, uniform position); after it,
    they are the windows cv2's detector accepts with the cascade so far (hard negatives), then
    checked against this module's own evaluation of the cascade.
    """

    def __init__(self, samples: Samples, window: tuple[int, int], seed: int, neg_iou: float = 0.3,
                 per_image: int = 30) -> None:
        self.samples, self.window, self.neg_iou, self.per_image = samples, window, neg_iou, per_image
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 0x4E47]))
        self.order = self.rng.permutation(len(samples.images))
        self.cursor = 0
        self.windows_tried = 0
        self.windows_accepted = 0.0

    def _free(self, rects: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        if not len(boxes) or not len(rects):
            return np.ones(len(rects), bool)
        xyxy = np.column_stack([rects[:, 0], rects[:, 1], rects[:, 0] + rects[:, 2], rects[:, 1] + rects[:, 3]])
        return box_iou(xyxy, boxes).max(1) < self.neg_iou

    def _random_rects(self, hw: tuple[int, int], n: int) -> np.ndarray:
        h, w = hw
        top = min(w / self.window[0], h / self.window[1])
        scale = np.exp(self.rng.uniform(0.0, math.log(max(top, 1.0)), n))
        ww, hh = self.window[0] * scale, self.window[1] * scale
        x = self.rng.uniform(0, 1, n) * (w - ww)
        y = self.rng.uniform(0, 1, n) * (h - hh)
        return np.column_stack([x, y, ww, hh])

    def take(self, n: int, cascade: Cascade, xml_path: Path, max_images: int | None = None,
             deadline: float | None = None) -> np.ndarray:
        """``n`` negative windows (N, H, W) uint8 the cascade accepts; fewer when the images (or the time) run out."""
        clf = load_check(str(xml_path)) if cascade.stages else None
        out: list[np.ndarray] = []
        budget = max_images if max_images is not None else 2 * len(self.order)  # at most two passes
        for _ in range(budget):
            if len(out) >= n or (deadline is not None and time.monotonic() > deadline):
                break
            i = int(self.order[self.cursor % len(self.order)])
            self.cursor += 1
            grey = read_grey(self.samples.images[i])
            boxes = self.samples.boxes[i]
            n_hits = 0
            if clf is None:
                rects = self._random_rects(grey.shape, self.per_image * 4)
                rects = rects[self._free(rects, boxes)][:self.per_image]
                self.windows_tried += len(rects)
            else:
                found = clf.detectMultiScale(grey, scaleFactor=SCAN_SCALE, minNeighbors=0, minSize=self.window)
                found = np.asarray(found, np.float64).reshape(-1, 4)
                found = found[np.lexsort((found[:, 1], found[:, 0], found[:, 2]))]
                self.windows_tried += window_count(grey.shape, self.window, SCAN_SCALE)
                found = found[self._free(found, boxes)]
                n_hits = len(found)
                if len(found) > self.per_image:
                    found = found[np.sort(self.rng.choice(len(found), self.per_image, replace=False))]
                rects = found
            if not len(rects):
                continue
            crops = np.stack([crop(grey, r, self.window) for r in rects])
            if cascade.stages:  # cv2 saw the scaled image, these are resized crops: keep the ones still accepted
                n_taken = len(crops)
                crops = crops[cascade.accept(integrals(crops))]
                self.windows_accepted += n_hits * len(crops) / n_taken
            else:
                self.windows_accepted += len(crops)
            out.extend(crops[: n - len(out)])
        return np.stack(out) if out else np.zeros((0, self.window[1], self.window[0]), np.uint8)

    @property
    def acceptance(self) -> float:
        return self.windows_accepted / self.windows_tried if self.windows_tried else 1.0


# -- python backend -----------------------------------------------------------------------------------------------
@dataclass
class TrainConfig:
    window: tuple[int, int] = (16, 40)  # W, H
    num_stages: int = 14
    min_hit_rate: float = 0.995
    max_false_alarm: float = 0.5
    max_weak: int = 100
    weight_trim: float = 0.95
    num_pos: int | None = None  # default: what the pool allows for num_stages stages (as the tool advises)
    num_neg: int | None = None  # default: num_pos
    neg_iou: float = 0.3
    seed: int = 0
    time_limit_s: float = 40 * 60.0


@dataclass
class TrainReport:
    backend: str
    stages: list[dict] = field(default_factory=list)
    seconds: float = 0.0
    stopped: str = ""
    positives_pool: int = 0
    boxes: int = 0
    num_pos: int = 0
    num_neg: int = 0
    out: str = ""


def default_num_pos(pool: int, cfg: TrainConfig) -> int:
    """The tool's rule: numPos <= pool / (1 + (numStages - 1) (1 - minHitRate)), less a small margin."""
    return max(1, int(0.98 * pool / (1.0 + (cfg.num_stages - 1) * (1.0 - cfg.min_hit_rate))))


def _comment(cfg: TrainConfig, report: TrainReport, data: Path, class_name: str) -> str:
    lines = [f"LBP cascade for {class_name!r}, {cfg.window[0]}x{cfg.window[1]} window, trained by "
             f"models/training/train_cascade.py ({report.backend} backend) on {data}",
             f"boost GAB, stumps, minHitRate {cfg.min_hit_rate}, maxFalseAlarm {cfg.max_false_alarm}, "
             f"weightTrim {cfg.weight_trim}, numPos {report.num_pos}, numNeg {report.num_neg}, seed {cfg.seed}",
             f"{len(report.stages)} stages in {report.seconds:.0f} s"
             + (f"; stopped: {report.stopped}" if report.stopped else "")]
    for i, s in enumerate(report.stages):
        if "weak" not in s:
            continue
        lines.append(f"stage {i}: {s['weak']} weak, HR {s['hit_rate']:.4f}, FA {s['false_alarm']:.4f}, "
                     f"negatives acceptance {s['acceptance']:.2e}, {s['seconds']:.0f} s")
    return "\n".join(lines)


def train_python(samples: Samples, cfg: TrainConfig, out: Path, work: Path, data: Path, class_name: str,
                 progress: bool = True, resume: Cascade | None = None,
                 earlier: list[dict] | None = None) -> TrainReport:
    """Stage by stage; the cascade is written to ``out`` after every finished stage.

    ``resume``: a cascade whose stages are kept and trained on from (``earlier``: their report rows).
    """
    from tqdm import tqdm

    t_start = time.monotonic()
    w, h = cfg.window
    cascade = Cascade(w, h, feature_rects(w, h), params={
        "min_hit_rate": cfg.min_hit_rate, "max_false_alarm": cfg.max_false_alarm,
        "weight_trim": cfg.weight_trim, "max_weak": cfg.max_weak})
    if resume is not None:
        if (resume.width, resume.height) != cfg.window:
            raise TrainError(f"cannot resume a {resume.width}x{resume.height} cascade with a {w}x{h} window")
        cascade.stages = list(resume.stages)
    pool = samples.positives
    num_pos = cfg.num_pos or default_num_pos(len(pool), cfg)
    num_neg = cfg.num_neg or num_pos
    report = TrainReport("python", stages=list(earlier or [{}] * len(cascade.stages)),
                         positives_pool=len(pool), boxes=samples.n_boxes, num_pos=num_pos, num_neg=num_neg,
                         out=str(out))
    spent = sum(s.get("seconds", 0.0) for s in report.stages)  # earlier runs' training time
    # at most ~1/100 of a stage's negatives from one image: diverse, yet few full-image scans per stage
    per_image = max(4, math.ceil(num_neg / 100))
    negs = NegativeSource(samples, cfg.window, cfg.seed, cfg.neg_iou, per_image=per_image)
    leaf_fa = cfg.max_false_alarm ** cfg.num_stages
    partial = work / "partial.xml"
    work.mkdir(parents=True, exist_ok=True)
    bar = tqdm(total=cfg.num_stages, initial=len(cascade.stages), desc="stages", unit="stage",
               disable=not progress, file=sys.stderr)
    say = bar.write if progress else (lambda s: None)
    for stage_i in range(len(cascade.stages), cfg.num_stages):
        t0 = time.monotonic()
        if t0 - t_start > cfg.time_limit_s:
            report.stopped = f"time limit ({cfg.time_limit_s / 60:.0f} min) before stage {stage_i}"
            break
        alive = cascade.accept(integrals(pool)) if cascade.stages else np.ones(len(pool), bool)
        pos = pool[alive][:num_pos]
        if len(pos) < num_pos:
            report.stopped = f"only {len(pos)} positives pass the cascade (need {num_pos})"
            break
        negs.windows_tried, negs.windows_accepted = 0, 0.0
        neg = negs.take(num_neg, cascade, partial, deadline=t_start + cfg.time_limit_s)
        acceptance = negs.acceptance
        if len(neg) < num_neg and time.monotonic() - t_start > cfg.time_limit_s:
            report.stopped = f"time limit ({cfg.time_limit_s / 60:.0f} min) while mining negatives for stage {stage_i}"
            break
        if len(neg) < num_neg:
            report.stopped = f"the images gave only {len(neg)} of {num_neg} negatives for stage {stage_i}"
            break
        if acceptance < leaf_fa:
            report.stopped = f"required leaf false alarm rate {leaf_fa:.2e} reached ({acceptance:.2e})"
            break
        codes = all_codes(np.concatenate([pos, neg]))
        y = np.concatenate([np.ones(len(pos)), -np.ones(len(neg))])

        def on_weak(k: int, hr: float, fa: float, stage_i=stage_i) -> None:
            bar.set_postfix_str(f"stage {stage_i} weak {k} HR {hr:.3f} FA {fa:.3f}")
            if time.monotonic() - t_start > cfg.time_limit_s:
                raise TimeoutError

        try:
            stage, st = train_stage(codes, y, cfg.min_hit_rate, cfg.max_false_alarm, cfg.max_weak,
                                    cfg.weight_trim, on_weak)
        except TimeoutError:
            report.stopped = f"time limit ({cfg.time_limit_s / 60:.0f} min) inside stage {stage_i}"
            break
        cascade.stages.append(stage)
        secs = time.monotonic() - t0
        report.stages.append({"weak": st.weak, "hit_rate": st.hit_rate, "false_alarm": st.false_alarm,
                              "acceptance": acceptance, "seconds": secs})
        report.seconds = spent + time.monotonic() - t_start
        say(f"stage {stage_i}: {st.weak} weak, HR {st.hit_rate:.4f}, FA {st.false_alarm:.4f}, negatives "
            f"acceptance {acceptance:.2e}, {secs:.0f} s")
        partial.write_text(cascade.to_xml())
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(cascade.to_xml(_comment(cfg, report, data, class_name)))
        bar.update(1)
    bar.close()
    report.seconds = spent + time.monotonic() - t_start
    if not cascade.stages:
        raise TrainError(f"no stage was trained: {report.stopped or 'unknown reason'}")
    out.write_text(cascade.to_xml(_comment(cfg, report, data, class_name)))
    return report


# -- opencv backend -----------------------------------------------------------------------------------------------
def _write_tool_inputs(samples: Samples, work: Path) -> tuple[Path, Path]:
    """Positive crops with an info file, and negative images with the class's boxes painted over."""
    pos_dir, neg_dir = work / "pos", work / "neg"
    for d in (pos_dir, neg_dir):
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
    h, w = samples.positives.shape[1:]
    info = []
    for i, p in enumerate(samples.positives):
        cv2.imwrite(str(pos_dir / f"{i:06d}.png"), p)
        info.append(f"pos/{i:06d}.png 1 0 0 {w} {h}")
    (work / "positives.txt").write_text("\n".join(info) + "\n")
    bg = []
    for i, (path, boxes) in enumerate(zip(samples.images, samples.boxes, strict=True)):
        grey = read_grey(path)
        fill = int(np.median(grey))
        for x1, y1, x2, y2 in boxes:
            mx, my = 0.1 * (x2 - x1), 0.1 * (y2 - y1)
            cv2.rectangle(grey, (int(x1 - mx), int(y1 - my)), (int(x2 + mx), int(y2 + my)), fill, -1)
        cv2.imwrite(str(neg_dir / f"{i:06d}.png"), grey)
        bg.append(str((neg_dir / f"{i:06d}.png").resolve()))
    (work / "negatives.txt").write_text("\n".join(bg) + "\n")
    return work / "positives.txt", work / "negatives.txt"


def _feed(log_path: Path, pos: int, on_line) -> int:
    """Pass the complete lines written to ``log_path`` since byte ``pos`` to ``on_line``; the new position."""
    with log_path.open("rb") as f:
        f.seek(pos)
        data = f.read()
    done = data.rfind(b"\n") + 1
    for line in data[:done].decode(errors="replace").splitlines():
        on_line(line)
    return pos + done


def run_tool(cmd: list[str], cwd: Path, log_path: Path, deadline: float | None = None,
             on_line=lambda line: None) -> tuple[int, bool]:
    """Run ``cmd`` with its output appended to ``log_path``, each new line passed to ``on_line``.

    Killed when ``time.monotonic()`` passes ``deadline``. Returns (exit code, killed).
    """
    log_path.parent.mkdir(parents=True, exist_ok=True)
    pos = log_path.stat().st_size if log_path.exists() else 0
    with log_path.open("ab") as log:
        proc = subprocess.Popen(cmd, cwd=cwd, stdout=log, stderr=subprocess.STDOUT)
    killed = False
    while proc.poll() is None:
        time.sleep(0.2)
        pos = _feed(log_path, pos, on_line)
        if deadline is not None and time.monotonic() > deadline:
            proc.kill()
            proc.wait()
            killed = True
    with log_path.open("ab") as log:  # a last line without its newline
        log.write(b"\n")
    _feed(log_path, pos, on_line)
    return proc.returncode, killed


def train_opencv(samples: Samples, cfg: TrainConfig, out: Path, work: Path, tools: dict[str, str],
                 progress: bool = True) -> TrainReport:
    """opencv_createsamples, then opencv_traincascade -featureType LBP, killed at the time limit."""
    from tqdm import tqdm

    t_start = time.monotonic()
    w, h = cfg.window
    pool = len(samples.positives)
    num_pos = cfg.num_pos or default_num_pos(pool, cfg)
    num_neg = cfg.num_neg or num_pos
    report = TrainReport("opencv", positives_pool=pool, boxes=samples.n_boxes, num_pos=num_pos, num_neg=num_neg,
                         out=str(out))
    info, bg = _write_tool_inputs(samples, work)
    log = work / "tools.log"
    log.write_text("")
    rc, _ = run_tool([tools["opencv_createsamples"], "-info", info.name, "-vec", "positives.vec", "-num",
                      str(pool), "-w", str(w), "-h", str(h)], work, log)
    if rc != 0:
        raise TrainError(f"opencv_createsamples failed (exit {rc}); see {work / 'tools.log'}")
    data_dir = work / "cascade"
    shutil.rmtree(data_dir, ignore_errors=True)
    data_dir.mkdir()
    bar = tqdm(total=cfg.num_stages, desc="stages", unit="stage", disable=not progress, file=sys.stderr)
    stage_re = re.compile(r"TRAINING (\d+)-stage")

    def on_line(line: str) -> None:
        m = stage_re.search(line)
        if m:
            bar.n = int(m.group(1))
            bar.refresh()

    def traincascade(num_stages: int, deadline: float | None) -> tuple[int, bool]:
        return run_tool([tools["opencv_traincascade"], "-data", str(data_dir), "-vec", "positives.vec",
                          "-bg", bg.name, "-numPos", str(num_pos), "-numNeg", str(num_neg),
                          "-numStages", str(num_stages), "-w", str(w), "-h", str(h), "-featureType", "LBP",
                          "-minHitRate", str(cfg.min_hit_rate), "-maxFalseAlarmRate", str(cfg.max_false_alarm),
                          "-weightTrimRate", str(cfg.weight_trim), "-maxDepth", "1",
                          "-maxWeakCount", str(cfg.max_weak), "-numThreads", "1"], work, log, deadline, on_line)

    rc, killed = traincascade(cfg.num_stages, t_start + cfg.time_limit_s)
    done = len(list(data_dir.glob("stage*.xml")))
    if killed:
        report.stopped = f"time limit ({cfg.time_limit_s / 60:.0f} min) after {done} stages"
        if done == 0:
            raise TrainError("the time limit passed before opencv_traincascade finished a stage")
        rc, _ = traincascade(done, None)  # assembles cascade.xml from the saved stages
    bar.close()
    if rc != 0 or not (data_dir / "cascade.xml").is_file():
        raise TrainError(f"opencv_traincascade failed (exit {rc}); see {work / 'tools.log'}")
    out.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(data_dir / "cascade.xml", out)
    report.stages = [{"stage": i} for i in range(done or cfg.num_stages)]
    report.seconds = time.monotonic() - t_start
    return report


# -- command line -------------------------------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser.add_argument("--data", type=Path, required=True, metavar="DIR", help="YOLO-layout dataset (data.yaml)")
    parser.add_argument("--split", default="train", help="split to train on (default train)")
    parser.add_argument("--out", type=Path, default=Path("models/person_lbp_cascade.xml"), metavar="XML")
    parser.add_argument("--class", dest="class_name", default="person", metavar="NAME",
                        help="class to detect (default person); every other object is background")
    parser.add_argument("--width", type=int, default=16, help="window width in pixels (default 16)")
    parser.add_argument("--height", type=int, default=40, help="window height in pixels (default 40)")
    parser.add_argument("--num-stages", type=int, default=14)
    parser.add_argument("--min-hit-rate", type=float, default=0.995)
    parser.add_argument("--max-false-alarm", type=float, default=0.5)
    parser.add_argument("--max-weak", type=int, default=100, help="most weak classifiers in a stage")
    parser.add_argument("--weight-trim", type=float, default=0.95)
    parser.add_argument("--num-pos", type=int, help="positives per stage (default: what the pool allows)")
    parser.add_argument("--num-neg", type=int, help="negatives per stage (default: as many as positives)")
    parser.add_argument("--neg-iou", type=float, default=0.3,
                        help="a negative window's IoU with every box of the class stays below this (default 0.3)")
    parser.add_argument("--min-height", type=int, default=0, help="leave out boxes lower than this (pixels)")
    parser.add_argument("--no-flip", action="store_true", help="no mirrored copies of the positives")
    parser.add_argument("--max-images", type=int, help="read only the first N images of the split")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--time-limit-min", type=float, default=40.0,
                        help="stop here and keep the stages finished so far (default 40)")
    parser.add_argument("--backend", choices=("auto", "python", "opencv"), default="auto",
                        help="opencv: opencv_createsamples + opencv_traincascade; python: numpy; auto: opencv when "
                             "both tools are on PATH")
    parser.add_argument("--work", type=Path, default=Path("runs/cascade_work"), metavar="DIR",
                        help="scratch folder (samples, partial cascades, tool logs)")
    parser.add_argument("--resume", action="store_true",
                        help="python backend: keep the stages of the cascade at --out and train on up to --num-stages "
                             "(its stage rows are read from --report when that file exists)")
    parser.add_argument("--report", type=Path, metavar="JSON", help="write the training report here")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    return parser


def _config(args: argparse.Namespace) -> TrainConfig:
    problems = []
    if args.width < 3 or args.height < 3:
        problems.append(f"the window must be at least 3x3 (got {args.width}x{args.height})")
    if args.num_stages < 1:
        problems.append(f"--num-stages must be at least 1 (got {args.num_stages})")
    if not 0 < args.min_hit_rate <= 1:
        problems.append(f"--min-hit-rate must be in (0, 1] (got {args.min_hit_rate})")
    if not 0 < args.max_false_alarm < 1:
        problems.append(f"--max-false-alarm must be in (0, 1) (got {args.max_false_alarm})")
    if not 0 < args.weight_trim <= 1:
        problems.append(f"--weight-trim must be in (0, 1] (got {args.weight_trim})")
    if args.max_weak < 1:
        problems.append(f"--max-weak must be at least 1 (got {args.max_weak})")
    for name in ("num_pos", "num_neg", "max_images"):
        v = getattr(args, name)
        if v is not None and v < 1:
            problems.append(f"--{name.replace('_', '-')} must be at least 1 (got {v})")
    if args.time_limit_min <= 0:
        problems.append(f"--time-limit-min must be positive (got {args.time_limit_min})")
    if problems:
        raise TrainError("; ".join(problems))
    return TrainConfig(window=(args.width, args.height), num_stages=args.num_stages, min_hit_rate=args.min_hit_rate,
                       max_false_alarm=args.max_false_alarm, max_weak=args.max_weak, weight_trim=args.weight_trim,
                       num_pos=args.num_pos, num_neg=args.num_neg, neg_iou=args.neg_iou, seed=args.seed,
                       time_limit_s=args.time_limit_min * 60.0)


def run(args: argparse.Namespace) -> int:
    """Train and write the XML; 0 on success, 2 for bad input or missing tools (one line on stderr)."""
    progress = not args.quiet
    try:
        cfg = _config(args)
        tools: dict[str, str] | None = None
        if args.backend in ("auto", "opencv"):
            try:
                tools = check_tools()
            except ToolMissing as exc:
                if args.backend == "opencv":
                    raise
                if progress:
                    print(f"note: {exc} Training with the python backend.", file=sys.stderr)
        cv2.setNumThreads(1)
        samples = collect(args.data, args.split, args.class_name, cfg.window, args.min_height,
                          flip=not args.no_flip, max_images=args.max_images, progress=progress)
        if tools is not None:
            if args.resume:
                raise TrainError("--resume is for the python backend (opencv_traincascade resumes from its "
                                 "-data folder by itself)")
            report = train_opencv(samples, cfg, args.out, args.work, tools, progress)
        else:
            resume, earlier = None, None
            if args.resume:
                if not args.out.is_file():
                    raise TrainError(f"--resume: no cascade at {args.out} to go on from")
                resume = Cascade.from_xml(str(args.out))
                if args.report and args.report.is_file():
                    earlier = json.loads(args.report.read_text()).get("stages", [])[:len(resume.stages)]
            report = train_python(samples, cfg, args.out, args.work, args.data, args.class_name, progress,
                                  resume, earlier)
        load_check(str(args.out))
    except (TrainError, ToolMissing, DatasetError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    summary = asdict(report)
    if args.report:
        args.report.parent.mkdir(parents=True, exist_ok=True)
        args.report.write_text(json.dumps(summary, indent=1))
    print(f"wrote {args.out}: {len(report.stages)} stages ({report.backend} backend) in {report.seconds:.0f} s "
          f"from {report.boxes} boxes ({report.positives_pool} positive crops), numPos {report.num_pos}, "
          f"numNeg {report.num_neg}" + (f"; stopped: {report.stopped}" if report.stopped else ""))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = add_arguments(argparse.ArgumentParser(prog="python -m models.training.train_cascade",
                                                   description=__doc__.split("\n")[0]))
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
