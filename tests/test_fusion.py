import numpy as np
import pytest
from filterpy.stats import multivariate_multiply
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.fusion import (
    MapFuser,
    SensorAccuracy,
    SensorEstimate,
    covariance_intersection,
    is_spd,
    map_fuse,
    map_fuse_arrays,
    map_fuse_axis,
    mean_nees,
    nees,
    nees_bounds,
)


def spd(rng: np.random.Generator, lo: float = 0.05, hi: float = 2.0) -> np.ndarray:
    angle = rng.uniform(0, np.pi)
    c, s = np.cos(angle), np.sin(angle)
    r = np.array([[c, -s], [s, c]])
    return r @ np.diag(rng.uniform(lo, hi, 2)) @ r.T


def psd_min_eig(m: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(0.5 * (m + m.T)).min())


def est(source, xy, cov, kind="stereo", t=0.0):
    return SensorEstimate(source=source, kind=kind, xy=np.asarray(xy, float), cov=np.asarray(cov, float), t=t)


seeds = st.integers(min_value=0, max_value=2**32 - 1)


# ---------------------------------------------------------------------------------------------------- eq. 10-12


def test_map_fuse_axis_matches_corrected_equation():
    s, v, th, vh = [1.0, 2.0, 4.0], [0.5, 1.0, 2.0], 3.0, 4.0
    mu, var = map_fuse_axis(s, v, th, vh)
    den = sum(1 / x for x in v) + 1 / vh
    assert mu == pytest.approx((sum(a / b for a, b in zip(s, v, strict=True)) + th / vh) / den)
    assert var == pytest.approx(1 / den)
    # no prior: plain inverse-variance weighting; equal variances give the mean
    assert map_fuse_axis([1.0, 3.0], [2.0, 2.0]) == pytest.approx((2.0, 1.0))
    assert map_fuse_axis(np.array([1.0]), np.array([0.3]), 5.0, float("inf")) == pytest.approx((1.0, 0.3))


def test_map_fuse_axis_rejects_bad_input():
    with pytest.raises(ValueError):
        map_fuse_axis([1.0, 2.0], [1.0])
    with pytest.raises(ValueError):
        map_fuse_axis([1.0], [0.0])
    with pytest.raises(ValueError):
        map_fuse_axis([], [])


