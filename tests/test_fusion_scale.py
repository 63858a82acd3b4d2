"""CovarianceScale: per-source scales on the claimed covariances, learnt from leave-one-out residuals."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.stats import multivariate_normal

from perception.fusion import CovarianceScale, MapFuser, SensorEstimate, map_fuse


def spd(rng: np.random.Generator, lo: float = 0.05, hi: float = 2.0) -> np.ndarray:
    angle = rng.uniform(0, np.pi)
    c, s = np.cos(angle), np.sin(angle)
    r = np.array([[c, -s], [s, c]])
    return r @ np.diag(rng.uniform(lo, hi, 2)) @ r.T


def axes(cov: np.ndarray, major: float, minor: float) -> np.ndarray:
    """``cov`` with its major axis scaled by ``major`` and its minor axis by ``minor``."""
    lam, vec = np.linalg.eigh(cov)
    return vec @ np.diag([minor * lam[0], major * lam[1]]) @ vec.T


def run(scale: CovarianceScale, claims, truths, steps: int, rng: np.random.Generator) -> None:
    """Feed ``steps`` fusions; ``claims[t % len]`` and ``truths[t % len]`` are the per-source claimed/true covs."""
    names = [f"s{i}" for i in range(len(claims[0]))]
    chol = [np.linalg.cholesky(np.array(tr)) for tr in truths]  # (K, 2, 2) per phase
    noise = rng.standard_normal((steps, len(names), 2))
    targets = rng.uniform(-5, 5, (steps, 1, 2))
    for t in range(steps):
        means = targets[t] + np.einsum("kij,kj->ki", chol[t % len(chol)], noise[t])
        scale.update(names, means, np.array(claims[t % len(claims)]))


def test_validation():
    for kw in ({"rate": 0.0}, {"rate": 1.5}, {"shrink": -0.1}, {"shrink": 1.0}, {"max_log": 0.0}):
        with pytest.raises(ValueError):
            CovarianceScale(**kw)


def test_unknown_source_and_single_estimate_leave_claims_alone():
    cs = CovarianceScale()
    c = np.array([[2.0, 0.3], [0.3, 1.0]])
    assert np.allclose(cs.apply(["a"], c[None]), c)
    assert cs.update(["a"], np.zeros((1, 2)), c[None]) == 0
    assert cs.sources == [] and np.allclose(cs.scales("a"), 1.0)


def test_gradient_matches_numerical_likelihood():
    """The step is rate x 2 d/dlog(s) of the Gaussian log-likelihood of the leave-one-out residual (scipy)."""
    rng = np.random.default_rng(3)
    covs = np.array([spd(rng) for _ in range(3)])
    means = rng.normal(size=(3, 2))
    names = ["a", "b", "c"]
    cs = CovarianceScale(rate=1e-6, shrink=0.0)
    cs._log = {"a": np.array([0.3, -0.2]), "b": np.array([-0.5, 0.4]), "c": np.zeros(2)}
    before = {s: np.log(cs.scales(s)) for s in names}
    cs.update(names, means, covs)
    for k, src in enumerate(names):
        others = [
            SensorEstimate(n, "x", means[j], axes(covs[j], *np.exp(before[n]))) for j, n in enumerate(names) if j != k
        ]
        x_o, p_o = map_fuse(others)
        r = means[k] - x_o

        def loglik(log_s, k=k, p_o=p_o, r=r):
            return multivariate_normal(np.zeros(2), axes(covs[k], *np.exp(log_s)) + p_o).logpdf(r)

        h = 1e-5
        num = np.array([(loglik(before[src] + h * e) - loglik(before[src] - h * e)) / (2 * h) for e in np.eye(2)])
        step = (np.log(cs.scales(src)) - before[src]) / cs.rate
        assert step == pytest.approx(2 * num, rel=1e-4, abs=1e-6)


def test_three_sources_recover_their_own_scales():
    rng = np.random.default_rng(7)
    claims = [[spd(rng, 0.2, 2.0) for _ in range(3)]]
    factors = [(4.0, 1.0), (1.0, 1.0), (0.25, 2.0)]  # true = claim with its (major, minor) axis scaled
    truths = [[axes(c, *f) for c, f in zip(claims[0], factors, strict=True)]]
    cs = CovarianceScale(rate=0.01, shrink=0.0)
    run(cs, claims, truths, 6000, rng)
    for i, f in enumerate(factors):
        assert cs.scales(f"s{i}") == pytest.approx(np.array(f), rel=0.3)
    assert all(cs.count(f"s{i}") == 6000 for i in range(3))


def test_two_sources_told_apart_when_their_claims_change():
    """Two sources, B claims 4x too small a variance. Residual variances cannot split the error between two
    sources, but the claims' ratio changes over time (each source is the better one half of the time)."""
    rng = np.random.default_rng(11)
    small, big = np.diag([0.04, 0.02]), np.diag([1.0, 0.5])
    claims = [[small, big], [big, small]]
    truths = [[small, 4.0 * big], [big, 4.0 * small]]
    cs = CovarianceScale(rate=0.01, shrink=0.0)
    run(cs, claims, truths, 8000, rng)
    assert cs.scales("s0") == pytest.approx(np.ones(2), rel=0.35)
    assert cs.scales("s1") == pytest.approx(np.full(2, 4.0), rel=0.35)


