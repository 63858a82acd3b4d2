"""Evaluate an exported ONNX detector on a YOLO-layout split the way the runtime runs it.

Per image: ``letterbox`` + ``to_input_tensor`` -> onnxruntime (``--threads``, default 1) -> score filter + NMS ->
boxes back to original pixels; mAP from detections down to score 0.001, precision/recall at 0.25
(``perception.detection_metrics.evaluate``). Latency is timed per image from the decoded BGR image to the final
boxes (pre-processing, inference, NMS at the operating threshold 0.25), on the same session.

    python -m models.training.evaluate --model models/rgb_detector.onnx --data runs/datasets/rgb_test \
        --split test --out runs/train/rgb_detector/test_eval.json
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

from models.training.data import list_images, read_labels
from models.training.export import ort_session, read_metadata
from models.training.postprocess import postprocess
from perception.detection_metrics import ImageDetections, ImageTruth, evaluate
from perception.detectors.letterbox import letterbox, to_input_tensor, unletterbox_boxes


def detect(sess, img: np.ndarray, imgsz: tuple[int, int], conf: float, iou: float = 0.6, max_det: int = 300
           ) -> ImageDetections:
    lb, t = letterbox(img, imgsz)
    out = sess.run(["output0"], {"images": to_input_tensor(lb)})[0][0]
    b, s, c = postprocess(out, conf, iou, max_det)
    return ImageDetections(unletterbox_boxes(b, t), s, c)


def run_eval(model: Path, data: Path, split: str = "test", threads: int = 1, conf_pr: float = 0.25,
             limit: int = 0) -> dict:
    meta = read_metadata(model)
    names_map = ast.literal_eval(meta["names"])
    names = [names_map[i] for i in sorted(names_map)]
    imgsz = tuple(ast.literal_eval(meta["imgsz"]))
    files = list_images(data, split)
    if not files:
        raise SystemExit(f"error: no images in {Path(data) / 'images' / split}")
    if limit:
        files = files[:limit]
    sess = ort_session(model, threads)
    dets, truths, lat = [], [], []
    for f in files:
        img = cv2.imread(str(f), cv2.IMREAD_COLOR)
        h, w = img.shape[:2]
        cls, boxes = read_labels(Path(data) / "labels" / split / (f.stem + ".txt"), w, h)
        truths.append(ImageTruth(boxes.astype(np.float64), cls))
        dets.append(detect(sess, img, imgsz, 0.001))
        t = time.perf_counter()
        detect(sess, img, imgsz, conf_pr)
        lat.append((time.perf_counter() - t) * 1e3)
    m = evaluate(dets, truths, names, conf_threshold=conf_pr)
    lat_a = np.asarray(lat)
    return {
        "model": str(model), "onnx_bytes": Path(model).stat().st_size, "data": str(data), "split": split,
        "images": len(files), "metrics": m,
        "latency_ms": {"median": float(np.median(lat_a)), "p95": float(np.percentile(lat_a, 95)),
                       "mean": float(lat_a.mean()), "min": float(lat_a.min()), "threads": threads,
                       "includes": "letterbox + to_input_tensor + onnxruntime + score filter/NMS at conf "
                                   f"{conf_pr} + unletterbox", "input": list(imgsz)},
        "nms_iou": 0.6, "map_conf": 0.001, "pr_conf": conf_pr, "model_metadata": meta,
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--model", required=True, type=Path)
    p.add_argument("--data", required=True, type=Path)
    p.add_argument("--split", default="test")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--conf", type=float, default=0.25, help="operating threshold for precision/recall and latency")
    p.add_argument("--limit", type=int, default=0)
    p.add_argument("--out", type=Path, default=None)
    a = p.parse_args(argv)
    res = run_eval(a.model, a.data, a.split, a.threads, a.conf, a.limit)
    m = res["metrics"]
    print(f"{a.model} on {a.data}/{a.split} ({res['images']} images): mAP50 {m['map50']:.4f} "
          f"mAP50-95 {m['map50_95']:.4f} P {m['precision']:.4f} R {m['recall']:.4f}")
    for k, v in m["per_class"].items():
        print(f"  {k}: AP50 {v['ap50']:.4f} AP50-95 {v['ap50_95']:.4f} P {v['precision']:.4f} R {v['recall']:.4f} "
              f"(gt {v['n_gt']}, det {v['n_det']})")
    lat = res["latency_ms"]
    print(f"latency ({lat['threads']} thread, pre+infer+NMS): median {lat['median']:.2f} ms, p95 {lat['p95']:.2f} ms")
    if a.out:
        a.out.parent.mkdir(parents=True, exist_ok=True)
        a.out.write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
