"""The ``cascade`` detector plugin and the LBP cascade training (models/training/train_cascade.py).

The numpy trainer's features, stage sums and XML are checked against cv2.CascadeClassifier itself
(the independent reference): the same windows pass and the same level weights come back. The
committed cascade is run on freshly rendered simulator images.
"""

from __future__ import annotations

import itertools
import os
import shutil
import stat
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from models.training import train_cascade as tc
from models.training.lbp_cascade import (
    Cascade,
    all_codes,
    best_split,
    codes_of,
    feature_rects,
    integrals,
    subset_words,
    train_stage,
)
from perception.detection_metrics import ImageDetections, ImageTruth, box_iou, evaluate
from perception.detectors import DETECTORS, DetectorError, create_detector
from perception.detectors.cascade import DEFAULT_MODEL, CascadeDetector

REPO = Path(__file__).resolve().parents[1]
HAAR_FULLBODY = Path(cv2.data.haarcascades) / "haarcascade_fullbody.xml"
# recall of the committed cascade (defaults) at IoU 0.5 on the seeded sample below: measured 0.458 (11 of 24
# people; precision 0.50 at any score), asserted with a margin
MIN_RECALL = 0.35


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> Path:
    """A small RGB dataset from the generator, with a seed no model was trained or evaluated on."""
    from sim_fixtures.dataset import DatasetSpec, generate

    out = tmp_path_factory.mktemp("cascade_data")
    generate(DatasetSpec(out=out, n=24, seed=4242, modality="rgb", split=(1.0, 0.0, 0.0)), progress=False)
    return out


def _truth(root: Path, split: str = "train") -> list[tuple[np.ndarray, np.ndarray]]:
    from models.training.data import list_images, read_labels

    out = []
    for p in list_images(root, split):
        img = cv2.imread(str(p))
        classes, boxes = read_labels(root / "labels" / split / f"{p.stem}.txt", img.shape[1], img.shape[0])
        out.append((img, boxes[classes == 0].astype(np.float64)))
    return out


# -- the plugin ---------------------------------------------------------------------------------------------------
def test_registry_lists_cascade_and_builds_it_with_the_committed_model():
    assert "cascade" in DETECTORS
    det = create_detector("cascade", min_neighbors=2)
    assert isinstance(det, CascadeDetector) and det.names == ("person",) and det.min_neighbors == 2
    assert det.model_path == DEFAULT_MODEL and DEFAULT_MODEL.is_file()
    assert det.window is not None and det.n_stages >= 1


def test_missing_or_unreadable_xml_is_a_clear_error(tmp_path):
    missing = tmp_path / "nope" / "cascade.xml"
    with pytest.raises(DetectorError, match=f"no cascade XML at {missing}"):
        CascadeDetector(missing)
    with pytest.raises(DetectorError, match="a folder"):
        CascadeDetector(tmp_path)
    corrupt = tmp_path / "corrupt.xml"
    corrupt.write_text("<?xml version='1.0'?>\n<opencv_storage><cascade><stageType>BOO")
    with pytest.raises(DetectorError, match=f"{corrupt}"):
        CascadeDetector(corrupt)
    onnx = REPO / "models" / "rgb_detector.onnx"
    with pytest.raises(DetectorError, match="rgb_detector.onnx"):
        CascadeDetector(onnx)
    not_cascade = tmp_path / "other.xml"
    not_cascade.write_text("<?xml version='1.0'?>\n<opencv_storage><x>1</x></opencv_storage>\n")
    with pytest.raises(DetectorError, match=f"{not_cascade}.*(not a readable|holds no) OpenCV cascade"):
        CascadeDetector(not_cascade)


@pytest.mark.parametrize("bad, match", [
    ({"scale_factor": 1.0}, "scale_factor"), ({"min_neighbors": -1}, "min_neighbors"),
    ({"min_size": (0, 10)}, "min_size"), ({"max_size": (10, 10), "min_size": (20, 40)}, "smaller than min_size"),
    ({"class_name": ""}, "class_name"), ({"conf_threshold": 2}, "conf_threshold"),
    ({"max_detections": 0}, "max_detections"), ({"neighbour_scale": 0}, "neighbour_scale"),
])
def test_bad_options_are_refused_by_name(bad, match):
    with pytest.raises(DetectorError, match=match):
        CascadeDetector(**bad)


