"""ONNX export in the ultralytics YOLOv8 layout, metadata, ORT-vs-torch check and ORT latency."""

from __future__ import annotations

import copy
import datetime as dt
import json
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from models.training.network import Detector

BOX_TOL = 1e-3
SCORE_TOL = 1e-4


class ExportMismatch(RuntimeError):
    """onnxruntime and PyTorch disagree on the exported model's output."""


def export_onnx(model: Detector, out: Path, names: list[str], train_meta: dict | None = None,
                train_seed: int = 0, description: str = "", opset: int = 17) -> Path:
    """Write ``out`` with input ``images`` [1, 3, H, W] and output ``output0`` [1, 4 + nc, N]."""
    import onnx

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    m = copy.deepcopy(model).float().eval()
    m.export = True
    h, w = m.cfg.imgsz
    x = torch.zeros(1, 3, h, w)
    with warnings.catch_warnings(), torch.no_grad():
        warnings.simplefilter("ignore")
        torch.onnx.export(m, (x,), str(out), input_names=["images"], output_names=["output0"], opset_version=opset,
                          do_constant_folding=True, dynamo=False)
    proto = onnx.load(str(out))
    meta = {
        "names": str(dict(enumerate(names))),
        "stride": str(max(m.head.strides)),
        "imgsz": str([h, w]),
        "task": "detect",
        "nc": str(len(names)),
        "batch": "1",
        "author": "target-tracker",
        "description": description or f"target-tracker YOLOv8-style detector ({', '.join(names)})",
        "train_seed": str(train_seed),
        "train_data": json.dumps(train_meta or {}),
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "net_config": json.dumps(m.cfg.to_dict()),
    }
    del proto.metadata_props[:]
    for k, v in meta.items():
        p = proto.metadata_props.add()
        p.key, p.value = k, v
    onnx.checker.check_model(proto)
    onnx.save(proto, str(out))
    return out


def ort_session(path: Path, threads: int = 1):
    import onnxruntime as ort

    so = ort.SessionOptions()
    so.intra_op_num_threads = threads
    so.inter_op_num_threads = 1
    so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    return ort.InferenceSession(str(path), so, providers=["CPUExecutionProvider"])


def check_onnx(model: Detector, path: Path, inputs: list[np.ndarray]) -> dict:
    """Compare ORT with PyTorch on ``inputs`` (each (1, 3, H, W) float32); raise :class:`ExportMismatch`."""
    m = copy.deepcopy(model).float().eval()
    m.export = True
    sess = ort_session(path, 1)
    worst_box = worst_score = 0.0
    for x in inputs:
        with torch.no_grad():
            ref = m(torch.from_numpy(x)).numpy()
        got = sess.run(["output0"], {"images": x})[0]
        if got.shape != ref.shape:
            raise ExportMismatch(f"ONNX output shape {got.shape} != torch {ref.shape}")
        worst_box = max(worst_box, float(np.abs(got[:, :4] - ref[:, :4]).max()))
        worst_score = max(worst_score, float(np.abs(got[:, 4:] - ref[:, 4:]).max()))
    res = {"inputs": len(inputs), "max_abs_diff_boxes": worst_box, "max_abs_diff_scores": worst_score,
           "box_tol": BOX_TOL, "score_tol": SCORE_TOL}
    if not (worst_box < BOX_TOL and worst_score < SCORE_TOL):
        raise ExportMismatch(f"onnxruntime disagrees with PyTorch on {path}: max |diff| boxes {worst_box:.3g} "
                             f"(tol {BOX_TOL}), scores {worst_score:.3g} (tol {SCORE_TOL})")
    return res


def read_metadata(path: Path) -> dict[str, str]:
    import onnx

    return {p.key: p.value for p in onnx.load(str(path)).metadata_props}


def ort_latency_ms(path: Path, threads: int = 1, runs: int = 50, warmup: int = 10) -> dict:
    """Bare-model latency (no pre/post) of one ORT session at ``threads`` threads."""
    sess = ort_session(path, threads)
    shape = [int(d) for d in sess.get_inputs()[0].shape]
    x = np.random.default_rng(0).random(shape, dtype=np.float32)
    for _ in range(warmup):
        sess.run(None, {"images": x})
    ts = []
    for _ in range(runs):
        t = time.perf_counter()
        sess.run(None, {"images": x})
        ts.append((time.perf_counter() - t) * 1e3)
    return {"threads": threads, "median_ms": float(np.median(ts)), "p95_ms": float(np.percentile(ts, 95)),
            "min_ms": float(np.min(ts)), "runs": runs}
