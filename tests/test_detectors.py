"""Detector plugins: letterbox geometry, YOLO output decoding (v8, v5, end-to-end) through real ONNX graphs,
NMS and class filtering, start-up and input errors, the registry, the thermal blob detector, and (when the
trained models are committed) the models on freshly rendered simulator frames.

The ONNX graphs are built here with ``onnx.helper``: the output is a hand-made constant tensor (plus the
image reduced to a zero, so the graph reads its input), so what the model "sees" is known exactly.
"""

from __future__ import annotations

import logging
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.detection_metrics import box_iou
from perception.detectors import DETECTORS, Detection, Detector, DetectorError, create_detector
from perception.detectors.letterbox import letterbox, letterbox_boxes, unletterbox_boxes
from perception.detectors.thermal_blob import PAPER_ASPECT_RANGE, ThermalBlobDetector
from perception.detectors.yolo_onnx import (
    YoloOnnxDetector,
    decode_end2end,
    decode_v5,
    decode_v8,
    nms,
    parse_names,
    resolve_layout,
)

onnx = pytest.importorskip("onnx")
from onnx import TensorProto, helper, numpy_helper  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
NAMES2 = "{0: 'person', 1: 'robot'}"


# -- ONNX model builder (shared with test_detector_eval) ----------------------------------------------------------
def make_model(path: Path, output: np.ndarray, names: str | None = NAMES2, input_hw=(64, 64), channels: int = 3,
               rank: int = 4, metadata: dict[str, str] | None = None, dynamic_output: bool = False) -> Path:
    """An ONNX model whose output is ``output`` (+ 0 x mean(input)), with ultralytics-style metadata."""
    if rank == 4:
        in_shape = [1, channels, *input_hw]
        in_shape = [d if d is not None else n for d, n in zip(in_shape, ["batch", "c", "height", "width"],
                                                                  strict=True)]
    else:
        in_shape = [channels, *input_hw][:rank]
    out = np.asarray(output, dtype=np.float32)
    nodes = [
        helper.make_node("Constant", [], ["const"], value=numpy_helper.from_array(out, "const_value")),
        helper.make_node("ReduceMean", ["images"], ["mean"], keepdims=0),
        helper.make_node("Mul", ["mean", "zero"], ["nothing"]),
        helper.make_node("Add", ["const", "nothing"], ["output0"]),
    ]
    out_shape = list(out.shape)
    if dynamic_output:
        out_shape = [out_shape[0], out_shape[1], "anchors"] if out.shape[1] < out.shape[2] else \
            [out_shape[0], "anchors", out_shape[2]]
    graph = helper.make_graph(
        nodes, "constant_yolo",
        [helper.make_tensor_value_info("images", TensorProto.FLOAT, in_shape)],
        [helper.make_tensor_value_info("output0", TensorProto.FLOAT, out_shape)],
        initializer=[numpy_helper.from_array(np.zeros((), np.float32), "zero")],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 17)], producer_name="test")
    model.ir_version = 8
    props = {"stride": "32"}
    if names is not None:
        props["names"] = names
    props.update(metadata or {})
    helper.set_model_props(model, props)
    onnx.checker.check_model(model)
    path.write_bytes(model.SerializeToString())
    return path


def v8_output(boxes_cxcywh, class_scores, n: int = 50) -> np.ndarray:
    """[1, 4 + nc, n]: the given candidates first, zero-score padding after."""
    boxes = np.asarray(boxes_cxcywh, np.float32).reshape(-1, 4)
    scores = np.asarray(class_scores, np.float32).reshape(len(boxes), -1)
    out = np.zeros((1, 4 + scores.shape[1], n), np.float32)
    out[0, :4, :len(boxes)] = boxes.T
    out[0, 4:, :len(boxes)] = scores.T
    out[0, :4, len(boxes):] = np.array([[10], [10], [4], [4]])
    return out


