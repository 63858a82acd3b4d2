"""Detector evaluation on one split of a YOLO-layout dataset: mAP, precision, recall and latency.

    target-tracker detector eval --model models/rgb_detector.onnx --data runs/datasets/rgb_test
    target-tracker detector eval --detector thermal_blob --data runs/datasets/thermal_test --json

Every detection down to a score of 0.001 is collected for AP (mAP@0.5 and mAP@0.5:0.95, COCO
101-point); precision and recall are measured at ``--conf``, the threshold the robot runs at.
Latency is per image: preprocessing, inference and NMS (the ``detect`` call), after one warm-up
image that is not counted. Metrics come from :mod:`perception.detection_metrics`.
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
import time
from collections.abc import Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from app import strict_json
from perception.detection_metrics import ImageDetections, ImageTruth, evaluate
from perception.detectors.base import Detector, DetectorError

AP_CONF = 0.001  # detections are collected down to this score for AP
IMAGE_EXTS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")
AP_MAX_DETECTIONS = 300


class DatasetError(ValueError):
    """The dataset directory, split, data.yaml or a label file is missing or malformed."""


# -- dataset ------------------------------------------------------------------------------------------------------
def _scalar(text: str) -> str:
    text = text.strip()
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    return text


def _strip_comment(line: str) -> str:
    out, quote = [], None
    for ch in line:
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#":
            break
        out.append(ch)
    return "".join(out).rstrip()


def parse_data_yaml(text: str, source: str = "data.yaml") -> tuple[str, ...]:
    """Class names from the simple YAML the dataset generator and ultralytics write.

    Accepts ``names:`` followed by indented ``0: person`` lines (or ``- person`` items), and the
    inline forms ``names: [a, b]`` and ``names: {0: a, 1: b}``.
    """
    lines = [_strip_comment(raw) for raw in text.splitlines()]
    for i, line in enumerate(lines):
        if not line.startswith("names:"):
            continue
        rest = line[len("names:"):].strip()
        if rest:
            try:
                value = ast.literal_eval(rest)
            except (ValueError, SyntaxError):
                inner = rest.strip()
                if inner[:1] in "[{" and inner[-1:] in "]}":
                    parts = [p for p in inner[1:-1].split(",") if p.strip()]
                    if inner[0] == "[":
                        value = [_scalar(p) for p in parts]
                    else:
                        value = {int(k): _scalar(v) for k, _, v in (p.partition(":") for p in parts)}
                else:
                    raise DatasetError(f"{source}: cannot read 'names: {rest}'") from None
            if isinstance(value, dict):
                return _names_from_dict(value, source)
            if isinstance(value, list | tuple) and value:
                return tuple(str(v) for v in value)
            raise DatasetError(f"{source}: 'names' is empty or not a list or mapping")
        keyed: dict[int, str] = {}
        listed: list[str] = []
        for item in lines[i + 1:]:
            if not item.strip():
                continue
            if not item[:1].isspace():
                break
            entry = item.strip()
            if entry.startswith("- "):
                listed.append(_scalar(entry[2:]))
                continue
            key, sep, val = entry.partition(":")
            try:
                keyed[int(key)] = _scalar(val)
            except ValueError:
                raise DatasetError(f"{source}: cannot read the names entry {entry!r} "
                                   f"(expected lines like '  0: person')") from None
            if not sep:
                raise DatasetError(f"{source}: cannot read the names entry {entry!r}")
        if listed:
            return tuple(listed)
        if keyed:
            return _names_from_dict(keyed, source)
        raise DatasetError(f"{source}: 'names:' lists no classes")
    raise DatasetError(f"{source}: no 'names:' entry (expected 'names:' then lines like '  0: person')")


def _names_from_dict(value: dict, source: str) -> tuple[str, ...]:
    try:
        keyed = {int(k): str(v) for k, v in value.items()}
    except (TypeError, ValueError):
        raise DatasetError(f"{source}: 'names' keys must be class ids 0, 1, ...") from None
    if sorted(keyed) != list(range(len(keyed))):
        raise DatasetError(f"{source}: 'names' ids must be 0..{len(keyed) - 1} (got {sorted(keyed)})")
    return tuple(keyed[i] for i in range(len(keyed)))


def read_labels(path: Path, nc: int, width: int, height: int) -> ImageTruth:
    """YOLO ``class cx cy w h`` (normalised) lines -> xyxy pixel boxes; a missing file means no objects."""
    boxes, classes = [], []
    if path.exists():
        for n, line in enumerate(path.read_text().splitlines(), 1):
            parts = line.split()
            if not parts:
                continue
            try:
                c, cx, cy, bw, bh = int(parts[0]), *(float(v) for v in parts[1:5])
                if len(parts) != 5:
                    raise ValueError
            except ValueError:
                raise DatasetError(f"{path}:{n}: expected 'class cx cy w h', got {line.strip()!r}") from None
            if not 0 <= c < nc:
                raise DatasetError(f"{path}:{n}: class {c} is not in data.yaml's names (0..{nc - 1})")
            boxes.append([(cx - bw / 2) * width, (cy - bh / 2) * height, (cx + bw / 2) * width,
                          (cy + bh / 2) * height])
            classes.append(c)
    return ImageTruth(np.array(boxes, dtype=np.float64).reshape(-1, 4), np.array(classes, dtype=np.int64))


def dataset_split(data_dir: str | Path, split: str) -> tuple[tuple[str, ...], list[Path], Path]:
    """Class names, image files and the label folder of ``split``; DatasetError naming what is missing."""
    root = Path(data_dir)
    if not root.is_dir():
        raise DatasetError(f"no dataset directory at {root}")
    yaml_path = root / "data.yaml"
    if not yaml_path.is_file():
        raise DatasetError(f"no data.yaml in {root} (the class names are read from it)")
    names = parse_data_yaml(yaml_path.read_text(), str(yaml_path))
    img_dir = root / "images" / split
    if not img_dir.is_dir():
        have = sorted(p.name for p in (root / "images").iterdir() if p.is_dir()) if (root / "images").is_dir() else []
        raise DatasetError(f"no split {split!r} in {root}: {img_dir} does not exist"
                           + (f" (splits here: {', '.join(have)})" if have else " (no images/ folder)"))
    images = sorted(p for p in img_dir.iterdir() if p.suffix.lower() in IMAGE_EXTS)
    if not images:
        raise DatasetError(f"no images in {img_dir}")
    return names, images, root / "labels" / split


# -- evaluation ---------------------------------------------------------------------------------------------------
@contextmanager
def _scores_down_to(detector: Any, conf: float):
    """Lower a detector's ``conf_threshold`` (and raise its detection cap) for AP, restoring them after."""
    saved = {k: getattr(detector, k) for k in ("conf_threshold", "max_detections") if hasattr(detector, k)}
    try:
        if "conf_threshold" in saved:
            detector.conf_threshold = min(conf, saved["conf_threshold"])
        if "max_detections" in saved:
            detector.max_detections = max(AP_MAX_DETECTIONS, saved["max_detections"])
        yield detector
    finally:
        for k, v in saved.items():
            setattr(detector, k, v)


