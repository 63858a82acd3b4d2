"""Detector evaluation: exact metrics from tiny ONNX models with known outputs on a tiny dataset, the data.yaml
forms, thermal_blob through the same path, the error cases and the command line's output."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.detector_eval import (
    DatasetError,
    add_arguments,
    evaluate_dataset,
    format_table,
    parse_data_yaml,
    read_labels,
    run,
)
from perception.detectors import DetectorError
from perception.detectors.yolo_onnx import YoloOnnxDetector
from tests.test_detectors import IMG_H, IMG_W, make_model, v8_output

JSON_KEYS = {"map50", "map50_95", "precision", "recall", "latency_ms_median", "latency_ms_p95", "per_class"}

# In a 128x96 image (model 64x64: scale 0.5, 8 px padding top and bottom):
PERSON_A = (44.0, 38.0, 84.0, 58.0)  # model box cx, cy, w, h = 32, 32, 20, 10
PERSON_B = (4.0, 8.0, 24.0, 40.0)  # model box (2, 12)-(12, 28): cx, cy, w, h = 7, 20, 10, 16
ROBOT = (90.0, 50.0, 120.0, 80.0)  # model box (45, 33)-(60, 48): cx, cy, w, h = 52.5, 40.5, 15, 15
MODEL_BOX = {PERSON_A: (32, 32, 20, 10), PERSON_B: (7, 20, 10, 16), ROBOT: (52.5, 40.5, 15, 15)}


def yolo_line(cls: int, xyxy, w: int = IMG_W, h: int = IMG_H) -> str:
    x1, y1, x2, y2 = xyxy
    return f"{cls} {(x1 + x2) / 2 / w:.6f} {(y1 + y2) / 2 / h:.6f} {(x2 - x1) / w:.6f} {(y2 - y1) / h:.6f}"


def write_dataset(root: Path, labels: list[list[str]], names_block: str = "names:\n  0: person\n  1: robot\n",
                  split: str = "test", images: list[np.ndarray] | None = None) -> Path:
    (root / "images" / split).mkdir(parents=True)
    (root / "labels" / split).mkdir(parents=True)
    (root / "data.yaml").write_text(f"# tiny\npath: {root}\n{split}: images/{split}\nnc: 2\n{names_block}")
    for i, lines in enumerate(labels):
        img = images[i] if images is not None else np.full((IMG_H, IMG_W, 3), 80 + i, np.uint8)
        cv2.imwrite(str(root / "images" / split / f"{i:04d}.png"), img)
        if lines is not None:
            (root / "labels" / split / f"{i:04d}.txt").write_text("".join(line + "\n" for line in lines))
    return root


def constant_model(path: Path, boxes_and_scores: list[tuple[tuple, int, float]]) -> Path:
    """A v8 model that reports the same boxes (image xyxy, class, score) for every image."""
    boxes = [MODEL_BOX[b] for b, _, _ in boxes_and_scores]
    scores = np.zeros((len(boxes), 2), np.float32)
    for i, (_, c, s) in enumerate(boxes_and_scores):
        scores[i, c] = s
    return make_model(path, v8_output(boxes, scores))


@pytest.fixture
def dataset(tmp_path) -> Path:
    """Four images, each holding persons A and B and the robot."""
    lines = [yolo_line(0, PERSON_A), yolo_line(0, PERSON_B), yolo_line(1, ROBOT)]
    return write_dataset(tmp_path / "ds", [lines] * 4)


def test_perfect_detector(dataset, tmp_path):
    model = constant_model(tmp_path / "perfect.onnx", [(PERSON_A, 0, 0.9), (PERSON_B, 0, 0.8), (ROBOT, 1, 0.7)])
    r = evaluate_dataset(model, dataset, progress=False)
    assert r["map50"] == pytest.approx(1.0) and r["map50_95"] == pytest.approx(1.0)
    assert r["precision"] == pytest.approx(1.0) and r["recall"] == pytest.approx(1.0)
    assert r["per_class"]["person"]["n_gt"] == 8 and r["per_class"]["robot"]["n_det"] == 4
    assert r["images"] == 4 and r["split"] == "test" and r["model"] == str(model)
    assert 0 <= r["latency_ms_median"] <= r["latency_ms_p95"]
    assert set(r["latency_breakdown_ms_median"]) == {"preprocess", "inference", "postprocess"}


def test_a_detector_that_misses_half_the_people(dataset, tmp_path):
    model = constant_model(tmp_path / "half.onnx", [(PERSON_A, 0, 0.9), (ROBOT, 1, 0.7)])
    r = evaluate_dataset(model, dataset, progress=False)
    person = r["per_class"]["person"]
    assert person["recall"] == pytest.approx(0.5) and person["precision"] == pytest.approx(1.0)
    assert person["ap50"] == pytest.approx(51 / 101)  # precision 1 up to recall 0.5: 51 of COCO's 101 points
    assert r["per_class"]["robot"]["ap50"] == pytest.approx(1.0)
    assert r["recall"] == pytest.approx(0.75) and r["map50"] == pytest.approx((51 / 101 + 1) / 2)


def test_precision_and_recall_follow_the_operating_threshold(dataset, tmp_path):
    """Scores under --conf still count for AP (collected down to 0.001) but not for precision and recall."""
    model = constant_model(tmp_path / "low.onnx", [(PERSON_A, 0, 0.9), (PERSON_B, 0, 0.1), (ROBOT, 1, 0.05)])
    r = evaluate_dataset(model, dataset, conf_threshold=0.25, progress=False)
    assert r["per_class"]["person"]["ap50"] == pytest.approx(1.0)
    assert r["per_class"]["person"]["recall"] == pytest.approx(0.5)
    assert r["per_class"]["robot"]["ap50"] == pytest.approx(1.0) and r["per_class"]["robot"]["recall"] == 0.0
    r = evaluate_dataset(model, dataset, conf_threshold=0.01, progress=False)
    assert r["recall"] == pytest.approx(1.0)


def test_false_positives_and_a_wrong_box(tmp_path):
    # image 0 has person A; image 1 is empty (label file empty), image 2 has no label file at all
    ds = write_dataset(tmp_path / "ds", [[yolo_line(0, PERSON_A)], [], None])
    model = constant_model(tmp_path / "fp.onnx", [(PERSON_A, 0, 0.9)])
    r = evaluate_dataset(model, ds, progress=False)
    assert r["precision"] == pytest.approx(1 / 3) and r["recall"] == pytest.approx(1.0)
    assert r["map50"] == pytest.approx(1.0)  # the true positive has the best score: precision 1 at recall 1


def test_a_detector_object_and_its_threshold_is_restored(dataset, tmp_path):
    model = constant_model(tmp_path / "obj.onnx", [(PERSON_A, 0, 0.9), (PERSON_B, 0, 0.1), (ROBOT, 1, 0.7)])
    det = YoloOnnxDetector(model, conf_threshold=0.5)
    r = evaluate_dataset(det, dataset, progress=False)
    assert r["per_class"]["person"]["ap50"] == pytest.approx(1.0)  # the 0.1 box was collected for AP
    assert det.conf_threshold == 0.5 and det.max_detections == 100


def test_thermal_blob_through_the_evaluation(tmp_path):
    rng = np.random.default_rng(0)
    imgs, labels = [], []
    for i in range(3):
        img = rng.normal(70, 3, (240, 320))
        x, y = 60 + 60 * i, 50
        img[y:y + 111, x:x + 60] = rng.normal(150, 3, (111, 60))  # ratio 1.85
        imgs.append(np.clip(cv2.GaussianBlur(img, (5, 5), 1.1), 0, 255).astype(np.uint8))
        labels.append([yolo_line(0, (x, y, x + 60, y + 111), 320, 240)])
    ds = write_dataset(tmp_path / "th", labels, names_block="names:\n  0: person\n", images=imgs)
    r = evaluate_dataset(None, ds, detector="thermal_blob", progress=False)
    assert r["recall"] == pytest.approx(1.0) and r["precision"] == pytest.approx(1.0)
    assert r["map50"] == pytest.approx(1.0) and r["model"] == "thermal_blob"
    r = evaluate_dataset(None, ds, detector="thermal_blob", detector_config={"aspect_range": (3.0, 4.0)},
                         progress=False)
    assert r["recall"] == 0.0


# -- data.yaml and labels ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("text", [
    "path: /x\nnc: 2\nnames:\n  0: person\n  1: robot\n",
    "names:\n  0: 'person'  # people\n  1: \"robot\"\ntrain: images/train\n",
    "names: [person, robot]\n",
    "names: ['person', 'robot']\nnc: 2\n",
    "names: {0: person, 1: robot}\n",
    "names:\n  - person\n  - robot\n",
])
def test_parse_data_yaml(text):
    assert parse_data_yaml(text) == ("person", "robot")


@pytest.mark.parametrize(("text", "message"), [
    ("nc: 2\n", "no 'names:'"),
    ("names:\ntrain: x\n", "lists no classes"),
    ("names:\n  0: a\n  2: b\n", "ids must be"),
    ("names:\n  zero: a\n", "cannot read the names entry"),
])
def test_parse_data_yaml_errors(text, message):
    with pytest.raises(DatasetError, match=message):
        parse_data_yaml(text)


def test_read_labels(tmp_path):
    f = tmp_path / "a.txt"
    f.write_text("0 0.5 0.5 0.25 0.5\n\n1 0.1 0.2 0.1 0.2\n")
    t = read_labels(f, 2, 200, 100)
    np.testing.assert_allclose(t.boxes, [[75, 25, 125, 75], [10, 10, 30, 30]])
    assert t.classes.tolist() == [0, 1]
    assert len(read_labels(tmp_path / "missing.txt", 2, 200, 100).classes) == 0
    f.write_text("0 0.5 0.5 0.25\n")
    with pytest.raises(DatasetError, match=r"a.txt:1: expected 'class cx cy w h'"):
        read_labels(f, 2, 200, 100)
    f.write_text("3 0.5 0.5 0.25 0.25\n")
    with pytest.raises(DatasetError, match="class 3 is not in data.yaml"):
        read_labels(f, 2, 200, 100)


# -- errors and the command line ---------------------------------------------------------------------------------
def test_dataset_errors(dataset, tmp_path):
    model = constant_model(tmp_path / "m.onnx", [(PERSON_A, 0, 0.9)])
    with pytest.raises(DatasetError, match="no dataset directory at"):
        evaluate_dataset(model, tmp_path / "nowhere", progress=False)
    with pytest.raises(DatasetError, match=r"no split 'val'.*splits here: test"):
        evaluate_dataset(model, dataset, split="val", progress=False)
    (dataset / "data.yaml").unlink()
    with pytest.raises(DatasetError, match="no data.yaml"):
        evaluate_dataset(model, dataset, progress=False)


def test_missing_model(dataset, tmp_path):
    with pytest.raises(DetectorError, match="no model file at"):
        evaluate_dataset(tmp_path / "missing.onnx", dataset, progress=False)


def parse(argv: list[str]) -> argparse.Namespace:
    return add_arguments(argparse.ArgumentParser()).parse_args(argv)


def test_json_output(dataset, tmp_path, capsys):
    model = constant_model(tmp_path / "j.onnx", [(PERSON_A, 0, 0.9), (PERSON_B, 0, 0.8), (ROBOT, 1, 0.7)])
    assert run(parse(["--model", str(model), "--data", str(dataset), "--json"])) == 0
    out = capsys.readouterr().out
    result = json.loads(out)  # exactly one JSON object
    assert out.strip().count("\n") == 0
    assert set(result) >= JSON_KEYS
    assert result["map50"] == pytest.approx(1.0) and set(result["per_class"]) == {"person", "robot"}


def test_table_output(dataset, tmp_path, capsys):
    model = constant_model(tmp_path / "t.onnx", [(PERSON_A, 0, 0.9)])
    assert run(parse(["--model", str(model), "--data", str(dataset), "--conf", "0.5", "--threads", "2"])) == 0
    out = capsys.readouterr().out
    assert "person" in out and "robot" in out and "AP50-95" in out and "latency" in out
    assert format_table(evaluate_dataset(model, dataset, progress=False)).splitlines()[0].startswith(str(model))


@pytest.mark.parametrize(("argv", "message"), [
    (["--model", "{tmp}/missing.onnx", "--data", "{ds}"], "no model file at"),
    (["--model", "{model}", "--data", "{tmp}/nowhere"], "no dataset directory"),
    (["--model", "{model}", "--data", "{ds}", "--split", "train"], "no split 'train'"),
    (["--data", "{ds}"], "--model is required"),
    (["--model", "{model}", "--data", "{ds}", "--detector", "magic"], "unknown detector 'magic'"),
    (["--model", "{model}", "--data", "{ds}", "--conf", "2"], "--conf must be in"),
    (["--model", "{model}", "--data", "{ds}", "--threads", "0"], "--threads"),
    (["--model", "{model}", "--data", "{ds}", "--set", "colour=1"], "unknown config key"),
    (["--detector", "thermal_blob", "--data", "{ds}", "--set", "aspect_range=3"], "aspect_range"),
    (["--detector", "thermal_blob", "--model", "{model}", "--data", "{ds}"], "thermal_blob takes no model"),
])
def test_bad_input_exits_2_without_a_traceback(dataset, tmp_path, capsys, argv, message):
    model = constant_model(tmp_path / "e.onnx", [(PERSON_A, 0, 0.9)])
    argv = [a.format(tmp=tmp_path, ds=dataset, model=model) for a in argv]
    assert run(parse(argv)) == 2
    captured = capsys.readouterr()
    assert message in captured.err and "Traceback" not in captured.err and captured.out == ""


def test_frame_rates_count_false_boxes_and_confusions_per_frame() -> None:
    """Four frames: a person boxed right; a person also boxed as a robot (a box inside theirs); nobody, with
    a person box at 0.9 and one under the threshold; nobody, nothing."""
    from perception.detection_metrics import ImageDetections, ImageTruth, frame_rates

    def dets(*rows):
        a = np.array(rows, dtype=np.float64).reshape(-1, 6)
        return ImageDetections(a[:, :4], a[:, 4], a[:, 5].astype(np.int64))

    def truth(*boxes):
        b = np.array(boxes, dtype=np.float64).reshape(-1, 4)
        return ImageTruth(b, np.zeros(len(b), np.int64))

    person = (10, 10, 50, 110)
    frames = [dets((*person, 0.9, 0)), dets((*person, 0.9, 0), (20, 20, 40, 60, 0.8, 1)),
              dets((60, 10, 90, 90, 0.9, 0), (0, 0, 5, 5, 0.2, 0)), dets()]
    truths = [truth(person), truth(person), truth(), truth()]
    r = frame_rates(frames, truths, ("person", "robot"), conf_threshold=0.5)
    assert r["frames_without"] == {"person": 2, "robot": 4} and r["frames_with"] == {"person": 2, "robot": 0}
    assert r["false_alarm"] == {"person": 0.5, "robot": 0.25}
    assert r["confused"] == {"person->robot": 0.5}