def v5_output(boxes_cxcywh, objectness, class_scores, n: int = 50) -> np.ndarray:
    boxes = np.asarray(boxes_cxcywh, np.float32).reshape(-1, 4)
    scores = np.asarray(class_scores, np.float32).reshape(len(boxes), -1)
    out = np.zeros((1, n, 5 + scores.shape[1]), np.float32)
    out[0, :len(boxes), :4] = boxes
    out[0, :len(boxes), 4] = objectness
    out[0, :len(boxes), 5:] = scores
    return out


# Image 128 wide x 96 high into a 64x64 model: scale 0.5, resized 64x48, 8 px of padding above and below.
IMG_W, IMG_H = 128, 96
# A box centred at (32, 32), 20x10 in model pixels is (22, 27)-(42, 37) there and this in the image:
BOX_ORIG_XYXY = (44.0, 38.0, 84.0, 58.0)
IMAGE = np.full((IMG_H, IMG_W, 3), 90, np.uint8)


# -- letterbox ---------------------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(h=st.integers(8, 700), w=st.integers(8, 700), shape=st.sampled_from([(64, 64), (320, 320), (480, 640),
                                                                            (640, 480)]),
       fx=st.tuples(st.floats(0, 0.8), st.floats(0.1, 1.0)), fy=st.tuples(st.floats(0, 0.8), st.floats(0.1, 1.0)))
def test_letterbox_round_trip(h, w, shape, fx, fy):
    img = np.zeros((h, w, 3), np.uint8)
    boxed, t = letterbox(img, shape)
    assert boxed.shape[:2] == shape
    x1 = fx[0] * w
    x2 = x1 + fx[1] * (w - x1)
    y1 = fy[0] * h
    y2 = y1 + fy[1] * (h - y1)
    box = np.array([[x1, y1, x2, y2]])
    there = letterbox_boxes(box, t)
    assert (there >= -1e-6).all() and (there[:, [0, 2]] <= shape[1] + 1e-6).all()
    assert (there[:, [1, 3]] <= shape[0] + 1e-6).all()
    np.testing.assert_allclose(unletterbox_boxes(there, t), box, atol=1e-6)


@settings(max_examples=30, deadline=None)
@given(h=st.integers(40, 500), w=st.integers(40, 500), x=st.floats(0, 0.6), y=st.floats(0, 0.6),
       bw=st.floats(0.2, 0.4), bh=st.floats(0.2, 0.4))
def test_letterbox_pixels_land_where_the_boxes_say(h, w, x, y, bw, bh):
    """A white rectangle drawn in the image is found, after letterboxing, where letterbox_boxes puts it."""
    img = np.zeros((h, w, 3), np.uint8)
    x1, y1 = int(x * w), int(y * h)
    x2, y2 = int((x + bw) * w), int((y + bh) * h)
    img[y1:y2, x1:x2] = 255
    boxed, t = letterbox(img, (64, 64))
    ys, xs = np.nonzero(boxed[:, :, 0] > 128)
    found = np.array([[xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]], float)
    back = unletterbox_boxes(found, t)
    tol = 1.5 / t.scale + 1
    np.testing.assert_allclose(back, [[x1, y1, x2, y2]], atol=tol)


# -- decoding (pure functions) -----------------------------------------------------------------------------------
def test_decode_v8_transposes_and_takes_the_best_class():
    out = v8_output([[32, 32, 20, 10], [10, 10, 4, 4]], [[0.2, 0.9], [0.1, 0.05]])[0]
    boxes, scores, classes = decode_v8(out, 0.25)
    np.testing.assert_allclose(boxes, [[22, 27, 42, 37]])
    np.testing.assert_allclose(scores, [0.9])
    assert classes.tolist() == [1]