def _build_detector(detector_or_model_path: Any, detector: str, threads: int,
                    detector_config: dict[str, Any] | None) -> tuple[Detector, str]:
    from perception.detectors.registry import create_detector

    config = dict(detector_config or {})
    if detector_or_model_path is None or isinstance(detector_or_model_path, str | Path):
        if detector == "yolo_onnx":
            if detector_or_model_path is None:
                raise DetectorError("yolo_onnx needs a model: pass --model PATH")
            config.setdefault("threads", threads)
            config.setdefault("conf_threshold", AP_CONF)
            config.setdefault("max_detections", AP_MAX_DETECTIONS)
            det = create_detector(detector, model_path=detector_or_model_path, **config)
            return det, str(detector_or_model_path)
        if detector_or_model_path is not None:
            from perception.detectors.registry import detector_options

            if "model_path" not in detector_options(detector):
                raise DetectorError(f"{detector} takes no model (got {detector_or_model_path}); leave --model out")
            config.setdefault("model_path", detector_or_model_path)
        det = create_detector(detector, **config)
        return det, detector if detector_or_model_path is None else str(detector_or_model_path)
    if not hasattr(detector_or_model_path, "detect"):
        raise DetectorError(f"expected a detector (with detect()) or a model path, got "
                            f"{type(detector_or_model_path).__name__}")
    model = getattr(detector_or_model_path, "model_path", None)
    return detector_or_model_path, str(model) if model is not None else type(detector_or_model_path).__name__


def _groups(data_dir: Path, images: list[Path]) -> dict[str, list[int]]:
    """Image indices by source, from the dataset's ``index.json`` (items with ``id`` and ``source``); {} without."""
    index = data_dir / "index.json"
    if not index.is_file():
        return {}
    try:
        items = json.loads(index.read_text()).get("items", [])
        source = {str(it["id"]): str(it["source"]) for it in items}
    except (ValueError, KeyError, TypeError, AttributeError):
        return {}
    out: dict[str, list[int]] = {}
    for i, path in enumerate(images):
        if path.stem in source:
            out.setdefault(source[path.stem], []).append(i)
    return out