def test_bad_frames_are_refused():
    det = CascadeDetector()
    with pytest.raises(DetectorError):
        det.detect(np.zeros((10, 10, 3), np.float32))
    with pytest.raises(DetectorError):
        det.detect("image.png")


def test_committed_cascade_finds_people_in_rendered_images(rendered):
    det = CascadeDetector()
    dets, truths = [], []
    for img, boxes in _truth(rendered):
        found = det.detect(img)
        assert all(0.0 < d.score < 1.0 and d.label == "person" for d in found)
        assert [d.score for d in found] == sorted((d.score for d in found), reverse=True)
        dets.append(ImageDetections(np.array([d.xyxy for d in found]).reshape(-1, 4),
                                    np.array([d.score for d in found]), np.zeros(len(found), np.int64)))
        truths.append(ImageTruth(boxes.reshape(-1, 4), np.zeros(len(boxes), np.int64)))
    result = evaluate(dets, truths, ("person",), conf_threshold=0.0)
    assert result["per_class"]["person"]["n_gt"] >= 10
    assert result["recall"] >= MIN_RECALL, result
    assert det.last_timings_ms["inference"] > 0


def test_grey_and_bgr_frames_give_the_same_detections(rendered):
    img, _ = _truth(rendered)[0]
    det = CascadeDetector()
    grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    assert [(d.box, d.score) for d in det.detect(img)] == [(d.box, d.score) for d in det.detect(grey)]


def test_a_haar_cascade_loads_and_runs(rendered):
    det = create_detector("cascade", model_path=str(HAAR_FULLBODY), min_neighbors=1)
    img, _ = _truth(rendered)[0]
    found = det.detect(img)
    assert isinstance(found, list) and det.window == (14, 28) and det.n_stages > 10
    assert all(0.0 < d.score < 1.0 for d in found)


def test_grouping_matches_cv2_and_scores_rise_with_neighbours(rendered):
    det = CascadeDetector(min_neighbors=2)
    img, _ = _truth(rendered)[1]
    rects, weights = det.raw_windows(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY))
    boxes, counts, _ = det.group(rects, weights)
    ref, ref_counts = cv2.groupRectangles(rects.tolist(), 2, 0.2)
    assert np.array_equal(boxes, np.asarray(ref, np.float64).reshape(-1, 4))
    assert np.array_equal(counts, np.asarray(ref_counts, np.float64).reshape(-1))
    # grouped with cv2's own detectMultiScale (same grouping) gives the same boxes
    own = det.classifier.detectMultiScale(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), scaleFactor=det.scale_factor,
                                          minNeighbors=2)
    assert sorted(map(tuple, np.asarray(own).reshape(-1, 4).tolist())) == sorted(map(tuple, boxes.astype(int).tolist()))


@settings(max_examples=50, deadline=None)
@given(st.integers(1, 60), st.integers(1, 60), st.floats(-5, 5))
def test_score_is_monotonic_in_neighbours_and_margin(n1, n2, m):
    det = CascadeDetector()
    lo, hi = sorted((n1, n2))
    assert det.score(np.array([lo]), np.array([m]))[0] <= det.score(np.array([hi]), np.array([m]))[0]
    assert det.score(np.array([lo]), np.array([m]))[0] <= det.score(np.array([lo]), np.array([m + 1.0]))[0]
    assert 0.0 < det.score(np.array([lo]), np.array([m]))[0] < 1.0


