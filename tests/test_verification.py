"""Track verification (Luo Algorithm 1: IoU and pHash Hamming distance) and the appearance model.

Simulator frames, rendered once per module: two robots (the target and a bystander of the same
class) with obstacles behind them, and two people in red and blue shirts crossing the view.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from perception.verification import (
    AppearanceModel,
    TrackVerifier,
    VerifierConfig,
    hamming,
    iou,
    phash,
)
from sim_fixtures.builder import box, build_scenario, human, robot_target, tracker
from tests.sim_frames import left_frames


def _frames(sc, n):
    return left_frames(sc, n)


@pytest.fixture(scope="module")
def robots():
    """The target robot (red) drives left across the view; a grey robot of the same kind stands further back."""
    sc = build_scenario(target=robot_target([(3.0, 2.2), (3.0, 3.8)], speed=0.4, loop=False),
                        robots=[tracker((1.0, 3.0, 0.0))],
                        bystanders=[robot_target([(3.6, 4.2), (3.6, 1.8)], speed=0.4, loop=False, name="robot2")],
                        obstacles=[box((4.5, 3.0), (0.5, 0.5, 0.8)), box((4.0, 1.5), (0.4, 0.4, 1.2))],
                        seed=3, duration_s=2.0)
    return _frames(sc, 10)


@pytest.fixture(scope="module")
def people():
    """Red-shirted target and blue-shirted bystander walking in opposite directions (5 Hz)."""
    sc = build_scenario(target=human([(3.2, 4.0), (3.2, 2.0)], speed=0.6, color=(200, 30, 30), loop=False),
                        robots=[tracker((1.0, 3.0, 0.0))],
                        bystanders=[human([(4.2, 1.8), (4.2, 4.2)], speed=0.6, color=(30, 60, 200), name="blue",
                                          loop=False)],
                        duration_s=3.0, dt_s=0.2)
    return _frames(sc, 13)


def _beside(b, side=1):
    x, y, w, h = b
    return (x + side * 1.2 * w, y, w, h)


# -- IoU (eq. 6) -----------------------------------------------------------------------------------------------
coord = st.floats(-1000, 1000, allow_nan=False)
size = st.floats(0.01, 1000, allow_nan=False)
boxes = st.tuples(coord, coord, size, size)


@given(boxes, boxes)
def test_iou_is_symmetric_and_in_unit_range(a, b):
    v = iou(a, b)
    assert 0.0 <= v <= 1.0
    assert v == pytest.approx(iou(b, a), abs=1e-12)


@given(boxes)
def test_iou_of_a_box_with_itself_is_one(a):
    assert iou(a, a) == pytest.approx(1.0)


@given(boxes, boxes, st.floats(0, 100), st.booleans())
def test_iou_of_disjoint_boxes_is_zero(a, b, gap, vertical):
    ax, ay, aw, ah = a
    moved = (b[0], ay + ah + gap, b[2], b[3]) if vertical else (ax + aw + gap, b[1], b[2], b[3])
    assert iou(a, moved) == 0.0


def test_iou_known_values():
    assert iou((0, 0, 10, 10), (5, 5, 10, 10)) == pytest.approx(25 / 175)
    assert iou((0, 0, 4, 2), (2, 0, 4, 2)) == pytest.approx(1 / 3)
    assert iou((0, 0, 10, 10), (2, 2, 5, 5)) == pytest.approx(0.25)
    assert iou((0, 0, 0, 10), (0, 0, 0, 10)) == 0.0  # empty boxes overlap nothing


# -- pHash and Hamming distance --------------------------------------------------------------------------------
def test_phash_shape_and_empty_patches(robots):
    img, truth = robots[0]
    h = phash(img, truth["target"].box)
    assert h.shape == (1, 8) and h.dtype == np.uint8
    assert hamming(h, phash(img.copy(), truth["target"].box)) == 0
    assert phash(img, (700, 10, 40, 40)) is None
    assert phash(img, (10, 10, 0, 40)) is None
    assert phash(img, None) is None
    assert phash(img[:, :, 1], truth["target"].box).shape == (1, 8)  # grey works too
    assert phash(img, (-30, -30, 60, 60)) is not None  # clipped to the frame
    with pytest.raises(ValueError, match="uint8"):
        phash(img.astype(np.float32), truth["target"].box)
    with pytest.raises(ValueError, match="8 bytes"):
        hamming(h, np.zeros(4, np.uint8))


def test_hamming_grows_with_shift_and_is_large_against_background(robots):
    limit = VerifierConfig().hamming_max
    by_shift = {1: [], 2: [], 4: []}
    background = []
    for img, truth in robots[:8]:
        x, y, w, h = b = truth["target"].box
        ref = phash(img, b)
        for d in by_shift:
            by_shift[d] += [hamming(ref, phash(img, (x + dx, y + dy, w, h)))
                            for dx, dy in ((d, 0), (-d, 0), (0, d), (0, -d))]
        background += [hamming(ref, phash(img, _beside(b, s))) for s in (-1, 1)]
    means = [np.mean(by_shift[d]) for d in (1, 2, 4)]
    assert means[0] < means[1] < means[2] < np.mean(background), means
    assert max(by_shift[2]) <= limit < min(background), (by_shift[2], background)


def test_hamming_same_target_from_frame_to_frame_is_small(robots):
    limit = VerifierConfig().hamming_max
    d = [hamming(phash(a, ta["target"].box), phash(b, tb["target"].box))
         for (a, ta), (b, tb) in zip(robots, robots[1:], strict=False)]
    assert max(d) <= limit and np.median(d) <= 10, d
    other = [hamming(phash(img, t["target"].box), phash(img, t["robot2"].box)) for img, t in robots]
    assert min(other) > limit, other


# -- the verifier ----------------------------------------------------------------------------------------------
def test_verifier_config_is_validated():
    for kw, field in (({"hamming_max": -1}, "hamming_max"), ({"hamming_max": 65}, "hamming_max"),
                      ({"hamming_max": 1.5}, "hamming_max"), ({"iou_min": 1.5}, "iou_min"),
                      ({"iou_min": "0.3"}, "iou_min"), ({"fail_limit": 0}, "fail_limit"),
                      ({"period": 0}, "period"), ({"period": True}, "period")):
        with pytest.raises(ValueError, match=f"VerifierConfig.{field}"):
            VerifierConfig(**kw)
    cfg = VerifierConfig()
    assert (cfg.hamming_max, cfg.iou_min, cfg.fail_limit, cfg.period) == (18, 0.35, 2, 1)


def test_verifier_accepts_a_good_track_and_moves_the_reference(robots):
    v = TrackVerifier()
    with pytest.raises(RuntimeError, match="before reset"):
        v.check(*robots[0][:1], robots[0][1]["target"].box)
    v.reset(robots[0][0], robots[0][1]["target"].box)
    for img, truth in robots[1:]:
        r = v.check(img, truth["target"].box)
        assert r.checked and r.ok and not r.track_wrong and r.reason == "ok", r
        assert r.iou > 0.7 and r.hamming <= 18
        assert v.ref_box == truth["target"].box  # the paper's hash_prev = hash_cur


@pytest.mark.parametrize("limit", [2, 3])
@pytest.mark.parametrize("wrong", ["background", "robot2"])
def test_verifier_flags_a_wrong_track_after_fail_limit_checks(robots, limit, wrong):
    v = TrackVerifier(VerifierConfig(fail_limit=limit))
    v.reset(robots[0][0], robots[0][1]["target"].box)
    assert v.check(robots[1][0], robots[1][1]["target"].box).ok
    ref_hash, ref_box = v.ref_hash.copy(), v.ref_box
    for k, (img, truth) in enumerate(robots[2:2 + limit], start=1):
        bad = _beside(truth["target"].box) if wrong == "background" else truth["robot2"].box
        r = v.check(img, bad)
        assert r.checked and not r.ok and r.consecutive_fails == k
        assert r.track_wrong == (k == limit), (k, r)
        assert "hamming" in r.reason and "iou" in r.reason, r.reason
        assert r.hamming > 18 and r.iou < 0.35
        assert v.ref_box == ref_box and np.array_equal(v.ref_hash, ref_hash)  # the reference stays


def test_each_criterion_fails_on_its_own(robots):
    (img0, t0), (img1, t1) = robots[:2]
    only_hash = TrackVerifier(VerifierConfig(iou_min=0.0))
    only_hash.reset(img0, t0["target"].box)
    r = only_hash.check(img1, _beside(t1["target"].box))
    assert not r.ok and r.reason.startswith("hamming ") and " > 18" in r.reason and "iou" not in r.reason
    only_iou = TrackVerifier(VerifierConfig(hamming_max=64))
    only_iou.reset(img0, t0["target"].box)
    r = only_iou.check(img1, _beside(t1["target"].box))
    assert not r.ok and r.reason.startswith("iou 0.00 < 0.35") and "hamming" not in r.reason


def test_a_good_box_after_a_failure_is_checked_against_the_kept_reference(robots):
    v = TrackVerifier(VerifierConfig(fail_limit=3))
    v.reset(robots[0][0], robots[0][1]["target"].box)
    assert not v.check(robots[1][0], _beside(robots[1][1]["target"].box)).ok
    r = v.check(robots[2][0], robots[2][1]["target"].box)  # two frames after the reference: still the target
    assert r.ok and r.consecutive_fails == 0 and not r.track_wrong
    assert v.ref_box == robots[2][1]["target"].box


def test_lost_or_empty_boxes_fail(robots):
    v = TrackVerifier(VerifierConfig(fail_limit=2))
    v.reset(robots[0][0], robots[0][1]["target"].box)
    r = v.check(robots[1][0], None)
    assert not r.ok and r.reason == "no box" and r.hamming is None and r.iou is None
    r = v.check(robots[2][0], (900.0, 10.0, 50.0, 50.0))
    assert not r.ok and r.reason.startswith("empty patch") and r.track_wrong
    with pytest.raises(ValueError, match="no pixels inside"):
        v.reset(robots[0][0], (900.0, 10.0, 50.0, 50.0))


def test_verifier_respects_period(robots):
    v = TrackVerifier(VerifierConfig(period=3, fail_limit=1))
    v.reset(robots[0][0], robots[0][1]["target"].box)
    results = [v.check(img, _beside(t["target"].box)) for img, t in robots[1:7]]
    assert [r.checked for r in results] == [False, False, True, False, False, True]
    skipped = results[0]
    assert skipped.ok and skipped.hamming is None and skipped.reason == "skipped (period 3)"
    assert not results[2].ok and results[2].track_wrong
    assert not results[3].checked and not results[3].ok and results[3].track_wrong  # carries the last outcome
    v.reset(robots[6][0], robots[6][1]["target"].box)
    assert [v.check(img, t["target"].box).checked for img, t in robots[7:10]] == [False, False, True]  # restarted


# -- appearance: the target, not a bystander of the same class -------------------------------------------------
def _both_visible(frames):
    return [(img, t) for img, t in frames
            if "target" in t and "blue" in t and min(t["target"].visible_fraction, t["blue"].visible_fraction) > 0.8]


@pytest.mark.parametrize("who,other", [("target", "blue"), ("blue", "target")])
def test_appearance_tells_two_people_apart(people, who, other):
    model = AppearanceModel()
    assert model.learn(people[0][0], people[0][1][who].box)
    frames = _both_visible(people[1:])
    assert len(frames) >= 6
    own, bystander = [], []
    for img, t in frames:
        own.append(model.similarity(img, t[who].box))
        bystander.append(model.similarity(img, t[other].box))
        assert model.matches(img, t[who].box) and not model.matches(img, t[other].box), (own[-1], bystander[-1])
        model.learn(img, t[who].box)
    assert all(0.0 <= s <= 1.0 for s in own + bystander)
    assert min(own) > max(bystander) + 0.2, (own, bystander)


def test_appearance_update_is_slow(people):
    """A few frames learnt on the bystander (a track that briefly switched) do not make it the target."""
    model = AppearanceModel()
    model.learn(people[0][0], people[0][1]["target"].box)
    frames = _both_visible(people[1:])
    for img, t in frames[:3]:
        model.learn(img, t["blue"].box)
    assert model.n_learnt == 4
    img, t = frames[3]
    assert model.matches(img, t["target"].box) and not model.matches(img, t["blue"].box)
    assert not model.learn(img, (900.0, 0.0, 10.0, 10.0))
    assert model.similarity(img, None) == 0.0


def test_appearance_model_checks_its_config():
    with pytest.raises(RuntimeError, match="before learn"):
        AppearanceModel().similarity(np.zeros((10, 10, 3), np.uint8), (0, 0, 5, 5))
    for kw, field in (({"rate": 1.5}, "rate"), ({"threshold": -0.1}, "threshold"), ({"inner": 0.0}, "inner"),
                      ({"hue_bins": 1}, "hue_bins"), ({"hist_weight": 2}, "hist_weight")):
        with pytest.raises(ValueError, match=f"AppearanceModel.{field}"):
            AppearanceModel(**kw)


# -- appearance of a target nearer than fits in view -------------------------------------------------------------
def _figure(shirt, trousers, scale: float, top: float, size=(480, 640)) -> tuple[np.ndarray, tuple]:
    """A standing figure (head, shirt, trousers: 0.15 / 0.4 / 0.45 of its height, 0.3 of it wide) on a grey
    floor and wall, ``scale`` pixels per unit height, its head's top at row ``top`` (above the frame when < 0)."""
    img = np.full((*size, 3), 120, np.uint8)
    img[size[0] * 2 // 3:] = (90, 100, 110)
    h, w = scale, 0.3 * scale
    x = size[1] / 2 - w / 2
    for y0, y1, colour in ((0.0, 0.15, (150, 170, 220)), (0.15, 0.55, shirt), (0.55, 1.0, trousers)):
        r0, r1 = int(round(top + y0 * h)), int(round(top + y1 * h))
        img[max(r0, 0):max(min(r1, size[0]), 0), int(x):int(x + w)] = colour
    box_top = max(top, 0.0)
    return img, (x, box_top, w, min(top + h, size[0]) - box_top)


def test_body_box_extends_a_box_cut_off_by_the_frame():
    model = AppearanceModel()
    frame = np.zeros((480, 640, 3), np.uint8)
    assert model.body_box(frame, (10.0, 0.0, 100.0, 300.0)) == (10.0, 0.0, 100.0, 300.0), "nothing learnt yet"
    model.aspect = 3.0
    assert model.body_box(frame, (10.0, 50.0, 100.0, 200.0)) == (10.0, 50.0, 100.0, 200.0), "not cut off"
    assert model.body_box(frame, (10.0, 0.0, 100.0, 200.0)) == (10.0, -100.0, 100.0, 300.0), "cut at the top"
    assert model.body_box(frame, (10.0, 300.0, 100.0, 180.0)) == (10.0, 300.0, 100.0, 300.0), "at the bottom"
    assert model.body_box(frame, (10.0, 0.0, 100.0, 480.0)) == (10.0, 0.0, 100.0, 480.0), "already as tall"
    assert model.body_box(frame, (10.0, 0.0, 200.0, 480.0)) == (10.0, -60.0, 200.0, 600.0), "cut at both"


def test_a_target_nearer_than_fits_in_view_still_looks_like_itself():
    """Learnt whole at 3 m, seen at 1 m with its head and half its shirt above the frame: the inner part of the
    cut box is mostly trousers, the learnt one mostly shirt. Compared as the whole body behind the cut box it
    matches; a person in other clothes at the same range does not."""
    red, blue, green, black = (40, 40, 200), (160, 60, 30), (40, 170, 40), (30, 30, 30)
    model = AppearanceModel()
    far, box = _figure(red, blue, 240.0, 100.0)
    assert model.learn(far, box) and model.aspect == pytest.approx(1 / 0.3, rel=0.01)
    half = (0.0, box[1], box[2] / 2, box[3])  # half out of the frame at the left: its width is not the body's
    shifted = np.roll(far, -int(box[0] + box[2] / 2), axis=1)
    assert model.learn(shifted, half, rate=1.0) and model.aspect == pytest.approx(1 / 0.3, rel=0.01)
    model = AppearanceModel()
    assert model.learn(far, box)
    near, near_box = _figure(red, blue, 720.0, -300.0)
    assert near_box[1] == 0.0, "cut off at the top"
    other, other_box = _figure(green, black, 720.0, -300.0)
    assert model.matches(near, near_box), model.similarity(near, near_box)
    assert not model.matches(other, other_box), model.similarity(other, other_box)
    whole = model.similarity(near, near_box)
    model.aspect = None  # compared as the cut box is
    assert model.similarity(near, near_box) < whole - 0.1