def _class_mapping(det_names: tuple[str, ...], names: tuple[str, ...]) -> dict[int, int] | None:
    """Detector class id -> dataset class id by name; None when the ids are the same."""
    if not det_names or det_names[: len(names)] == names:
        return None
    mapping = {i: names.index(n) for i, n in enumerate(det_names) if n in names}
    if mapping:
        return mapping
    if all(n == f"class_{i}" for i, n in enumerate(det_names)):  # a model without names: same ids
        return None
    raise DetectorError(f"the detector's classes {list(det_names)} share no name with the dataset's {list(names)}")


def evaluate_dataset(detector_or_model_path: Any, data_dir: str | Path, split: str = "test",
                     conf_threshold: float = 0.25, threads: int = 1, progress: bool = True,
                     detector: str = "yolo_onnx", detector_config: dict[str, Any] | None = None) -> dict:
    """Run a detector over ``DIR/images/<split>`` against ``DIR/labels/<split>``; metrics as a dict.

    ``detector_or_model_path``: a detector object, or a model path for the plugin named by
    ``detector`` (None for plugins without a model, such as ``thermal_blob``); ``detector_config``
    goes to the plugin. Keys: map50, map50_95, precision, recall (at ``conf_threshold``),
    latency_ms_median, latency_ms_p95, per_class, images, model, split, and more.
    """
    import cv2
    from tqdm import tqdm

    if not 0.0 <= conf_threshold <= 1.0:
        raise DetectorError(f"--conf must be in [0, 1] (got {conf_threshold})")
    names, images, label_dir = dataset_split(data_dir, split)
    det, model_name = _build_detector(detector_or_model_path, detector, threads, detector_config)
    mapping = _class_mapping(tuple(getattr(det, "names", ()) or ()), names)
    dets, truths, latencies, parts = [], [], [], []
    with _scores_down_to(det, AP_CONF):
        warm = True
        for path in tqdm(images, desc=f"eval {split}", unit="img", disable=not progress, file=sys.stderr):
            img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
            if img is None:
                raise DatasetError(f"cannot read the image {path}")
            if img.ndim == 3 and img.shape[2] == 4:
                img = cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
            h, w = img.shape[:2]
            truths.append(read_labels(label_dir / f"{path.stem}.txt", len(names), w, h))
            if warm:  # first call pays for lazy initialisation; not counted
                det.detect(img)
                warm = False
            t0 = time.perf_counter()
            found = det.detect(img)
            latencies.append((time.perf_counter() - t0) * 1e3)
            timings = getattr(det, "last_timings_ms", None)
            if isinstance(timings, dict):
                parts.append(timings)
            boxes, scores, classes = [], [], []
            for d in found:
                c = d.class_id if mapping is None else mapping.get(d.class_id)
                if c is None:
                    continue
                boxes.append(d.xyxy)
                scores.append(d.score)
                classes.append(c)
            dets.append(ImageDetections(np.array(boxes, dtype=np.float64).reshape(-1, 4),
                                        np.array(scores, dtype=np.float64), np.array(classes, dtype=np.int64)))
    result = evaluate(dets, truths, names, conf_threshold=conf_threshold)
    groups = _groups(Path(data_dir), images)
    if groups:  # a dataset that says where each image came from (the real check set): each source alone
        result["by_source"] = {g: evaluate([dets[i] for i in idx], [truths[i] for i in idx], names,
                                           conf_threshold=conf_threshold) for g, idx in groups.items()}
    lat = np.array(latencies)
    result.update({
        "latency_ms_median": float(np.median(lat)),
        "latency_ms_p95": float(np.percentile(lat, 95)),
        "latency_ms_mean": float(lat.mean()),
        "model": model_name,
        "detector": detector if isinstance(detector_or_model_path, str | Path | None) else type(det).__name__,
        "data": str(data_dir),
        "split": split,
        "n_gt": int(sum(len(t.classes) for t in truths)),
    })
    if parts:
        result["latency_breakdown_ms_median"] = {k: float(np.median([p.get(k, 0.0) for p in parts]))
                                                 for k in parts[0]}
    if getattr(det, "provider", None):
        result["provider"] = det.provider
    return result