def test_decode_v5_multiplies_objectness():
    out = v5_output([[32, 32, 20, 10], [16, 16, 8, 8]], [0.5, 0.9], [[0.6, 0.1], [0.2, 0.25]])[0]
    boxes, scores, classes = decode_v5(out, 0.25)
    np.testing.assert_allclose(boxes, [[22, 27, 42, 37]])
    np.testing.assert_allclose(scores, [0.3], rtol=1e-6)  # 0.5 x 0.6; the other is 0.9 x 0.25 = 0.225
    assert classes.tolist() == [0]


def test_decode_end2end_reads_corners():
    out = np.array([[22, 27, 42, 37, 0.8, 1], [0, 0, 5, 5, 0.1, 0]], np.float32)
    boxes, scores, classes = decode_end2end(out, 0.25)
    np.testing.assert_allclose(boxes, [[22, 27, 42, 37]])
    assert classes.tolist() == [1] and scores.tolist() == pytest.approx([0.8])


def test_nms_suppresses_duplicates_and_keeps_other_classes():
    boxes = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [0, 0, 10, 10], [50, 50, 60, 60]], float)
    scores = np.array([0.9, 0.8, 0.7, 0.6], np.float32)
    classes = np.array([0, 0, 1, 0])
    keep = nms(boxes, scores, classes, 0.45, 100)
    assert keep.tolist() == [0, 2, 3]
    assert nms(boxes, scores, classes, 0.45, 2).tolist() == [0, 2]
    assert nms(np.zeros((0, 4)), np.zeros(0, np.float32), np.zeros(0, int), 0.45, 10).tolist() == []


@pytest.mark.parametrize(("shape", "nc", "e2e", "expected"), [
    ([1, 6, 8400], 2, None, ("v8", 2)),
    ([1, 84, 8400], None, None, ("v8", 80)),
    (["batch", 5, "anchors"], 1, None, ("v8", 1)),
    ([1, 25200, 85], 80, None, ("v5", 80)),
    ([1, 25200, 7], None, None, ("v5", 2)),
    ([1, 300, 6], 80, None, ("end2end", 80)),
    ([1, 300, 6], 1, True, ("end2end", 1)),
    ([1, 25200, 6], 1, False, ("v5", 1)),
])
def test_resolve_layout(shape, nc, e2e, expected):
    assert resolve_layout(shape, nc, e2e) == expected


@pytest.mark.parametrize(("shape", "nc", "message"), [
    ([1, 300, 6], 1, "fits several layouts"),  # YOLOv5 with one class, or end-to-end?
    ([1, 7, 8400], 2, "matches no supported layout"),
    ([1, 8400], 2, "matches no supported layout"),
    ([2, 6, 8400], 2, "matches no supported layout"),
])
def test_resolve_layout_refuses(shape, nc, message):
    with pytest.raises(DetectorError, match=message) as err:
        resolve_layout(shape, nc)
    assert "4 + nc" in str(err.value) or "layout=" in str(err.value)


def test_parse_names():
    assert parse_names(NAMES2) == ("person", "robot")
    assert parse_names("['a', 'b']") == ("a", "b")
    assert parse_names("{0: 'a', 2: 'c'}") == ("a", "class_1", "c")
    assert parse_names("not python") is None and parse_names(None) is None


# -- YoloOnnxDetector on real ONNX graphs -----------------------------------------------------------------------
def test_v8_model_boxes_come_back_in_image_pixels(tmp_path):
    out = v8_output([[32, 32, 20, 10], [32.5, 32, 20, 10], [32, 32, 20, 10]], [[0.9, 0.0], [0.8, 0.0], [0.0, 0.7]])
    det = YoloOnnxDetector(make_model(tmp_path / "v8.onnx", out))
    assert isinstance(det, Detector)
    assert det.names == ("person", "robot") and det.layout == "v8" and det.input_shape == (64, 64)
    found = det.detect(IMAGE)
    assert [(d.label, d.class_id) for d in found] == [("person", 0), ("robot", 1)]  # duplicate suppressed
    np.testing.assert_allclose(found[0].xyxy, BOX_ORIG_XYXY, atol=1e-4)
    np.testing.assert_allclose(found[1].xyxy, BOX_ORIG_XYXY, atol=1e-4)
    assert found[0].score == pytest.approx(0.9)
    assert set(det.last_timings_ms) == {"preprocess", "inference", "postprocess"}
    assert all(v >= 0 for v in det.last_timings_ms.values())