@settings(max_examples=60, deadline=None)
@given(seed=seeds, k=st.integers(1, 5), with_prior=st.booleans())
def test_map_fuse_equals_filterpy_product(seed, k, with_prior):
    rng = np.random.default_rng(seed)
    ests = [est(f"r{i}", rng.normal(0, 3, 2), spd(rng)) for i in range(k)]
    prior = (rng.normal(0, 3, 2), spd(rng)) if with_prior else None
    mean, cov = map_fuse(ests, prior)
    m, c = ests[0].xy, ests[0].cov
    for e in ests[1:] + ([SensorEstimate("p", "prior", prior[0], prior[1])] if prior else []):
        m, c = multivariate_multiply(m, c, e.xy, e.cov)
    np.testing.assert_allclose(mean, np.asarray(m).reshape(2), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(cov, c, rtol=1e-7, atol=1e-10)
    assert is_spd(cov)


@settings(max_examples=40, deadline=None)
@given(seed=seeds, k=st.integers(1, 6))
def test_map_fuse_diagonal_equals_per_axis_eq_11_12(seed, k):
    rng = np.random.default_rng(seed)
    xy = rng.normal(0, 2, (k, 2))
    var = rng.uniform(0.01, 3.0, (k, 2))
    pm, pv = rng.normal(0, 2, 2), rng.uniform(0.1, 5.0, 2)
    mean, cov = map_fuse_arrays(xy, np.array([np.diag(v) for v in var]), (pm, np.diag(pv)))
    for ax in range(2):
        mu, s2 = map_fuse_axis(xy[:, ax], var[:, ax], pm[ax], pv[ax])
        assert mean[ax] == pytest.approx(mu, rel=1e-9, abs=1e-12)
        assert cov[ax, ax] == pytest.approx(s2, rel=1e-9)
    assert cov[0, 1] == pytest.approx(0.0, abs=1e-12)


# ---------------------------------------------------------------------------------------------- covariance intersection


@pytest.mark.parametrize("criterion", ["trace", "det"])
def test_ci_returns_dominating_input(criterion):
    pa = np.array([[0.2, 0.05], [0.05, 0.1]])
    pb = pa + np.array([[1.0, 0.2], [0.2, 0.5]])  # pb > pa in the PSD sense
    a, b = est("a", [1.0, 2.0], pa), est("b", [3.0, -1.0], pb)
    for order in ([a, b], [b, a]):
        mean, cov, w = covariance_intersection(order, criterion, return_weights=True)
        np.testing.assert_allclose(mean, a.xy, atol=1e-12)
        np.testing.assert_allclose(cov, pa, atol=1e-12)
        assert sorted(w.tolist()) == [0.0, 1.0]


def test_ci_rejects_unknown_criterion():
    with pytest.raises(ValueError):
        covariance_intersection([est("a", [0, 0], np.eye(2))], "volume")


@settings(max_examples=60, deadline=None)
@given(seed=seeds, k=st.integers(2, 5), criterion=st.sampled_from(["trace", "det"]))
def test_ci_never_claims_less_than_product_and_beats_every_single_input(seed, k, criterion):
    rng = np.random.default_rng(seed)
    ests = [est(f"r{i}", rng.normal(0, 2, 2), spd(rng)) for i in range(k)]
    _, p_ci, w = covariance_intersection(ests, criterion, return_weights=True)
    _, p_map = map_fuse(ests)
    assert psd_min_eig(p_ci - p_map) >= -1e-9  # the independence (inverse-sum) bound is a lower bound
    assert w.min() >= -1e-12 and w.sum() == pytest.approx(1.0)
    score = np.trace if criterion == "trace" else np.linalg.det
    assert score(p_ci) <= min(score(e.cov) for e in ests) * (1 + 1e-7)
    # optimal: no better than the weights found among a few random simplex points
    infos = np.linalg.inv(np.array([e.cov for e in ests]))
    for _ in range(20):
        v = rng.dirichlet(np.ones(k))
        assert score(p_ci) <= score(np.linalg.inv(np.tensordot(v, infos, axes=1))) * (1 + 1e-6)


@settings(max_examples=60, deadline=None)
@given(seed=seeds, rho=st.floats(-1.0, 1.0), criterion=st.sampled_from(["trace", "det"]))
def test_ci_consistent_for_correlated_inputs(seed, rho, criterion):
    """True joint cov [[Pa, Pab], [Pab^T, Pb]] with Pab = La (rho R) Lb^T (any valid correlation): the CI estimate's
    actual error covariance never exceeds the covariance CI claims."""
    rng = np.random.default_rng(seed)
    pa, pb = spd(rng), spd(rng)
    la, lb = np.linalg.cholesky(pa), np.linalg.cholesky(pb)
    ang = rng.uniform(0, 2 * np.pi)
    rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    pab = la @ (rho * rot) @ lb.T
    joint = np.block([[pa, pab], [pab.T, pb]])
    _, p_ci, w = covariance_intersection((np.zeros((2, 2)), np.array([pa, pb])), criterion, return_weights=True)
    gain = p_ci @ np.hstack([w[0] * np.linalg.inv(pa), w[1] * np.linalg.inv(pb)])
    actual = gain @ joint @ gain.T
    assert psd_min_eig(p_ci - actual) >= -1e-9 * max(1.0, np.trace(p_ci))


def test_product_of_gaussians_is_overconfident_for_shared_information():
    p = np.array([[0.5, 0.1], [0.1, 0.3]])
    # the same information twice (fully correlated): the honest fused covariance is p itself
    _, p_map = map_fuse([est("a", [1, 1], p), est("b", [1, 1], p)])
    _, p_ci = covariance_intersection([est("a", [1, 1], p), est("b", [1, 1], p)])
    np.testing.assert_allclose(p_map, p / 2)  # claims twice the information it has
    np.testing.assert_allclose(p_ci, p, atol=1e-9)


# ---------------------------------------------------------------------------------------------------- NEES


def test_nees_and_mean_nees_and_bounds():
    cov = np.diag([4.0, 1.0])
    assert nees([2.0, 1.0], cov) == pytest.approx(2.0)
    rng = np.random.default_rng(1)
    covs = np.array([spd(rng) for _ in range(2000)])
    errs = np.array([rng.multivariate_normal(np.zeros(2), c) for c in covs])
    m = mean_nees(errs, covs)
    lo, hi = nees_bounds(2000)
    assert lo < 2.0 < hi and lo < m < hi
    assert mean_nees(errs, covs / 4) > hi  # an overconfident claim is caught


# ---------------------------------------------------------------------------------------------------- accuracy model


def test_sensor_accuracy_ema_floor_and_initial():
    acc = SensorAccuracy(alpha=0.5, initial=(0.2, 0.4), floor=0.01)
    np.testing.assert_allclose(acc.variance("new"), [0.2, 0.4])
    assert acc.update("a", [1.0, 0.0])
    np.testing.assert_allclose(acc.variance("a"), [0.5 * 0.2 + 0.5, max(0.5 * 0.4, 0.01)])
    for _ in range(50):
        acc.update("a", [0.0, 0.0])
    np.testing.assert_allclose(acc.variance("a"), [0.01, 0.01])
    assert not acc.update("a", [np.nan, 0.0]) and acc.count("a") == 51
    acc.update("b", [0.0, 0.0], correction=[0.3, 0.3])
    np.testing.assert_allclose(acc.variance("b"), [0.25, 0.35])
    assert acc.sources == ["a", "b"]
    v = acc.variance("a")
    v[:] = 99.0  # returned arrays are copies
    assert acc.variance("a")[0] == 0.01
    with pytest.raises(ValueError):
        SensorAccuracy(alpha=0.0)


# ---------------------------------------------------------------------------------------------------- MapFuser


def test_fuser_rejects_bad_estimates_without_raising():
    fuser = MapFuser()
    good = est("a", [1.0, 2.0], np.eye(2) * 0.1)
    bad = [
        est("nan", [np.nan, 0.0], np.eye(2)),
        est("inf_cov", [0.0, 0.0], [[np.inf, 0], [0, 1]]),
        est("not_pd", [0.0, 0.0], [[1.0, 2.0], [2.0, 1.0]]),
        est("asym", [0.0, 0.0], [[1.0, 0.5], [0.0, 1.0]]),
        est("shape", [0.0, 0.0, 0.0], np.eye(3)),
        est("zero", [0.0, 0.0], np.zeros((2, 2))),
        "not an estimate",
    ]
    out = fuser.fuse([good, *bad])
    assert fuser.rejected == len(bad)
    assert out is not None and out.n == 1 and set(out.weights) == {"a"}
    np.testing.assert_allclose(out.xy, good.xy)
    assert fuser.fuse(bad) is None and fuser.rejected == 2 * len(bad)
    assert fuser.fuse([]) is None


@pytest.mark.parametrize("mode", ["map", "ci"])
@pytest.mark.parametrize("prior", ["average", None])
def test_fuser_weights_and_result(mode, prior):
    fuser = MapFuser(mode=mode, prior=prior, accuracy=SensorAccuracy(initial=0.01), blend=0.0, learn=False)
    ests = [est("good", [1.0, 1.0], np.eye(2) * 0.01, t=1.0), est("poor", [2.0, 2.0], np.eye(2) * 1.0, t=2.0)]
    out = fuser.fuse(ests)
    assert sum(out.weights.values()) == pytest.approx(1.0)
    assert out.weights["good"] > out.weights["poor"]
    assert out.t == 2.0 and out.n == 2 and is_spd(out.cov)
    assert np.all(out.xy >= 1.0) and np.all(out.xy < 1.5)


def test_fuser_map_without_prior_equals_map_fuse():
    rng = np.random.default_rng(3)
    ests = [est(f"r{i}", rng.normal(0, 1, 2), spd(rng)) for i in range(4)]
    out = MapFuser(prior=None, blend=0.0, learn=False).fuse(ests)
    mean, cov = map_fuse(ests)
    np.testing.assert_allclose(out.xy, mean)
    np.testing.assert_allclose(out.cov, cov)


@pytest.mark.parametrize("prior", ["average", None])
def test_fuser_covariance_is_honest_nees(prior):
    """Known, correct covariances: mean NEES of the fused result is within the chi-square band around 2, also with
    the sensor-average prior (a naive inverse-sum would double count the sensors and fail this)."""
    rng = np.random.default_rng(7)
    fuser = MapFuser(prior=prior, blend=0.0, learn=False)
    covs_true = [np.diag([0.04, 0.09]), np.diag([0.25, 0.01]), np.array([[0.1, 0.05], [0.05, 0.1]])]
    errs, covs = [], []
    for _ in range(1500):
        truth = rng.uniform(-5, 5, 2)
        ests = [est(f"r{i}", rng.multivariate_normal(truth, c), c) for i, c in enumerate(covs_true)]
        out = fuser.fuse(ests)
        errs.append(out.xy - truth)
        covs.append(out.cov)
    lo, hi = nees_bounds(len(errs))
    m = mean_nees(np.array(errs), np.array(covs))
    print(f"mean NEES (prior={prior}): {m:.3f}  95% band [{lo:.3f}, {hi:.3f}]")
    assert lo < m < hi


def test_accuracy_learned_from_agreement_converges_with_three_sensors():
    """Three sensors that all report the same (wrong) covariance but differ in real noise: the accuracy model,
    fed only residuals against the fused result, learns their variances and the weights follow. The dominant
    sensor's variance is the least identifiable (its error is mostly absorbed into the fused result), so it only
    has to be ranked right and within a factor of 4."""
    rng = np.random.default_rng(11)
    true_sd = {"a": 0.05, "b": 0.2, "c": 0.5}
    acc = SensorAccuracy(alpha=0.02, initial=0.1, floor=1e-5)
    fuser = MapFuser(prior=None, accuracy=acc, blend=1.0)
    errs = {"fused": [], "average": [], **{s: [] for s in true_sd}}
    for i in range(3000):
        truth = rng.uniform(-5, 5, 2)
        ests = [est(s, truth + rng.normal(0, sd, 2), np.eye(2) * 0.1) for s, sd in true_sd.items()]
        out = fuser.fuse(ests)
        if i >= 1500:
            errs["fused"].append(np.sum((out.xy - truth) ** 2))
            errs["average"].append(np.sum((np.mean([e.xy for e in ests], axis=0) - truth) ** 2))
            for e in ests:
                errs[e.source].append(np.sum((e.xy - truth) ** 2))
    learned = {s: acc.variance(s) for s in true_sd}
    print("true var", {s: sd**2 for s, sd in true_sd.items()}, "learned", learned)
    assert np.all(learned["a"] < learned["b"]) and np.all(learned["b"] < learned["c"])
    assert np.all(learned["a"] < 4.0 * true_sd["a"] ** 2)
    for s in ("b", "c"):
        assert np.all(learned[s] > 0.5 * true_sd[s] ** 2) and np.all(learned[s] < 2.0 * true_sd[s] ** 2)
    assert out.weights["a"] > out.weights["b"] > out.weights["c"]
    rmse = {k: float(np.sqrt(np.mean(v))) for k, v in errs.items()}
    print("rmse", rmse)
    assert rmse["fused"] <= rmse["a"] * 1.25 and rmse["fused"] < 0.5 * rmse["average"]


def test_accuracy_with_two_sensors_learns_the_total_and_is_not_collapsing():
    """Two sensors alone only identify the sum of their variances from their disagreement; the bias-corrected update
    keeps that sum right instead of shrinking both to the floor."""
    rng = np.random.default_rng(5)
    acc = SensorAccuracy(alpha=0.02, initial=0.1, floor=1e-6)
    fuser = MapFuser(prior=None, accuracy=acc, blend=1.0)
    for _ in range(3000):
        truth = rng.uniform(-5, 5, 2)
        fuser.fuse(
            [est("a", truth + rng.normal(0, 0.1, 2), np.eye(2)), est("b", truth + rng.normal(0, 0.3, 2), np.eye(2))]
        )
    total = acc.variance("a") + acc.variance("b")
    np.testing.assert_allclose(total, 0.1**2 + 0.3**2, rtol=0.35)


def test_ci_mode_fuser_runs_and_is_not_overconfident_for_duplicated_sensor():
    p = np.eye(2) * 0.04
    fuser = MapFuser(mode="ci", prior="average", blend=0.0, learn=False)
    rng = np.random.default_rng(2)
    errs, covs = [], []
    for _ in range(1000):
        truth = rng.uniform(-5, 5, 2)
        z = rng.multivariate_normal(truth, p)
        out = fuser.fuse([est("a", z, p), est("a_relay", z.copy(), p)])  # the same measurement relayed twice
        errs.append(out.xy - truth)
        covs.append(out.cov)
    assert mean_nees(np.array(errs), np.array(covs)) < nees_bounds(1000)[1]


def test_fusion_of_100_estimates_is_their_product_and_weighs_every_one():
    """100 robots' estimates at once (the property tests above draw up to 6): the vectorised MAP is still the
    product of all 100 Gaussians, and MapFuser gives each source its share. The cost is bench.bench_fusion's."""
    rng = np.random.default_rng(0)
    ests = [est(f"r{i}", rng.normal(0, 1, 2), spd(rng), t=float(i)) for i in range(100)]
    mean, cov = map_fuse(ests)
    m, c = ests[0].xy, ests[0].cov
    for e in ests[1:]:
        m, c = multivariate_multiply(m, c, e.xy, e.cov)
    np.testing.assert_allclose(mean, np.asarray(m).reshape(2), rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(cov, c, rtol=1e-7, atol=1e-12)
    assert np.trace(cov) < min(np.trace(e.cov) for e in ests) / 20  # 100 sensors: far tighter than any one

    fuser = MapFuser()  # the defaults: the sensors' average as prior, learnt accuracy blended in, learning on
    out = fuser.fuse(ests)
    assert out.n == 100 and out.t == 99.0 and set(out.weights) == {e.source for e in ests}
    assert sum(out.weights.values()) == pytest.approx(1.0) and min(out.weights.values()) > 0
    np.testing.assert_allclose(sum(out.gains.values()), np.eye(2), atol=1e-9)  # an unbiased linear estimator
    np.testing.assert_allclose(out.xy, sum(out.gains[e.source] @ e.xy for e in ests), atol=1e-9)
    assert is_spd(out.cov) and np.trace(out.cov) < min(np.trace(e.cov) for e in ests)
    assert all(fuser.accuracy.count(e.source) == 1 for e in ests)  # every source learnt from this fusion
