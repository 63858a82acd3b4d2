"""Reliability weights under occlusion (experiments.tmf.reliability; TMF eq. 6, Fig. 7)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from experiments.tmf.reliability import ReliabilityWeights


def test_equal_counts_give_equal_weights():
    rw = ReliabilityWeights()
    for _ in range(20):
        assert rw.update(12, 12) == (0.5, 0.5)


def test_no_features_anywhere_gives_equal_weights():
    rw = ReliabilityWeights(window=3)
    assert rw.weights == (0.5, 0.5)
    assert rw.update(0, 0) == (0.5, 0.5)
    rw.update(5, 0)
    for _ in range(3):
        w = rw.update(0, 0)
    assert w == (0.5, 0.5)  # the 5 has left the window


def test_stereo_occlusion_raises_od_weight_over_the_window_and_recovers():
    window = 10
    rw = ReliabilityWeights(window)
    for _ in range(30):
        w_od, w_s = rw.update(20, 20)
    assert w_od == pytest.approx(0.5)
    occluded = [rw.update(20, 4)[0] for _ in range(25)]  # an obstacle hides the target from the stereo pair
    assert all(b >= a for a, b in zip(occluded, occluded[1:], strict=False))
    assert occluded[0] > 0.5
    assert occluded[window - 2] < 20 / 24  # still partly remembering the unoccluded ticks
    assert occluded[window - 1] == pytest.approx(20 / 24)  # one full window of occlusion
    assert all(w == pytest.approx(20 / 24) for w in occluded[window - 1:])
    recovered = [rw.update(20, 20) for _ in range(15)]
    w_ods = [w[0] for w in recovered]
    assert all(b <= a for a, b in zip(w_ods, w_ods[1:], strict=False))
    assert w_ods[window - 2] > 0.5
    assert recovered[window - 1] == pytest.approx((0.5, 0.5))
    assert all(w_od + w_s == pytest.approx(1.0) for w_od, w_s in recovered)


def test_full_stereo_loss_gives_all_weight_to_od():
    rw = ReliabilityWeights(window=4)
    for _ in range(4):
        w = rw.update(7, 0)
    assert w == (1.0, 0.0)
    assert np.allclose(rw.weighted([1.0, 2.0], [5.0, 6.0]), [1.0, 2.0])


@settings(max_examples=100, deadline=None)
@given(window=st.integers(1, 20),
       counts=st.lists(st.tuples(st.integers(0, 50), st.integers(0, 50)), min_size=1, max_size=60))
def test_window_length_matches_brute_force_eq6(window, counts):
    rw = ReliabilityWeights(window)
    for i, (n_od, n_s) in enumerate(counts):
        w_od, w_s = rw.update(n_od, n_s)
        recent = counts[max(0, i + 1 - window): i + 1]
        s_od = sum(c[0] for c in recent)
        total = s_od + sum(c[1] for c in recent)
        expected = 0.5 if total == 0 else s_od / total
        assert w_od == pytest.approx(expected, abs=1e-12)
        assert w_s == pytest.approx(1.0 - expected, abs=1e-12)
        assert len(rw) == min(i + 1, window)


def test_weighted_combines_with_current_weights():
    rw = ReliabilityWeights(window=5)
    assert np.allclose(rw.weighted([0.0, 0.0], [2.0, 4.0]), [1.0, 2.0])  # 0.5/0.5 before any counts
    rw.update(3, 1)  # w_OD = 0.75
    out = rw.weighted(np.array([4.0, 0.0]), (0.0, 8.0))
    assert np.allclose(out, [3.0, 2.0])
    assert np.allclose(rw.weighted(None, [1.0, 1.0]), [1.0, 1.0])
    assert np.allclose(rw.weighted([2.0, 3.0], None), [2.0, 3.0])
    with pytest.raises(ValueError):
        rw.weighted(None, None)
    with pytest.raises(ValueError):
        rw.weighted([1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        rw.weighted([np.nan, 2.0], [1.0, 2.0])


def test_reset_forgets_history():
    rw = ReliabilityWeights(window=5)
    rw.update(9, 1)
    rw.reset()
    assert len(rw) == 0 and rw.weights == (0.5, 0.5)


def test_bad_input_is_refused():
    rw = ReliabilityWeights(window=3)
    with pytest.raises(ValueError, match="n_od"):
        rw.update(-1, 3)
    with pytest.raises(ValueError, match="n_stereo"):
        rw.update(3, -2)
    with pytest.raises(ValueError, match="integer"):
        rw.update(1.5, 2)
    with pytest.raises(ValueError):
        rw.update(True, 2)
    assert len(rw) == 0  # refused updates leave no trace
    assert rw.update(np.int64(2), np.int32(2)) == (0.5, 0.5)
    for bad in (0, -3, 2.5):
        with pytest.raises(ValueError, match="window"):
            ReliabilityWeights(bad)


def test_scaled_weights_multiply_the_counts_by_the_map_shares():
    rw = ReliabilityWeights(window=5)
    rw.update(3, 1)  # w_OD = 0.75, w_S = 0.25
    w_od, w_s = rw.scaled(0.8, 0.2)  # the MAP fusion gave stereo a fifth: 0.75 * 0.8 against 0.25 * 0.2
    assert w_od == pytest.approx(0.6 / 0.65) and w_s == pytest.approx(0.05 / 0.65)
    assert rw.scaled(0.5, 0.5) == pytest.approx(rw.weights)  # equal shares leave eq. 6 as it is
    assert rw.scaled(0.0, 0.0) == rw.weights  # no MAP share at all: the counts alone
    assert rw.scaled(1.0, 0.0) == (1.0, 0.0)
    out = rw.weighted([4.0, 0.0], [0.0, 8.0], weights=rw.scaled(0.8, 0.2))
    assert np.allclose(out, [4.0 * 0.6 / 0.65, 8.0 * 0.05 / 0.65])
    assert np.allclose(rw.weighted([4.0, 0.0], None, weights=(0.1, 0.9)), [4.0, 0.0])  # one estimate: itself
    for bad in (-0.1, np.nan, np.inf, True, "0.5"):
        with pytest.raises(ValueError, match="share_od"):
            rw.scaled(bad, 0.5)
    for bad in ((0.5, 0.6), (1.2, -0.2), (0.5,), "ab"):
        with pytest.raises(ValueError, match="weights|w_s"):
            rw.weighted([1.0, 2.0], [3.0, 4.0], weights=bad)


@settings(max_examples=100, deadline=None)
@given(n_od=st.integers(0, 50), n_s=st.integers(0, 50), a=st.floats(0.0, 1.0), b=st.floats(0.0, 1.0))
def test_scaled_weights_are_a_pair_on_the_simplex_ordered_like_the_shares(n_od, n_s, a, b):
    rw = ReliabilityWeights(window=3)
    rw.update(n_od, n_s)
    w_od, w_s = rw.scaled(a, b)
    assert 0.0 <= w_od <= 1.0 and w_od + w_s == pytest.approx(1.0)
    base_od, _ = rw.weights
    if a * base_od + b * (1.0 - base_od) > 0.0:
        # a larger MAP share for the O-D fusion than for stereo moves weight towards it, and vice versa
        if a > b:
            assert w_od >= base_od - 1e-12
        elif a < b:
            assert w_od <= base_od + 1e-12


def test_weighted_gains_is_the_scalar_rule_for_isotropic_gains_and_keeps_direction_otherwise():
    rw = ReliabilityWeights(window=5)
    rw.update(3, 1)  # w_OD = 0.75, w_S = 0.25
    od, s = np.array([4.0, 0.0]), np.array([0.0, 8.0])
    # gains that are multiples of I: the scalar shares of scaled(), exactly
    iso = rw.weighted_gains(od, s, 0.8 * np.eye(2), 0.2 * np.eye(2))
    assert np.allclose(iso, rw.weighted(od, s, weights=rw.scaled(0.8, 0.2)))
    # stereo's gain all along y (its precise direction), none along x: x is the O-D fusion's alone, y a blend
    out = rw.weighted_gains(od, s, np.diag([1.0, 0.5]), np.diag([0.0, 0.5]))
    assert out[0] == pytest.approx(4.0)
    assert out[1] == pytest.approx((0.75 * 0.5 * 0.0 + 0.25 * 0.5 * 8.0) / (0.75 * 0.5 + 0.25 * 0.5))
    # singular weighted gains fall back to the scalar shares (half the traces)
    rw.reset()
    rw.update(0, 4)  # w_OD = 0
    out = rw.weighted_gains(od, s, np.eye(2), np.diag([1.0, 0.0]))
    assert np.allclose(out, rw.weighted(od, s, weights=rw.scaled(1.0, 0.5)))
    for bad in (np.eye(3), np.full((2, 2), np.nan), "I"):
        with pytest.raises(ValueError, match="gain_od"):
            rw.weighted_gains(od, s, bad, np.eye(2))
    with pytest.raises(ValueError, match="two 2-D positions"):
        rw.weighted_gains([1.0, 2.0, 3.0], [1.0, 2.0, 3.0], np.eye(2), np.eye(2))


@settings(max_examples=100, deadline=None)
@given(n_od=st.integers(1, 50), n_s=st.integers(1, 50), ca=st.floats(-1.0, 1.0), cb=st.floats(-1.0, 1.0),
       la=st.floats(0.1, 10.0), lb=st.floats(0.1, 10.0))
def test_weighted_gains_of_a_map_fusion_lie_between_the_two_estimates(n_od, n_s, ca, cb, la, lb):
    """Property: with MAP gains of two sensors (positive-definite covariances), the weighted position is the MAP
    position when the count weights are equal, and always a fixed point when both sensors agree."""
    from perception.fusion import MapFuser, SensorEstimate

    def cov(c, lam):
        r = np.array([[np.cos(c), -np.sin(c)], [np.sin(c), np.cos(c)]])
        return r @ np.diag([lam, 1.0]) @ r.T

    fuser = MapFuser(mode="map", prior=None, blend=0.0, learn=False)
    od, s = np.array([1.0, -2.0]), np.array([3.0, 0.5])
    f = fuser.fuse([SensorEstimate("od", "thermal", od, cov(ca, la)), SensorEstimate("s", "thermal", s, cov(cb, lb))])
    assert sum(f.gains.values()) == pytest.approx(np.eye(2))
    assert f.weights["s"] == pytest.approx(np.trace(f.gains["s"]) / 2)
    rw = ReliabilityWeights(window=3)
    rw.update(5, 5)
    assert rw.weighted_gains(od, s, f.gains["od"], f.gains["s"]) == pytest.approx(f.xy, abs=1e-9)
    rw.update(n_od, n_s)
    assert rw.weighted_gains(od, od, f.gains["od"], f.gains["s"]) == pytest.approx(od, abs=1e-9)