def test_v5_model_with_objectness(tmp_path):
    out = v5_output([[32, 32, 20, 10], [16, 16, 8, 8]], [0.5, 0.9], [[0.6, 0.1], [0.1, 0.3]])
    path = make_model(tmp_path / "v5.onnx", out)
    det = YoloOnnxDetector(path)
    assert det.layout == "v5"
    found = det.detect(IMAGE)
    assert [d.label for d in found] == ["person", "robot"]
    assert found[0].score == pytest.approx(0.3) and found[1].score == pytest.approx(0.27)
    np.testing.assert_allclose(found[0].xyxy, BOX_ORIG_XYXY, atol=1e-4)
    np.testing.assert_allclose(found[1].xyxy, (24, 8, 40, 24), atol=1e-4)  # (12,12)-(20,20) in the model
    assert YoloOnnxDetector(path, conf_threshold=0.28).detect(IMAGE)[0].score == pytest.approx(0.3)
    assert len(YoloOnnxDetector(path, conf_threshold=0.35).detect(IMAGE)) == 0


def test_end2end_model_and_the_one_class_ambiguity(tmp_path):
    out = np.zeros((1, 10, 6), np.float32)
    out[0, 0] = [22, 27, 42, 37, 0.8, 0]
    out[0, 1] = [22, 27, 42, 37, 0.7, 0]  # overlapping, but an end-to-end model has already suppressed
    with pytest.raises(DetectorError, match="fits several layouts"):
        YoloOnnxDetector(make_model(tmp_path / "amb.onnx", out, names="{0: 'person'}"))
    det = YoloOnnxDetector(make_model(tmp_path / "e2e.onnx", out, names="{0: 'person'}",
                                      metadata={"end2end": "True"}))
    assert det.layout == "end2end"
    found = det.detect(IMAGE)
    assert len(found) == 2
    np.testing.assert_allclose(found[0].xyxy, BOX_ORIG_XYXY, atol=1e-4)
    assert YoloOnnxDetector(tmp_path / "amb.onnx", layout="end2end").layout == "end2end"


def test_dynamic_output_dims_are_learnt_from_a_warm_up_run(tmp_path):
    out = v8_output([[32, 32, 20, 10]], [[0.0, 0.6]])
    det = YoloOnnxDetector(make_model(tmp_path / "dyn.onnx", out, dynamic_output=True))
    assert det.layout == "v8"
    assert [d.label for d in det.detect(IMAGE)] == ["robot"]


def test_dynamic_input_uses_input_shape_or_imgsz(tmp_path):
    out = v8_output([[32, 32, 20, 10]], [[0.9, 0.0]])
    path = make_model(tmp_path / "dyn_in.onnx", out, input_hw=(None, None), metadata={"imgsz": "[96, 128]"})
    assert YoloOnnxDetector(path).input_shape == (96, 128)
    assert YoloOnnxDetector(path, input_shape=(64, 64)).input_shape == (64, 64)
    with pytest.raises(DetectorError, match="multiple of the model stride"):
        YoloOnnxDetector(path, input_shape=(50, 64))
    with pytest.raises(DetectorError, match="fixed at 64x64"):
        YoloOnnxDetector(make_model(tmp_path / "fixed.onnx", out), input_shape=(128, 128))