# -- the numpy trainer against cv2 ----------------------------------------------------------------------------
def _synthetic_windows(n: int, w: int, h: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Blurred noise windows; positives carry a brighter upright bar (something to learn)."""
    rng = np.random.default_rng(seed)
    samples = np.stack([cv2.GaussianBlur(rng.integers(0, 256, (h, w)).astype(np.uint8), (3, 3), 0)
                        for _ in range(n)])
    y = np.where(np.arange(n) % 2 == 0, 1.0, -1.0)
    bar = samples[y > 0, h // 4:3 * h // 4, w // 3:2 * w // 3].astype(np.int32) + 40
    samples[y > 0, h // 4:3 * h // 4, w // 3:2 * w // 3] = np.clip(bar, 0, 255)
    return samples, y


def test_lbp_codes_of_all_features_match_the_per_feature_path():
    samples, _ = _synthetic_windows(20, 12, 18, 1)
    rects = feature_rects(12, 18)
    assert len(rects) == sum((12 - 3 * bw + 1) * (18 - 3 * bh + 1) for bw in range(1, 5) for bh in range(1, 7))
    assert np.array_equal(all_codes(samples), codes_of(integrals(samples), rects).T)


def test_trained_xml_is_evaluated_by_cv2_exactly_as_by_the_trainer(tmp_path):
    w, h = 12, 24
    samples, y = _synthetic_windows(400, w, h, 2)
    codes = all_codes(samples)
    cascade = Cascade(w, h, feature_rects(w, h))
    for k in range(3):  # three different stages (each on a different half of the data)
        sel = np.arange(len(y)) % 3 != k
        stage, report = train_stage(codes[:, sel], y[sel], 0.99, 0.4, max_weak=5)
        assert report.hit_rate >= 0.99
        cascade.stages.append(stage)
    xml = tmp_path / "c.xml"
    xml.write_text(cascade.to_xml("test cascade"))
    clf = cv2.CascadeClassifier(str(xml))
    assert not clf.empty()
    ii = integrals(samples)
    ours = cascade.accept(ii)
    weights_ours = cascade.last_sum(ii)
    cv2_accepts = []
    for i, s in enumerate(samples):  # a window-sized image: cv2 tests exactly one window
        rects, _, lw = clf.detectMultiScale3(s, scaleFactor=1.1, minNeighbors=0, minSize=(w, h), maxSize=(w, h),
                                             outputRejectLevels=True)
        cv2_accepts.append(len(rects) > 0)
        if len(rects):
            assert float(np.ravel(lw)[0]) == pytest.approx(float(weights_ours[i]), abs=1e-5)
    assert 0 < ours.sum() < len(ours)  # the check means something: some pass, some fail
    assert np.array_equal(np.array(cv2_accepts), ours)


def test_the_committed_cascade_read_back_writes_the_same_xml_and_judges_windows_as_cv2(rendered):
    committed = Cascade.from_xml(str(DEFAULT_MODEL))
    body = DEFAULT_MODEL.read_text().split("-->", 1)[1].strip()
    committed.params = {"min_hit_rate": 0.995, "max_false_alarm": 0.5, "weight_trim": 0.95, "max_weak": 100}
    assert committed.to_xml().split("\n", 1)[1].strip() == body
    window = (committed.width, committed.height)
    crops = tc.collect(rendered, "train", "person", window, progress=False).positives  # people: some pass
    ours = committed.accept(integrals(crops))
    clf = cv2.CascadeClassifier(str(DEFAULT_MODEL))
    theirs = np.array([len(clf.detectMultiScale(c, scaleFactor=1.1, minNeighbors=0, minSize=window,
                                                maxSize=window)) > 0 for c in crops])
    assert ours.sum() > 0 and np.array_equal(ours, theirs)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 4), st.sampled_from([-1.0, 1.0]), st.floats(0.01, 1.0)),
                min_size=3, max_size=30))
def test_best_split_is_the_best_subset_by_brute_force(rows):
    """Breiman's sorted-prefix search finds the subset of codes that brute force over all subsets finds."""
    codes = np.array([r[0] for r in rows])
    y = np.array([r[1] for r in rows])
    wts = np.array([r[2] for r in rows])
    w_hist = np.bincount(codes, weights=wts, minlength=256)[None, :]
    s_hist = np.bincount(codes, weights=wts * y, minlength=256)[None, :]
    present = np.unique(codes)
    if len(present) < 2:
        return
    _, left, lv, rv, gain = best_split(w_hist, s_hist)

    def sse(mask: np.ndarray) -> float:
        inside = mask[codes]
        err = 0.0
        for part in (inside, ~inside):
            if part.any():
                mean = (wts[part] * y[part]).sum() / wts[part].sum()
                err += float((wts[part] * (y[part] - mean) ** 2).sum())
        return err

    brute = min(sse(np.isin(np.arange(256), subset)) for k in range(1, len(present))
                for subset in itertools.combinations(present, k))
    assert sse(left) == pytest.approx(brute, rel=1e-9, abs=1e-12)
    inside = left[codes]
    assert lv == pytest.approx((wts[inside] * y[inside]).sum() / wts[inside].sum())
    assert rv == pytest.approx((wts[~inside] * y[~inside]).sum() / wts[~inside].sum())


@given(st.lists(st.integers(0, 255), max_size=40, unique=True))
def test_subset_words_set_bit_c_of_word_c_over_32(codes):
    left = np.zeros(256, bool)
    left[codes] = True
    words = subset_words(left).astype(np.int64) & 0xFFFFFFFF
    for c in range(256):
        assert bool(words[c >> 5] >> (c & 31) & 1) == left[c]


@given(st.floats(1, 300), st.floats(1, 300), st.floats(0.3, 5))
def test_window_box_keeps_the_box_and_takes_the_aspect(w, h, aspect):
    x, y, ww, hh = tc.window_box((10.0, 20.0, 10.0 + w, 20.0 + h), aspect)
    assert hh / ww == pytest.approx(aspect)
    assert ww >= w - 1e-9 and hh >= h - 1e-9  # grown, never cut
    assert x + ww / 2 == pytest.approx(10.0 + w / 2) and y + hh / 2 == pytest.approx(20.0 + h / 2)


# -- the training script --------------------------------------------------------------------------------------
def _exe(folder: Path, name: str) -> None:
    p = folder / name
    p.write_text("#!/bin/sh\nexit 0\n")
    p.chmod(p.stat().st_mode | stat.S_IXUSR)


def test_tool_check_names_each_missing_binary_and_how_to_get_it(tmp_path):
    with pytest.raises(tc.ToolMissing, match="opencv_createsamples and opencv_traincascade not found") as err:
        tc.check_tools(path=str(tmp_path))
    assert "apt-get install libopencv-dev" in str(err.value) and "--backend python" in str(err.value)
    _exe(tmp_path, "opencv_createsamples")
    with pytest.raises(tc.ToolMissing, match=r"^opencv_traincascade not found on PATH"):
        tc.check_tools(path=str(tmp_path))
    _exe(tmp_path, "opencv_traincascade")
    assert set(tc.check_tools(path=str(tmp_path))) == set(tc.TOOLS)


def test_opencv_backend_without_the_tools_exits_2_with_the_message(tmp_path, monkeypatch, capsys, rendered):
    monkeypatch.setenv("PATH", str(tmp_path))
    code = tc.main(["--data", str(rendered), "--out", str(tmp_path / "c.xml"), "--backend", "opencv", "--quiet"])
    assert code == 2
    err = capsys.readouterr().err
    assert "opencv_traincascade not found on PATH" in err and "apt-get install libopencv-dev" in err
    assert not (tmp_path / "c.xml").exists()


def test_the_tool_runner_streams_lines_and_kills_at_the_deadline(tmp_path):
    """What the opencv backend relies on, with a real process in place of opencv_traincascade."""
    import signal
    import time

    script = "echo '===== TRAINING 0-stage ====='; echo 'END>'; sleep 30; echo never"
    seen: list[str] = []
    log = tmp_path / "log.txt"
    code, killed = tc.run_tool(["sh", "-c", script], tmp_path, log, time.monotonic() + 1.0, seen.append)
    assert killed and code == -signal.SIGKILL  # killed at the deadline, not left to finish its sleep
    assert "===== TRAINING 0-stage =====" in seen and "END>" in seen and "never" not in seen
    assert log.read_text().split() == ["=====", "TRAINING", "0-stage", "=====", "END>"]
    code, killed = tc.run_tool(["sh", "-c", "echo done; exit 3"], tmp_path, log)
    assert (code, killed) == (3, False)
    assert log.read_text().split()[-1] == "done" and "never" not in log.read_text()  # appended to the same log


def test_bad_arguments_and_data_are_refused(tmp_path, capsys, rendered):
    assert tc.main(["--data", str(tmp_path), "--out", str(tmp_path / "c.xml"), "--quiet"]) == 2
    assert "data.yaml" in capsys.readouterr().err
    assert tc.main(["--data", str(rendered), "--class", "dog", "--backend", "python", "--quiet"]) == 2
    assert "class 'dog' is not in" in capsys.readouterr().err
    assert tc.main(["--data", str(rendered), "--max-false-alarm", "1.5", "--quiet"]) == 2
    assert "--max-false-alarm" in capsys.readouterr().err


def test_positives_are_the_class_boxes_mirrored(rendered):
    s = tc.collect(rendered, "train", "person", (8, 20), progress=False)
    assert s.positives.shape == (2 * s.n_boxes, 20, 8) and s.n_boxes == sum(len(b) for b in s.boxes)
    assert np.array_equal(s.positives[1], s.positives[0][:, ::-1])


def test_negative_windows_keep_off_the_class_boxes(rendered):
    s = tc.collect(rendered, "train", "person", (8, 20), progress=False)
    src = tc.NegativeSource(s, (8, 20), seed=0, neg_iou=0.3, per_image=10)
    for i in range(len(s.images)):
        rects = src._random_rects((480, 640), 50)
        free = src._free(rects, s.boxes[i])
        if len(s.boxes[i]) and free.any():
            xyxy = np.column_stack([rects[:, :2], rects[:, :2] + rects[:, 2:]])[free]
            assert box_iou(xyxy, s.boxes[i]).max() < 0.3


def test_tiny_python_training_writes_a_cascade_cv2_and_the_plugin_load(tmp_path, rendered):
    out = tmp_path / "tiny.xml"
    code = tc.main(["--data", str(rendered), "--out", str(out), "--backend", "python", "--width", "8",
                    "--height", "20", "--num-stages", "2", "--max-weak", "6", "--num-neg", "60",
                    "--work", str(tmp_path / "work"), "--report", str(tmp_path / "r.json"), "--quiet"])
    assert code == 0 and out.is_file()
    det = CascadeDetector(out, min_neighbors=1)
    assert det.window == (8, 20) and det.n_stages == 2
    img, _ = _truth(rendered)[0]
    small = cv2.resize(img, (48, 40))  # a 2-stage cascade accepts much: a small frame keeps the windows few
    assert all(d.label == "person" and 0 < d.score < 1 for d in det.detect(small))
    # deterministic: the same seed gives the same cascade (the comment holds the timings)
    again = tmp_path / "again.xml"
    tc.main(["--data", str(rendered), "--out", str(again), "--backend", "python", "--width", "8", "--height", "20",
             "--num-stages", "2", "--max-weak", "6", "--num-neg", "60", "--work", str(tmp_path / "w2"), "--quiet"])
    body = [t.split("-->", 1)[1] for t in (out.read_text(), again.read_text())]
    assert body[0] == body[1]


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("opencv_traincascade") is None or shutil.which("opencv_createsamples") is None,
                    reason="opencv_traincascade/opencv_createsamples not on PATH (OpenCV 4 dropped them; Debian 12's "
                           "libopencv-dev does not ship them)")
def test_tiny_opencv_training_writes_a_loadable_cascade(tmp_path, rendered):
    out = tmp_path / "tool.xml"
    code = tc.main(["--data", str(rendered), "--out", str(out), "--backend", "opencv", "--width", "8", "--height",
                    "20", "--num-stages", "2", "--num-neg", "60", "--work", str(tmp_path / "work"), "--quiet"])
    assert code == 0
    assert CascadeDetector(out).n_stages >= 1
    assert os.path.getsize(out) > 0


def test_the_mission_runs_on_the_cascade_by_name_with_its_committed_model():
    """`detector.plugin = "cascade"` alone is enough: the committed XML is its default model."""
    from app.config import load_mission_config
    from app.mission import run_mission
    from sim_fixtures.scenario import load_scenario

    scenario = load_scenario("bystander")
    config = load_mission_config(None, {**scenario.mission, "detector": {"plugin": "cascade"}})
    out = run_mission(scenario, config, max_ticks=60)
    assert out["estimate_coverage"] > 0.8 and out["rmse_m"] < 0.2  # measured: 100 %, 0.074 m over 90 ticks
