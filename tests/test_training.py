"""Fast tests of the detector training code (network, decoding, loss, export, one tiny end-to-end run)."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("onnx")
pytest.importorskip("onnxruntime")

import cv2  # noqa: E402

from models.training.data import AugConfig, augment, iterate_batches, load_split  # noqa: E402
from models.training.export import check_onnx, export_onnx, ort_session, read_metadata  # noqa: E402
from models.training.loss import DetectionLoss  # noqa: E402
from models.training.network import Detector, NetConfig  # noqa: E402
from models.training.postprocess import postprocess  # noqa: E402

H, W = 256, 320
N_ANCHORS = 40 * 32 + 20 * 16 + 10 * 8
TINY = NetConfig(nc=2, width=(8, 8, 16, 16, 32), depth=(1, 1, 1, 1), reg_max=8, head_ch=(16, 16))


@pytest.fixture(autouse=True)
def _threads():
    torch.set_num_threads(1)
    torch.manual_seed(0)


def test_output_shapes_and_layout():
    m = Detector(TINY).train()
    feats = m(torch.rand(2, 3, H, W))
    no = TINY.nc + 4 * TINY.reg_max
    assert [tuple(f.shape) for f in feats] == [(2, no, 32, 40), (2, no, 16, 20), (2, no, 8, 10)]
    m.eval()
    m.export = True
    with torch.no_grad():
        y = m(torch.rand(2, 3, H, W))
    assert tuple(y.shape) == (2, 4 + TINY.nc, N_ANCHORS)
    assert float(y[:, 4:].min()) >= 0 and float(y[:, 4:].max()) <= 1
    assert float(y[:, 2:4].min()) >= 0  # widths and heights


def test_box_decoding_hand_made_feature_map():
    m = Detector(TINY).eval()
    r, nc = TINY.reg_max, TINY.nc
    feats = [torch.zeros(1, 4 * r + nc, h, w) for h, w in ((32, 40), (16, 20), (8, 10))]
    for f in feats:
        f[:, 4 * r:] = -20.0
    gy, gx = 5, 7  # stride 16: anchor centre (120, 88) in input pixels
    for side, d in enumerate((2, 3, 4, 1)):  # l, t, r, b in grid units
        feats[1][0, side * r + d, gy, gx] = 50.0
    feats[1][0, 4 * r + 1, gy, gx] = 10.0  # class 1
    out = m.head.decode(feats)[0]
    k = 40 * 32 + gy * 20 + gx
    cx, cy, w, h = out[:4, k].tolist()
    assert (cx, cy, w, h) == pytest.approx((136.0, 72.0, 96.0, 64.0), abs=1e-3)
    assert float(out[5, k]) == pytest.approx(1 / (1 + np.exp(-10)), abs=1e-6)
    boxes, scores, classes = postprocess(out.numpy(), conf=0.5)
    assert len(boxes) == 1 and classes[0] == 1
    assert boxes[0] == pytest.approx([88, 40, 184, 104], abs=1e-3)


def test_loss_finite_and_decreases():
    m = Detector(TINY).train()
    crit = DetectionLoss(TINY.nc, TINY.reg_max)
    x = torch.rand(2, 3, H, W)
    x[0, :, 40:140, 60:120] = 0.9  # a bright "object" where its box is
    x[1, :, 100:200, 150:260] = 0.1
    tg = torch.tensor([[0, 0, 60, 40, 120, 140], [1, 1, 150, 100, 260, 200]], dtype=torch.float32)
    opt = torch.optim.Adam(m.parameters(), lr=0.01)
    losses = []
    for _ in range(6):
        loss, parts = crit(m(x), tg)
        assert torch.isfinite(loss) and torch.isfinite(parts).all()
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < losses[0]
    empty, _ = crit(m(x), torch.zeros(0, 6))  # images without objects
    assert torch.isfinite(empty)


def test_export_metadata_and_ort_agrees(tmp_path):
    m = Detector(TINY).eval()
    path = export_onnx(m, tmp_path / "tiny.onnx", ["person", "robot"], train_meta={"modality": "rgb", "seed": 1},
                       train_seed=3)
    meta = read_metadata(path)
    assert meta["names"] == "{0: 'person', 1: 'robot'}"
    assert meta["stride"] == "32" and meta["imgsz"] == "[256, 320]" and meta["task"] == "detect"
    assert meta["nc"] == "2" and meta["author"] == "target-tracker" and meta["train_seed"] == "3"
    assert json.loads(meta["train_data"])["modality"] == "rgb"
    assert meta["description"] and meta["date"]
    sess = ort_session(path)
    assert sess.get_inputs()[0].name == "images" and list(sess.get_inputs()[0].shape) == [1, 3, H, W]
    assert sess.get_outputs()[0].name == "output0"
    x = np.random.default_rng(0).random((1, 3, H, W), dtype=np.float32)
    assert sess.run(None, {"images": x})[0].shape == (1, 6, N_ANCHORS)
    res = check_onnx(m, path, [x])
    assert res["max_abs_diff_boxes"] < 1e-3 and res["max_abs_diff_scores"] < 1e-4


def _tiny_dataset(root, n_train=8, n_val=4):
    rng = np.random.default_rng(0)
    for split, n in (("train", n_train), ("val", n_val)):
        (root / "images" / split).mkdir(parents=True)
        (root / "labels" / split).mkdir(parents=True)
        for i in range(n):
            img = np.full((480, 640, 3), 60, np.uint8)
            lines = []
            for c in range(int(rng.integers(0, 3))):
                w, h = int(rng.integers(40, 160)), int(rng.integers(60, 240))
                x, y = int(rng.integers(0, 640 - w)), int(rng.integers(0, 480 - h))
                cv2.rectangle(img, (x, y), (x + w, y + h), (40, 200, 40) if c == 0 else (200, 40, 200), -1)
                lines.append(f"{c} {(x + w / 2) / 640:.6f} {(y + h / 2) / 480:.6f} {w / 640:.6f} {h / 480:.6f}")
            cv2.imwrite(str(root / "images" / split / f"{i:06d}.jpg"), img)
            (root / "labels" / split / f"{i:06d}.txt").write_text("".join(line + "\n" for line in lines))
    (root / "data.yaml").write_text("path: x\ntrain: images/train\nval: images/val\nnc: 2\nnames:\n  0: person\n"
                                    "  1: robot\n")
    (root / "meta.json").write_text(json.dumps({"modality": "rgb", "seed": 5, "counts": {}}))


def test_data_loading_and_augmentation_keep_boxes_valid(tmp_path):
    _tiny_dataset(tmp_path, 6, 2)
    split = load_split(tmp_path, "train", (H, W), threads=1, progress=False)
    assert split.images.shape == (6, H, W, 3)
    assert (split.images[:, :8] == 114).all()  # letterbox pad (480x640 -> 240x320 + 8 px top and bottom)
    rng = np.random.default_rng(0)
    for i in range(len(split)):
        img, cls, boxes = augment(split.images[i], split.classes[i], split.boxes[i], split.content[i], rng,
                                  AugConfig())
        assert img.shape == (H, W, 3) and len(cls) == len(boxes)
        if len(boxes):
            assert (boxes[:, 2] > boxes[:, 0]).all() and (boxes[:, 3] > boxes[:, 1]).all()
            assert boxes.min() >= 0 and boxes[:, [0, 2]].max() <= W and boxes[:, [1, 3]].max() <= H
    a = [t.copy() for _, t in iterate_batches(split, 2, 7, 0, AugConfig())]
    b = [t.copy() for _, t in iterate_batches(split, 2, 7, 0, AugConfig())]
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))  # deterministic from the seed


def test_main_tiny_dataset_end_to_end(tmp_path, monkeypatch):
    from models.training import train

    monkeypatch.setitem(train.MODEL_SIZES, "testtiny", TINY)
    data = tmp_path / "ds"
    _tiny_dataset(data)
    p = argparse.ArgumentParser()
    train.add_arguments(p)
    out = tmp_path / "m.onnx"
    wd = tmp_path / "wd"
    args = p.parse_args(["--data", str(data), "--out", str(out), "--epochs", "1", "--batch", "4", "--workdir", str(wd),
                         "--model", "testtiny", "--no-progress", "--threads", "1", "--warmup-iters", "1"])
    assert train.main(args) == 0
    assert out.is_file() and (wd / "best.pt").is_file()
    summary = json.loads((wd / "summary.json").read_text())
    assert summary["epochs_run"] == 1 and summary["params"] > 0 and summary["gflops"] > 0
    assert "map50" in summary["val"] and summary["ort_latency_1thread_bare"]["median_ms"] > 0
    log = [json.loads(line) for line in (wd / "log.jsonl").read_text().splitlines()]
    assert log[0]["epoch"] == 1 and "val_map50_95" in log[0]
    assert read_metadata(out)["names"] == "{0: 'person', 1: 'robot'}"


def test_missing_dataset_is_a_clear_error(tmp_path, capsys):
    from models.training import train

    p = argparse.ArgumentParser()
    train.add_arguments(p)
    missing = tmp_path / "nope"
    assert train.main(p.parse_args(["--data", str(missing), "--out", str(tmp_path / "m.onnx")])) == 2
    assert str(missing) in capsys.readouterr().err
    empty = tmp_path / "empty"
    (empty / "images" / "train").mkdir(parents=True)
    (empty / "data.yaml").write_text("nc: 1\nnames:\n  0: person\n")
    assert train.main(p.parse_args(["--data", str(empty), "--out", str(tmp_path / "m.onnx")])) == 2
    assert str(empty / "images" / "train") in capsys.readouterr().err