def test_class_filter(tmp_path):
    out = v8_output([[32, 32, 20, 10], [10, 40, 8, 8]], [[0.9, 0.0], [0.0, 0.8]])
    path = make_model(tmp_path / "two.onnx", out)
    assert [d.label for d in YoloOnnxDetector(path, classes=["robot"]).detect(IMAGE)] == ["robot"]
    assert [d.label for d in YoloOnnxDetector(path, classes=[0]).detect(IMAGE)] == ["person"]
    with pytest.raises(DetectorError, match="'cat' is not in the model's names"):
        YoloOnnxDetector(path, classes=["cat"])
    with pytest.raises(DetectorError, match="out of range"):
        YoloOnnxDetector(path, classes=[5])


def test_boxes_are_clipped_and_padding_only_boxes_dropped(tmp_path):
    # (0,0)-(20,16) reaches into the top padding; (0,0)-(10,6) lies wholly in it
    out = v8_output([[10, 8, 20, 16], [5, 3, 10, 6]], [[0.9, 0.0], [0.8, 0.0]])
    found = YoloOnnxDetector(make_model(tmp_path / "clip.onnx", out)).detect(IMAGE)
    assert len(found) == 1
    np.testing.assert_allclose(found[0].xyxy, (0, 0, 40, 16), atol=1e-4)


def test_grey_frames_are_accepted(tmp_path):
    out = v8_output([[32, 32, 20, 10]], [[0.9, 0.0]])
    det = YoloOnnxDetector(make_model(tmp_path / "g.onnx", out))
    np.testing.assert_allclose(det.detect(IMAGE[:, :, 0])[0].xyxy, BOX_ORIG_XYXY, atol=1e-4)
    np.testing.assert_allclose(det.detect(IMAGE[:, :, :1])[0].xyxy, BOX_ORIG_XYXY, atol=1e-4)


def test_no_names_falls_back_to_class_ids(tmp_path):
    det = YoloOnnxDetector(make_model(tmp_path / "nn.onnx", v8_output([[32, 32, 20, 10]], [[0.1, 0.1, 0.9]]),
                                      names=None))
    assert det.names == ("class_0", "class_1", "class_2")
    assert det.detect(IMAGE)[0].label == "class_2"


def test_provider_choice_is_logged_and_unavailable_ones_refused(tmp_path, caplog):
    path = make_model(tmp_path / "p.onnx", v8_output([[32, 32, 20, 10]], [[0.9, 0.0]]))
    with caplog.at_level(logging.INFO, logger="perception.detectors.onnx_session"):
        det = YoloOnnxDetector(path)
    assert det.provider in det.session.get_providers()
    assert any(det.provider in r.getMessage() and "runs on" in r.getMessage() for r in caplog.records)
    with pytest.raises(DetectorError, match="none of the execution providers"):
        YoloOnnxDetector(path, providers=["NoSuchExecutionProvider"])


# -- start-up and input errors -----------------------------------------------------------------------------------
def test_missing_model_file(tmp_path):
    with pytest.raises(DetectorError, match=f"no model file at {tmp_path / 'nope.onnx'}"):
        YoloOnnxDetector(tmp_path / "nope.onnx")
    with pytest.raises(DetectorError, match="not a model file"):
        YoloOnnxDetector(tmp_path)


def test_not_onnx_file(tmp_path):
    bad = tmp_path / "weights.onnx"
    bad.write_bytes(b"this is a PyTorch checkpoint, honest\x00\x01\x02" * 10)
    with pytest.raises(DetectorError, match=f"{bad} is not a readable ONNX model"):
        YoloOnnxDetector(bad)
    empty = tmp_path / "empty.onnx"
    empty.write_bytes(b"")
    with pytest.raises(DetectorError, match="not a readable ONNX model"):
        YoloOnnxDetector(empty)