# -- command line -------------------------------------------------------------------------------------------------
def _option(text: str) -> tuple[str, Any]:
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    try:
        parsed = ast.literal_eval(value)
    except (ValueError, SyntaxError):
        parsed = value
    return key.strip(), parsed


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser.add_argument("--model", type=Path, metavar="M", help="ONNX model (needed for --detector yolo_onnx)")
    parser.add_argument("--data", type=Path, required=True, metavar="DIR",
                        help="dataset directory with data.yaml, images/<split>, labels/<split>")
    parser.add_argument("--split", default="test", help="split to evaluate (default test)")
    parser.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    parser.add_argument("--conf", type=float, default=0.25, metavar="C",
                        help="confidence threshold for precision and recall (default 0.25; AP uses every score)")
    parser.add_argument("--threads", type=int, default=1, metavar="N", help="onnxruntime intra-op threads (default 1)")
    parser.add_argument("--detector", default="yolo_onnx", metavar="NAME",
                        help="detector plugin: yolo_onnx (default), thermal_blob or cascade (--model: its XML)")
    parser.add_argument("--set", dest="options", action="append", type=_option, default=[], metavar="KEY=VALUE",
                        help="detector config, repeatable, e.g. --set aspect_range=(1.7,2.5) --set iou_threshold=0.5")
    return parser


def format_table(result: dict) -> str:
    lines = [f"{result['model']} on {result['data']} [{result['split']}]: {result['images']} images, "
             f"{result['n_gt']} objects",
             f"{'class':<14}{'AP50':>8}{'AP50-95':>9}{'P':>8}{'R':>8}{'GT':>7}{'det':>7}"]
    for name, m in result["per_class"].items():
        lines.append(f"{name:<14}{m['ap50']:>8.3f}{m['ap50_95']:>9.3f}{m['precision']:>8.3f}{m['recall']:>8.3f}"
                     f"{m['n_gt']:>7d}{m['n_det']:>7d}")
    lines.append(f"{'all':<14}{result['map50']:>8.3f}{result['map50_95']:>9.3f}{result['precision']:>8.3f}"
                 f"{result['recall']:>8.3f}")
    fr = result.get("frames")
    if fr:
        alarms = ", ".join(f"{n} on {v:.1%} of {fr['frames_without'][n]} frames without one"
                           for n, v in fr["false_alarm"].items())
        mixed = ", ".join(f"{k} on {v:.1%} of {fr['frames_with'][k.split('->')[0]]} frames" for k, v in
                          fr["confused"].items() if fr["frames_with"][k.split("->")[0]])
        lines.append(f"false boxes: {alarms}" + (f"; confused: {mixed}" if mixed else ""))
    for g, r in result.get("by_source", {}).items():
        frames = r["frames"]
        person = r["per_class"].get("person")
        if person is None:
            continue
        lines.append(f"  {g:<12} {frames['frames_with'].get('person', 0):>4} frames with people: recall "
                     f"{person['recall']:.3f}, AP50 {person['ap50']:.3f}; {frames['frames_without'].get('person', 0)}"
                     f" without: person box on {frames['false_alarm'].get('person', 0.0):.1%}")
    lines.append(f"precision/recall at conf {result['conf_threshold']}; latency per image: median "
                 f"{result['latency_ms_median']:.2f} ms, p95 {result['latency_ms_p95']:.2f} ms"
                 + (f" on {result['provider']}" if result.get("provider") else ""))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    """Evaluate and print; 0 on success, 2 for bad input (with a one-line message on stderr)."""
    from perception.detectors.registry import DETECTORS

    detector = getattr(args, "detector", "yolo_onnx")
    try:
        if detector not in DETECTORS:
            raise DetectorError(f"unknown detector {detector!r}; known detectors: {', '.join(sorted(DETECTORS))}")
        if args.threads < 1:
            raise DetectorError(f"--threads must be at least 1 (got {args.threads})")
        if detector == "yolo_onnx" and args.model is None:
            raise DetectorError("--model is required for --detector yolo_onnx")
        result = evaluate_dataset(args.model, args.data, split=args.split, conf_threshold=args.conf,
                                  threads=args.threads, progress=not args.json and sys.stderr.isatty(),
                                  detector=detector, detector_config=dict(getattr(args, "options", []) or []))
    except (DetectorError, DatasetError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except TypeError as exc:  # a --set value of the wrong kind for the plugin
        print(f"error: bad detector config: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(strict_json.dumps(result, sort_keys=False))
    else:
        print(format_table(result))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = add_arguments(argparse.ArgumentParser(prog="detector-eval", description=__doc__.split("\n")[0]))
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    raise SystemExit(main())