def test_shrink_pulls_back_and_clip_bounds():
    cs = CovarianceScale(rate=1.0, shrink=0.5, max_log=1.0)
    c = np.array([np.eye(2) * 1e-4, np.eye(2) * 1e-4])
    cs.update(["a", "b"], np.array([[0.0, 0.0], [10.0, 0.0]]), c)  # a huge disagreement
    assert np.all(np.log(cs.scales("a")) <= 1.0 + 1e-12)
    for _ in range(60):
        cs.update(["a", "b"], np.zeros((2, 2)), c)  # perfect agreement: the step is negative, shrink pulls up
    assert np.all(np.abs(np.log(cs.scales("a"))) <= 1.0 + 1e-12)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), offset=st.tuples(st.floats(-50, 50), st.floats(-50, 50)))
def test_update_invariant_to_translation_and_order(seed, offset):
    rng = np.random.default_rng(seed)
    covs = np.array([spd(rng) for _ in range(3)])
    means = rng.normal(size=(3, 2))
    a, b, c = CovarianceScale(), CovarianceScale(), CovarianceScale()
    a.update(["x", "y", "z"], means, covs)
    b.update(["x", "y", "z"], means + np.asarray(offset), covs)
    c.update(["z", "x", "y"], means[[2, 0, 1]], covs[[2, 0, 1]])
    for s in ("x", "y", "z"):
        assert b.scales(s) == pytest.approx(a.scales(s), rel=1e-6)
        assert c.scales(s) == pytest.approx(a.scales(s), rel=1e-9)
    scaled = a.apply(["x", "y", "z"], covs)
    assert np.all(np.linalg.eigvalsh(scaled) > 0)


def test_map_fuser_uses_the_scaled_covariances():
    rng = np.random.default_rng(5)
    covs = [spd(rng) for _ in range(2)]
    ests = [SensorEstimate(s, "x", rng.normal(size=2), c) for s, c in zip("ab", covs, strict=True)]
    cs = CovarianceScale()
    cs._log = {"a": np.array([1.0, -0.5]), "b": np.zeros(2)}
    fuser = MapFuser(prior=None, blend=0.0, learn=False, scale=cs)
    out = fuser.fuse(ests)
    scaled = [SensorEstimate(e.source, "x", e.xy, cs.apply([e.source], e.cov[None])[0]) for e in ests]
    ref_xy, ref_cov = map_fuse(scaled)
    assert np.allclose(out.xy, ref_xy) and np.allclose(out.cov, ref_cov)
    assert np.allclose(np.log(cs.scales("a")), [1.0, -0.5])  # learn=False: unchanged
    MapFuser(prior="average", blend=0.0, scale=cs).fuse(ests)
    assert cs.count("a") == 1 and cs.count("b") == 1