def test_wrong_output_shape(tmp_path):
    path = make_model(tmp_path / "odd.onnx", np.zeros((1, 7, 50), np.float32))  # 2 classes want 6 rows
    with pytest.raises(DetectorError) as err:
        YoloOnnxDetector(path)
    msg = str(err.value)
    assert str(path) in msg and "matches no supported layout" in msg and "[1, 4 + nc, N]" in msg
    with pytest.raises(DetectorError, match="matches no supported layout"):
        YoloOnnxDetector(make_model(tmp_path / "flat.onnx", np.zeros((1, 300), np.float32)))


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"channels": 1}, "1 channels; expected 3"),
    ({"rank": 3}, "expected rank 4"),
])
def test_wrong_input(tmp_path, kwargs, message):
    path = make_model(tmp_path / "in.onnx", v8_output([[32, 32, 20, 10]], [[0.9, 0.0]]), **kwargs)
    with pytest.raises(DetectorError, match=message):
        YoloOnnxDetector(path)


@pytest.mark.parametrize(("frame", "message"), [
    (np.zeros((96, 128, 3), np.float32), "uint8"),
    (np.zeros((96, 128, 4), np.uint8), "shape"),
    (np.zeros((2, 96, 128, 3), np.uint8), "shape"),
    (np.zeros((0, 128, 3), np.uint8), "empty"),
    ([[0, 1], [2, 3]], "numpy"),
    (None, "numpy"),
])
def test_bad_frames_are_refused(tmp_path, frame, message):
    det = YoloOnnxDetector(make_model(tmp_path / "f.onnx", v8_output([[32, 32, 20, 10]], [[0.9, 0.0]])))
    with pytest.raises(DetectorError, match=message):
        det.detect(frame)
    with pytest.raises(DetectorError, match=message):
        ThermalBlobDetector().detect(frame)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"conf_threshold": 1.5}, "conf_threshold"),
    ({"iou_threshold": -0.1}, "iou_threshold"),
    ({"threads": 0}, "threads"),
    ({"max_detections": 0}, "max_detections"),
    ({"layout": "v7"}, "layout must be one of"),
])
def test_bad_settings(tmp_path, kwargs, message):
    path = make_model(tmp_path / "s.onnx", v8_output([[32, 32, 20, 10]], [[0.9, 0.0]]))
    with pytest.raises(DetectorError, match=message):
        YoloOnnxDetector(path, **kwargs)


# -- registry ----------------------------------------------------------------------------------------------------
def test_registry(tmp_path):
    assert set(DETECTORS) >= {"yolo_onnx", "thermal_blob"}
    known = "blazepose_onnx, cascade, thermal_blob, yolo_onnx"
    with pytest.raises(DetectorError, match=f"unknown detector 'yolo9000'; known detectors: {known}"):
        create_detector("yolo9000")
    with pytest.raises(DetectorError, match="unknown config key.* colour, conff"):
        create_detector("thermal_blob", conff=0.3, colour="red")
    with pytest.raises(DetectorError, match="missing required config key.* model_path"):
        create_detector("yolo_onnx")
    path = make_model(tmp_path / "r.onnx", v8_output([[32, 32, 20, 10]], [[0.9, 0.0]]))
    det = create_detector("yolo_onnx", model_path=path, conf_threshold=0.5, threads=2)
    assert isinstance(det, YoloOnnxDetector) and det.conf_threshold == 0.5
    assert isinstance(create_detector("thermal_blob", aspect_range=(1.5, 3.0)), ThermalBlobDetector)


def test_detection_helpers():
    d = Detection((10.0, 20.0, 30.0, 40.0), 0.5, 0, "person")
    assert d.xyxy == (10.0, 20.0, 40.0, 60.0) and d.center == (25.0, 40.0) and d.area == 1200.0
    assert Detection.from_xyxy(d.xyxy, 0.5, 0, "person") == d
    assert d.source == "detector"


# -- thermal blob ------------------------------------------------------------------------------------------------
def thermal_frame(rng: np.random.Generator, shape=(480, 640), background: int = 70) -> np.ndarray:
    img = rng.normal(background, 3.0, shape)
    return img


def finish(img: np.ndarray) -> np.ndarray:
    return np.clip(cv2.GaussianBlur(img, (5, 5), 1.1), 0, 255).astype(np.uint8)


