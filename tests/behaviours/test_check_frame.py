"""CheckFrame (a frame the pipeline can use, or a skipped one, counted) and SkipFrame (what a skipped frame
leaves on the blackboard: nothing of the last frame, the target filter's prediction while it is fresh)."""

from __future__ import annotations

import numpy as np
import pytest
from py_trees.common import Status

from behaviours.context import (
    CLOCK,
    FRAME,
    FRAME_LAST_GOOD_T,
    FRAME_SKIPPED,
    PER_FRAME,
    TARGET_BOX,
    TARGET_ESTIMATE,
)
from behaviours.perceive import CheckFrame, SkipFrame
from tests.behaviours.conftest import Board, tick
from tests.behaviours.scenes import bundle, textured_image


def _check(ctx):
    return CheckFrame("CheckFrame", ctx), Board(ctx)


def test_a_good_frame_passes_and_sets_the_last_good_time(make_ctx) -> None:
    ctx = make_ctx()
    node, bb = _check(ctx)
    bb.write(**{FRAME: bundle(t=1.25, tick=3), CLOCK: 1.25})
    assert tick(node) == Status.SUCCESS
    assert bb[FRAME_LAST_GOOD_T] == 1.25
    assert bb[FRAME_SKIPPED] is None
    assert ctx.counters.skipped_frames == 0


@pytest.mark.parametrize("frame, why", [
    (None, "no frame"),
    (bundle(images={}), "no 'left' image"),
    (bundle(images={"right": textured_image()}), "only another camera's image"),
    (bundle(image=textured_image()[:240, :320]), "wrong size"),
    (bundle(image=textured_image()[:, :, 0].T.copy()), "transposed grey image"),
    (bundle(image=textured_image().astype(np.float32)), "wrong dtype"),
    (bundle(image=textured_image().astype(np.uint16)), "16-bit"),
    (bundle(images={"left": [[0] * 640] * 480}), "not an array"),
])
def test_an_unusable_frame_fails_and_is_counted(make_ctx, frame, why) -> None:
    ctx = make_ctx()
    node, bb = _check(ctx)
    bb.write(**{FRAME: frame, CLOCK: 0.0})
    assert tick(node) == Status.FAILURE, why
    assert ctx.counters.skipped_frames == 1
    assert bb[FRAME_SKIPPED] == 1
    assert bb[FRAME_LAST_GOOD_T] is None, "a skipped frame is not a good one"
    assert node.feedback_message.startswith("skipped")


def test_time_going_backwards_is_skipped_and_the_last_good_time_kept(make_ctx) -> None:
    ctx = make_ctx()
    node, bb = _check(ctx)
    bb.write(**{FRAME: bundle(t=2.0, tick=10), CLOCK: 2.0})
    assert tick(node) == Status.SUCCESS
    bb.write(**{FRAME: bundle(t=1.9, tick=11), CLOCK: 1.9})
    assert tick(node) == Status.FAILURE
    assert "backwards" in node.feedback_message
    assert bb[FRAME_LAST_GOOD_T] == 2.0
    assert ctx.counters.skipped_frames == 1 and bb[FRAME_SKIPPED] == 1
    bb.write(**{FRAME: bundle(t=2.0, tick=12), CLOCK: 2.0})  # the same time again is not backwards
    assert tick(node) == Status.SUCCESS
    bb.write(**{FRAME: bundle(t=2.1, tick=13), CLOCK: 2.1})
    assert tick(node) == Status.SUCCESS
    assert bb[FRAME_LAST_GOOD_T] == 2.1
    assert ctx.counters.skipped_frames == 1


def test_skipped_frames_add_up_over_good_ones(make_ctx) -> None:
    ctx = make_ctx()
    node, bb = _check(ctx)
    for k, frame in enumerate([bundle(t=0.0), bundle(images={}, t=0.1), bundle(t=0.2), None,
                               bundle(image=textured_image()[:100], t=0.4)]):
        bb.write(**{FRAME: frame, CLOCK: 0.1 * k})
        tick(node)
    assert ctx.counters.skipped_frames == 3
    assert bb[FRAME_SKIPPED] == 3
    assert bb[FRAME_LAST_GOOD_T] == 0.2


