"""Tracker plugins on simulator frames: accuracy against ground truth, input checks, registry, reinit.

Frames are rendered once per module (a tick costs 20-100 ms here). Figures measured when these
bounds were set (31 frames, a 70x82 px robot crossing at 0.5 m/s, 2 m away): mean IoU against truth
KCF 0.93 (0.86 without the update-after-init), CSRT 0.91, MIL 0.91.
"""

from __future__ import annotations

import numpy as np
import pytest

from perception.trackers import TRACKERS, Tracker, TrackerError, create_tracker, tracker_options
from perception.verification import iou
from sim_fixtures.builder import build_scenario, robot_target, tracker
from tests.sim_frames import left_frames


def _frames(sc, n):
    return left_frames(sc, n)


@pytest.fixture(scope="module")
def crossing():
    """A target robot crossing the view from left to right, 2 m in front of the camera."""
    sc = build_scenario(target=robot_target([(3.0, 4.0), (3.0, 1.8)], speed=0.5, loop=False),
                        robots=[tracker((1.0, 3.0, 0.0))], duration_s=3.0)
    return _frames(sc, 31)


@pytest.fixture(scope="module")
def leaving():
    """A target robot driving out of the view through the left edge (10 Hz)."""
    sc = build_scenario(target=robot_target([(2.5, 3.6), (2.5, 5.6)], speed=1.0, loop=False),
                        robots=[tracker((1.0, 3.0, 0.0))], duration_s=2.0, dt_s=0.1)
    return _frames(sc, 15)


def _follow(trk, frames):
    img0, truth0 = frames[0]
    trk.init(img0, truth0["target"].box)
    ious = []
    for img, truth in frames[1:]:
        ok, box = trk.update(img)
        ious.append(iou(box, truth["target"].box) if ok else 0.0)
    return np.array(ious)


def _inside(box, shape):
    x, y, w, h = box
    return w > 0 and h > 0 and x >= 0 and y >= 0 and x + w <= shape[1] and y + h <= shape[0]


# MIL samples from a random generator inside OpenCV that no seed reaches (cv2.setRNGSeed does not make it repeat):
# its mean IoU here depends on the MIL tracks run before it in the process, seen 0.73-0.92
@pytest.mark.parametrize("name,bound", [("kcf", 0.85), ("csrt", 0.8), ("mil", 0.7)])
def test_tracker_follows_a_crossing_robot(crossing, name, bound):
    trk = create_tracker(name)
    ious = _follow(trk, crossing)
    assert ious.mean() > bound, (name, ious.round(2))
    assert ious.min() > 0.6, (name, ious.round(2))
    assert trk.last_update_ms > 0


def test_kcf_update_after_init_is_clearly_better(crossing):
    with_train = _follow(create_tracker("kcf"), crossing).mean()
    without = _follow(create_tracker("kcf", train_on_init=False), crossing).mean()
    assert with_train > without + 0.04, (with_train, without)


def test_kcf_tracks_grey_frames(crossing):
    grey = [(img[:, :, 1].copy(), truth) for img, truth in crossing[:10]]
    assert _follow(create_tracker("kcf"), grey).mean() > 0.8


@pytest.mark.parametrize("name", sorted(TRACKERS))
def test_box_stays_inside_the_frame_as_the_target_leaves(leaving, name):
    trk = create_tracker(name)
    img0, truth0 = leaving[0]
    trk.init(img0, truth0["target"].box)
    results = [trk.update(img) for img, _ in leaving[1:]]
    for ok, box in results:
        assert (box is not None) == ok
        if ok:
            assert _inside(box, img0.shape), box
    if name == "kcf":  # gone from the view: KCF says so (MIL never reports failure, CSRT sometimes not)
        assert results[-1] == (False, None)
        assert results[0][0]


def test_init_box_partly_outside_is_clipped(crossing):
    img, _ = crossing[0]
    trk = create_tracker("kcf")
    trk.init(img, (-20.5, 400.0, 80.0, 120.0))
    assert trk.box == (0.0, 400.0, 60.0, 80.0)
    ok, box = trk.update(img)
    assert ok and _inside(box, img.shape)


def test_kcf_reinit_changes_the_box_size(crossing):
    (img0, t0), (img1, t1), (img2, _) = crossing[:3]
    trk = create_tracker("kcf")
    trk.init(img0, t0["target"].box)
    ok, box = trk.update(img1)
    assert ok and box[2:] == t0["target"].box[2:]  # KCF never changes the size by itself
    x, y, w, h = t1["target"].box
    bigger = (x - 10, y - 10, w + 20, h + 20)
    trk.reinit(img1, bigger)
    ok, box = trk.update(img2)
    assert ok and box[2:] == (w + 20, h + 20)


@pytest.mark.parametrize("name", sorted(TRACKERS))
def test_bad_input_is_refused_clearly(crossing, name):
    img, truth = crossing[0]
    box = truth["target"].box
    trk = create_tracker(name)
    assert isinstance(trk, Tracker) and trk.name == name
    with pytest.raises(TrackerError, match="before init"):
        trk.update(img)
    with pytest.raises(TrackerError, match="uint8"):
        trk.init(img.astype(np.uint16) * 256, box)
    with pytest.raises(TrackerError, match="shape"):
        trk.init(np.zeros((480, 640, 4), np.uint8), box)
    with pytest.raises(TrackerError, match="empty"):
        trk.init(img, (100.0, 100.0, 0.0, 40.0))
    with pytest.raises(TrackerError, match="outside"):
        trk.init(img, (700.0, 100.0, 40.0, 40.0))
    with pytest.raises(TrackerError, match="numbers"):
        trk.init(img, (1.0, 2.0, 3.0))
    trk.init(img, box)
    with pytest.raises(TrackerError, match="initialised on 640x480"):
        trk.update(img[:240, :320])


def test_registry_refuses_unknown_names_and_keys():
    with pytest.raises(TrackerError, match="known trackers: csrt, kcf, mil"):
        create_tracker("mosse")
    with pytest.raises(TrackerError, match="unknown config key.*detect_treshold"):
        create_tracker("kcf", detect_treshold=0.3)
    with pytest.raises(TrackerError, match="detect_thresh must be in"):
        create_tracker("kcf", detect_thresh=1.5)
    with pytest.raises(TrackerError, match="sigma must be float"):
        create_tracker("kcf", sigma="wide")
    with pytest.raises(TrackerError, match="desc_pca has unknown feature"):
        create_tracker("kcf", desc_pca="hog")
    with pytest.raises(TrackerError, match="window_function"):
        create_tracker("csrt", window_function="box")
    kcf = create_tracker("kcf", detect_thresh=0.3, desc_pca="gray+cn", max_patch_size=100 * 100)
    assert kcf.config["desc_pca"] == 3 and kcf.config["detect_thresh"] == 0.3
    assert create_tracker().name == "kcf"
    opts = tracker_options("kcf")
    assert opts["detect_thresh"] == 0.4 and opts["train_on_init"] is True and "interp_factor" in opts