def test_thermal_blob_finds_an_upright_person_and_rejects_a_radiator():
    rng = np.random.default_rng(3)
    img = thermal_frame(rng)
    img[150:335, 300:400] = rng.normal(150, 3, (185, 100))  # 100 wide x 185 high: ratio 1.85
    img[380:440, 40:240] = rng.normal(155, 3, (60, 200))  # a wide radiator as warm as a person: ratio 0.3
    img[60:300, 520:540] = rng.normal(160, 3, (240, 20))  # a warm pipe: ratio 12
    img[20:60, 40:120] = rng.normal(250, 3, (40, 80))  # a hot machine (43 C), too hot for a person
    det = ThermalBlobDetector()
    assert det.aspect_range == PAPER_ASPECT_RANGE == (1.7, 2.0)
    found = det.detect(finish(img))
    assert len(found) == 1, found
    assert found[0].label == "person" and found[0].class_id == 0 and 0.3 <= found[0].score <= 1.0
    assert box_iou(np.array([found[0].xyxy]), np.array([[300, 150, 400, 335]]))[0, 0] > 0.85
    # a ratio range wide enough for the pipe finds it too
    assert len(ThermalBlobDetector(aspect_range=(1.7, 15.0)).detect(finish(img))) == 2
    # and without the temperature window and any ratio test the machine and the radiator are in too
    assert len(ThermalBlobDetector(aspect_range=(0.1, 15.0), temp_range_c=None).detect(finish(img))) == 4


def test_thermal_blob_keeps_cool_legs_and_a_floating_head_with_the_body():
    rng = np.random.default_rng(4)
    img = thermal_frame(rng)
    img[200:300, 280:360] = rng.normal(150, 2, (100, 80))  # torso
    img[300:420, 290:350] = rng.normal(100, 2, (120, 60))  # legs: only 30 levels above the room
    img[170:196, 305:335] = rng.normal(175, 2, (26, 30))  # head, a 4 px gap above the torso
    found = ThermalBlobDetector(aspect_range=(2.0, 4.0)).detect(finish(img))
    assert len(found) == 1, found
    assert box_iou(np.array([found[0].xyxy]), np.array([[280, 170, 360, 420]]))[0, 0] > 0.85


def test_thermal_blob_sees_nothing_in_a_frame_without_heat():
    rng = np.random.default_rng(5)
    assert ThermalBlobDetector().detect(finish(thermal_frame(rng))) == []
    assert ThermalBlobDetector(aspect_range=(0.1, 20), fill_range=(0, 1)).detect(finish(thermal_frame(rng))) == []


def test_thermal_blob_fixed_otsu_and_temperature_thresholds():
    rng = np.random.default_rng(6)
    img = thermal_frame(rng)
    img[150:335, 300:400] = rng.normal(130, 3, (185, 100))  # grey 130: 29.3 C with the simulator's mapping
    frame = finish(img)
    det = ThermalBlobDetector()  # hot_c 27 C: (27 - 14) * 255 / 30 = grey 110.5
    assert det.threshold == pytest.approx(110.5)
    assert len(det.detect(frame)) == 1
    assert len(ThermalBlobDetector(threshold="otsu").detect(frame)) == 1
    assert len(ThermalBlobDetector(threshold=110).detect(frame)) == 1
    assert len(ThermalBlobDetector(threshold=140, hysteresis=False).detect(frame)) == 0
    assert len(ThermalBlobDetector(hot_c=30.0, hysteresis=False).detect(frame)) == 0
    assert len(ThermalBlobDetector(temp_range_c=(33.0, 38.0)).detect(frame)) == 0  # too cool for that window
    # another camera's radiometric mapping: the same grey levels are other temperatures
    assert len(ThermalBlobDetector(thermal_range_c=(0.0, 30.0)).detect(frame)) == 0
    with pytest.raises(DetectorError, match="threshold must be"):
        ThermalBlobDetector(threshold="mean")
    with pytest.raises(DetectorError, match="aspect_range"):
        ThermalBlobDetector(aspect_range=(2.0, 1.0))
    with pytest.raises(DetectorError, match="ring_center"):
        ThermalBlobDetector(ring_center=(1.0,))