def test_the_configured_camera_is_the_one_checked(make_ctx) -> None:
    ctx = make_ctx({"camera": "right"})
    node, bb = _check(ctx)
    bb.write(**{FRAME: bundle(t=0.0), CLOCK: 0.0})  # a "left" image only
    assert tick(node) == Status.FAILURE
    assert "'right'" in node.feedback_message
    bb.write(**{FRAME: bundle(images={"right": textured_image()}, t=0.1), CLOCK: 0.1})
    assert tick(node) == Status.SUCCESS
    assert ctx.counters.skipped_frames == 1 and bb[FRAME_LAST_GOOD_T] == 0.1


# -- SkipFrame -------------------------------------------------------------------------------------------------
def _skip(ctx):
    return SkipFrame("SkipFrame", ctx), Board(ctx)


def _moving_target(ctx, t_last: float) -> None:
    """The target filter has seen the target walk along +x at 1 m/s, last at ``t_last``."""
    for k in range(6):
        t = t_last - 0.1 * (5 - k)
        ctx.target_filter.update(t, (2.0 + (t - t_last), 1.0), np.eye(2) * 1e-4)


def test_skip_clears_every_per_frame_key(make_ctx) -> None:
    ctx = make_ctx()
    node, bb = _skip(ctx)
    bb.write(**{key: f"last frame's {key}" for key in PER_FRAME})
    bb[CLOCK] = 1.0
    assert tick(node) == Status.SUCCESS
    assert {key: bb[key] for key in PER_FRAME} == dict.fromkeys(PER_FRAME)
    assert node.feedback_message == "frame skipped"


def test_skip_coasts_the_target_on_the_filters_prediction_then_drops_it(make_ctx) -> None:
    ctx = make_ctx()
    coast = ctx.config.target.coast_s
    node, bb = _skip(ctx)
    _moving_target(ctx, t_last=3.0)
    bb.write(**{TARGET_BOX: (1.0, 2.0, 3.0, 4.0), CLOCK: 3.0 + 0.5 * coast})
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_BOX] is None
    mean, cov = bb[TARGET_ESTIMATE]
    want_mean, want_cov = ctx.target_filter.predict(3.0 + 0.5 * coast)
    np.testing.assert_allclose(mean, want_mean)
    np.testing.assert_allclose(cov, want_cov)
    assert mean[0] == pytest.approx(2.0 + 0.5 * coast, abs=0.05), "predicted forward, not held where last seen"
    assert "coasts" in node.feedback_message

    bb[CLOCK] = 3.0 + coast + 0.05
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_ESTIMATE] is None
    assert ctx.target_filter.estimate() is not None, "the filter itself keeps its track"


def test_skip_coast_horizon_is_target_coast_s(make_ctx) -> None:
    short = make_ctx({"target": {"coast_s": 0.3}})
    node, bb = _skip(short)
    short.target_filter.update(0.0, (2.0, 1.0), np.eye(2) * 1e-4)
    bb[CLOCK] = 0.3  # the horizon itself still coasts
    tick(node)
    assert bb[TARGET_ESTIMATE] is not None
    bb[CLOCK] = 0.5
    tick(node)
    assert bb[TARGET_ESTIMATE] is None

    long_ = make_ctx({"target": {"coast_s": 1.5}})
    node, bb = _skip(long_)
    long_.target_filter.update(0.0, (2.0, 1.0), np.eye(2) * 1e-4)
    bb[CLOCK] = 0.5
    tick(node)
    assert bb[TARGET_ESTIMATE] is not None
    np.testing.assert_allclose(bb[TARGET_ESTIMATE][0], (2.0, 1.0), atol=1e-6)


def test_skip_without_a_track_or_a_clock_leaves_no_estimate(make_ctx) -> None:
    ctx = make_ctx()
    node, bb = _skip(ctx)
    bb[CLOCK] = 1.0
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_ESTIMATE] is None  # the filter never saw the target

    ctx.target_filter.update(1.0, (2.0, 1.0), np.eye(2) * 1e-4)
    bb[CLOCK] = None
    assert tick(node) == Status.SUCCESS
    assert bb[TARGET_ESTIMATE] is None