def test_thermal_blob_says_why_it_refused_a_blob():
    rng = np.random.default_rng(9)
    img = thermal_frame(rng)
    img[380:440, 40:240] = rng.normal(150, 3, (60, 200))
    det = ThermalBlobDetector()
    (blob,) = det.candidates(finish(img))
    score, why = det.judge(blob)
    assert score is None and "outside aspect_range (1.7, 2.0)" in why


def test_thermal_blob_on_a_ring_image_measures_along_the_radius():
    """In an O-D ring a standing person points along the radius: here lying horizontally right of the centre."""
    rng = np.random.default_rng(7)
    h, w = 480, 640
    img = thermal_frame(rng, (h, w))
    img[225:255, 450:540] = rng.normal(150, 3, (30, 90))  # 90 px radially, 30 px across: radial ratio 3
    frame = finish(img)
    yy, xx = np.mgrid[:h, :w]
    r = np.hypot(xx - (w - 1) / 2, yy - (h - 1) / 2)
    frame[(r > 235) | (r < 40)] = 0
    det = ThermalBlobDetector()
    assert det.is_ring(frame)
    found = det.detect(frame)
    assert len(found) == 1
    assert box_iou(np.array([found[0].xyxy]), np.array([[450, 225, 540, 255]]))[0, 0] > 0.8
    # read as a perspective image the same blob is lying down (ratio 0.33) and refused
    assert ThermalBlobDetector(ring=False).detect(frame) == []


def test_thermal_blob_accepts_bgr():
    rng = np.random.default_rng(8)
    img = thermal_frame(rng)
    img[150:335, 300:400] = rng.normal(150, 3, (185, 100))
    frame = finish(img)
    a = ThermalBlobDetector().detect(frame)
    b = ThermalBlobDetector().detect(cv2.cvtColor(frame, cv2.COLOR_GRAY2BGR))
    assert [d.box for d in a] == [d.box for d in b] and len(a) == 1


# -- the committed models on fresh simulator frames ---------------------------------------------------------------
def _person_at_3m_bundle(sensors: tuple[str, ...]):
    from sim_fixtures.builder import build_scenario, human, tracker
    from sim_fixtures.simulator import run_stream

    sc = build_scenario(target=human([(4.0, 3.0), (4.0, 3.2)], speed=0.2),
                        robots=[tracker((1.0, 3.0, 0.0), sensors=sensors)], size_m=(8.0, 6.0), seed=11)
    return next(iter(run_stream(sc, max_ticks=1)))["tracker"]


@pytest.mark.parametrize(("model", "sensor", "camera"), [
    ("rgb_detector.onnx", "stereo", "left"),
    ("thermal_detector.onnx", "stereo_ir", "ir_left"),
])
def test_committed_model_finds_a_person_in_fresh_frames(model, sensor, camera):
    path = REPO / "models" / model
    if not path.exists():
        pytest.skip(f"models/{model} is not committed yet")
    det = YoloOnnxDetector(path, conf_threshold=0.25)
    assert "person" in det.names
    bundle = _person_at_3m_bundle((sensor,))
    truth = [b for b in bundle.truth.boxes[camera] if b.kind == "human" and b.box is not None]
    assert truth, "the scenario must put the person in view"
    x, y, w, h = truth[0].box
    found = [d for d in det.detect(bundle.images[camera]) if d.label == "person"]
    assert found, f"{model} found no person at 3 m"
    ious = box_iou(np.array([d.xyxy for d in found]), np.array([[x, y, x + w, y + h]]))[:, 0]
    assert ious.max() >= 0.5, f"best IoU {ious.max():.2f}"
