"""Multi-robot target-position fusion (TMF paper, eq. 7-12, corrected per seeds/README errata).

Pure computation, 2-D (x, y on the ground plane). Three pieces:

* ``map_fuse_axis`` -- the corrected per-axis MAP formula (eq. 10-12) exactly as written:
  ``mu = (sum S_k/s_k^2 + theta_H/s_H^2) / (sum 1/s_k^2 + 1/s_H^2)``, ``var = 1 / (sum 1/s_k^2 + 1/s_H^2)``.
* ``map_fuse`` -- the full 2-D information-form product of Gaussians (assumes independent errors).
* ``covariance_intersection`` -- consistent for unknown cross-correlation (never overconfident).

``MapFuser`` glues them to a ``SensorAccuracy`` model that learns each source's variance online from its
agreement with the fused result (never from ground truth), and optionally to a ``CovarianceScale`` that learns
per-source scales on each estimate's own covariance from leave-one-out residuals (which, unlike the first, can
tell two sources apart). ``nees``/``mean_nees`` check that a claimed covariance is honest (mean NEES equals the
dimension, 2, when it is).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize, stats

__all__ = [
    "CovarianceScale",
    "FusedEstimate",
    "MapFuser",
    "SensorAccuracy",
    "SensorEstimate",
    "covariance_intersection",
    "is_spd",
    "map_fuse",
    "map_fuse_arrays",
    "map_fuse_axis",
    "mean_nees",
    "nees",
    "nees_bounds",
]

PRIOR_SOURCE = "__prior__"


@dataclass(frozen=True, eq=False)
class SensorEstimate:
    """One sensor's (or robot's) estimate of a target position.

    ``eq=False``: the fields are arrays, so equality/hash are by identity. The constructor coerces to float
    arrays but does not validate; ``MapFuser`` rejects bad ones (non-finite, non-SPD) without raising.
    """

    source: str
    kind: str
    xy: np.ndarray
    cov: np.ndarray
    t: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "xy", np.asarray(self.xy, dtype=float).reshape(-1))
        object.__setattr__(self, "cov", np.asarray(self.cov, dtype=float))


@dataclass(frozen=True, eq=False)
class FusedEstimate:
    xy: np.ndarray  # (2,)
    cov: np.ndarray  # (2, 2)
    weights: dict[str, float] = field(default_factory=dict)  # per source, sums to 1 over the sensors (+ prior)
    n: int = 0  # number of sensor estimates actually fused
    t: float = 0.0  # latest time stamp among the fused estimates
    # per source its (2, 2) gain: xy = sum of gain @ estimate (the prior folded in), the gains sum to I; ``weights``
    # is half each gain's trace, which drops the direction (a stereo estimate counts along its line of sight less
    # than across it)
    gains: dict[str, np.ndarray] = field(default_factory=dict)


# --------------------------------------------------------------------------------------------------------------------
# helpers


def is_spd(cov: np.ndarray, rtol: float = 1e-9) -> bool:
    """True for a finite, symmetric, positive-definite square matrix."""
    c = np.asarray(cov, dtype=float)
    if c.ndim != 2 or c.shape[0] != c.shape[1] or not np.all(np.isfinite(c)):
        return False
    scale = max(float(np.max(np.abs(c))), 1e-300)
    if not np.allclose(c, c.T, rtol=0.0, atol=rtol * scale + 1e-12):
        return False
    try:
        np.linalg.cholesky(c)
    except np.linalg.LinAlgError:
        return False
    return True


def _stack(estimates: Sequence[SensorEstimate]) -> tuple[np.ndarray, np.ndarray]:
    means = np.array([e.xy for e in estimates], dtype=float).reshape(len(estimates), 2)
    covs = np.array([e.cov for e in estimates], dtype=float).reshape(len(estimates), 2, 2)
    return means, covs


def _sym(m: np.ndarray) -> np.ndarray:
    return 0.5 * (m + np.swapaxes(m, -1, -2))


# --------------------------------------------------------------------------------------------------------------------
# MAP (product of Gaussians)


def map_fuse_axis(
    values: Iterable[float],
    variances: Iterable[float],
    prior_mean: float | None = None,
    prior_var: float | None = None,
) -> tuple[float, float]:
    """Corrected TMF eq. (10)-(12) on one axis.

    ``mu = (sum S_k / s_k^2 + theta_H / s_H^2) / (sum 1/s_k^2 + 1/s_H^2)``, ``s_MAP^2 = 1 / (sum 1/s_k^2 + 1/s_H^2)``.
    The prior is omitted when ``prior_mean`` or ``prior_var`` is None (or ``prior_var`` is infinite).
    """
    s = np.asarray(list(values) if not isinstance(values, np.ndarray) else values, dtype=float).reshape(-1)
    v = np.asarray(list(variances) if not isinstance(variances, np.ndarray) else variances, dtype=float).reshape(-1)
    if s.shape != v.shape:
        raise ValueError(f"values and variances differ in length: {s.shape} vs {v.shape}")
    if np.any(~(v > 0)):
        raise ValueError("variances must be positive")
    info = 1.0 / v
    num = float(np.sum(info * s))
    den = float(np.sum(info))
    if prior_mean is not None and prior_var is not None and np.isfinite(prior_var):
        if not prior_var > 0:
            raise ValueError("prior_var must be positive")
        num += prior_mean / prior_var
        den += 1.0 / prior_var
    if den <= 0:
        raise ValueError("nothing to fuse (no estimates and no prior)")
    return num / den, 1.0 / den


def map_fuse_arrays(
    means: np.ndarray,
    covs: np.ndarray,
    prior: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Information-form product of Gaussians on stacked arrays ``means (K, 2)``, ``covs (K, 2, 2)``."""
    means = np.asarray(means, dtype=float).reshape(-1, 2)
    covs = np.asarray(covs, dtype=float).reshape(-1, 2, 2)
    infos = np.linalg.inv(covs)  # (K, 2, 2), vectorised
    lam = infos.sum(axis=0)
    eta = np.einsum("kij,kj->i", infos, means)
    if prior is not None:
        pm, pc = np.asarray(prior[0], dtype=float).reshape(2), np.asarray(prior[1], dtype=float).reshape(2, 2)
        pinfo = np.linalg.inv(pc)
        lam = lam + pinfo
        eta = eta + pinfo @ pm
    if means.shape[0] == 0 and prior is None:
        raise ValueError("nothing to fuse (no estimates and no prior)")
    cov = _sym(np.linalg.inv(lam))
    return cov @ eta, cov


def map_fuse(
    estimates: Sequence[SensorEstimate],
    prior: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Full 2-D MAP fusion (product of Gaussians) of the estimates, with an optional Gaussian prior (mean, cov).

    Equals eq. (11)-(12) applied per axis when every covariance is diagonal. Assumes independent errors: with
    correlated inputs (shared information) it is overconfident -- use ``covariance_intersection`` then.
    """
    means, covs = _stack(list(estimates))
    return map_fuse_arrays(means, covs, prior)


# --------------------------------------------------------------------------------------------------------------------
# covariance intersection


def _ci_objective(infos: np.ndarray, criterion: str):
    if criterion == "trace":

        def f(w: np.ndarray) -> float:
            lam = np.tensordot(w, infos, axes=1)
            # trace(inv(lam)) for 2x2: trace(lam) / det(lam)
            det = lam[0, 0] * lam[1, 1] - lam[0, 1] * lam[1, 0]
            return float((lam[0, 0] + lam[1, 1]) / det) if det > 0 else np.inf

    elif criterion == "det":

        def f(w: np.ndarray) -> float:
            lam = np.tensordot(w, infos, axes=1)
            det = lam[0, 0] * lam[1, 1] - lam[0, 1] * lam[1, 0]
            return float(-np.log(det)) if det > 0 else np.inf  # log det(P) = -log det(P^-1), convex in w

    else:
        raise ValueError(f"criterion must be 'trace' or 'det', not {criterion!r}")
    return f


def _ci_weights(infos: np.ndarray, criterion: str) -> np.ndarray:
    k = infos.shape[0]
    f = _ci_objective(infos, criterion)
    eye = np.eye(k)
    # The objective is convex on the simplex; the vertices (one input alone) are checked explicitly so that a
    # dominating input is returned exactly rather than to solver tolerance.
    best_w = eye[int(np.argmin([f(eye[i]) for i in range(k)]))]
    if k == 1:
        return best_w
    if k == 2:
        res = optimize.minimize_scalar(
            lambda a: f(np.array([a, 1.0 - a])), bounds=(0.0, 1.0), method="bounded", options={"xatol": 1e-9}
        )
        cand = np.array([res.x, 1.0 - res.x])
    else:
        res = optimize.minimize(
            f,
            np.full(k, 1.0 / k),
            method="SLSQP",
            bounds=[(0.0, 1.0)] * k,
            constraints=({"type": "eq", "fun": lambda w: np.sum(w) - 1.0, "jac": lambda w: np.ones_like(w)},),
            options={"ftol": 1e-12, "maxiter": 200},
        )
        cand = np.clip(res.x, 0.0, 1.0)
        cand = cand / cand.sum() if cand.sum() > 0 else best_w
    return cand if f(cand) < f(best_w) else best_w


def covariance_intersection(
    estimates: Sequence[SensorEstimate] | tuple[np.ndarray, np.ndarray],
    criterion: str = "trace",
    return_weights: bool = False,
):
    """Covariance intersection: ``P^-1 = sum w_k P_k^-1``, ``x = P sum w_k P_k^-1 x_k``, ``w`` on the simplex
    minimising ``trace(P)`` or ``det(P)``. Consistent for any (unknown) cross-correlation between the inputs.

    ``estimates`` is a sequence of ``SensorEstimate`` or a ``(means (K, 2), covs (K, 2, 2))`` pair. Returns
    ``(mean, cov)`` or ``(mean, cov, weights)`` with ``return_weights``.
    """
    if isinstance(estimates, tuple) and len(estimates) == 2 and isinstance(estimates[0], np.ndarray):
        means = np.asarray(estimates[0], dtype=float).reshape(-1, 2)
        covs = np.asarray(estimates[1], dtype=float).reshape(-1, 2, 2)
    else:
        means, covs = _stack(list(estimates))
    if means.shape[0] == 0:
        raise ValueError("nothing to fuse")
    _ci_objective(covs[:1], criterion)  # validate the criterion early
    infos = np.linalg.inv(covs)
    w = _ci_weights(infos, criterion)
    lam = np.tensordot(w, infos, axes=1)
    cov = _sym(np.linalg.inv(lam))
    mean = cov @ np.einsum("k,kij,kj->i", w, infos, means)
    return (mean, cov, w) if return_weights else (mean, cov)


# --------------------------------------------------------------------------------------------------------------------
# NEES


def nees(error_xy: np.ndarray, cov: np.ndarray) -> float:
    """Normalised estimation error squared ``e^T P^-1 e`` (chi-square with dim degrees of freedom if honest)."""
    e = np.asarray(error_xy, dtype=float).reshape(-1)
    return float(e @ np.linalg.solve(np.asarray(cov, dtype=float), e))


def mean_nees(errors: np.ndarray, covs: np.ndarray) -> float:
    """Mean NEES over a run: ``errors (N, d)``, ``covs (N, d, d)``. Equals d on average for an honest filter."""
    e = np.asarray(errors, dtype=float)
    c = np.asarray(covs, dtype=float)
    e = e.reshape(e.shape[0], -1)
    sol = np.linalg.solve(c, e[..., None])[..., 0]
    return float(np.mean(np.einsum("ni,ni->n", e, sol)))


def nees_bounds(n: int, dim: int = 2, p: float = 0.95) -> tuple[float, float]:
    """Two-sided ``p`` acceptance interval for the mean NEES of ``n`` independent samples (N*mean ~ chi2(N*dim))."""
    dof = n * dim
    lo, hi = stats.chi2.ppf([(1 - p) / 2, (1 + p) / 2], dof)
    return float(lo / n), float(hi / n)


# --------------------------------------------------------------------------------------------------------------------
# online sensor accuracy


class SensorAccuracy:
    """Per-source, per-axis variance learned online from residuals against the fused result.

    ``var <- (1 - alpha) var + alpha (r^2 + correction)``, floored at ``floor``; unknown sources start at
    ``initial``. ``correction`` (per axis, optional) removes the bias of a residual taken against a fused result
    that already contains the source itself (``MapFuser`` passes it); without it the learned variances shrink.
    Never uses ground truth.
    """

    def __init__(self, alpha: float = 0.05, initial: float | Sequence[float] = 0.25, floor: float = 1e-4):
        if not 0.0 < alpha <= 1.0:
            raise ValueError("alpha must be in (0, 1]")
        if not floor > 0:
            raise ValueError("floor must be positive")
        self.alpha = float(alpha)
        self.floor = float(floor)
        self.initial = np.maximum(np.broadcast_to(np.asarray(initial, dtype=float), (2,)).copy(), self.floor)
        self._var: dict[str, np.ndarray] = {}
        self._count: dict[str, int] = {}

    def variance(self, source: str) -> np.ndarray:
        """Current (2,) per-axis variance of ``source`` (the initial value if never updated)."""
        v = self._var.get(source)
        return (self.initial if v is None else v).copy()

    def count(self, source: str) -> int:
        return self._count.get(source, 0)

    @property
    def sources(self) -> list[str]:
        return sorted(self._var)

    def update(self, source: str, residual_xy: np.ndarray, correction: np.ndarray | None = None) -> bool:
        """Fold one residual in; returns False (and changes nothing) for a non-finite residual."""
        r = np.asarray(residual_xy, dtype=float).reshape(2)
        sample = r * r
        if correction is not None:
            sample = sample + np.asarray(correction, dtype=float).reshape(2)
        if not np.all(np.isfinite(sample)):
            return False
        old = self._var.get(source, self.initial)
        self._var[source] = np.maximum((1.0 - self.alpha) * old + self.alpha * sample, self.floor)
        self._count[source] = self._count.get(source, 0) + 1
        return True

    def variances(self, sources: Sequence[str]) -> np.ndarray:
        """``(K, 2)`` variances for a list of sources (vectorised ``variance``)."""
        get, init = self._var.get, self.initial
        return np.array([get(s, init) for s in sources], dtype=float).reshape(len(sources), 2)

    def update_many(self, sources: Sequence[str], residuals: np.ndarray, corrections: np.ndarray | None = None) -> int:
        """``update`` for many sources at once (a source listed twice is folded in twice, in order).
        Returns the number of residuals used."""
        r = np.asarray(residuals, dtype=float).reshape(len(sources), 2)
        sample = r * r
        if corrections is not None:
            sample = sample + np.asarray(corrections, dtype=float).reshape(len(sources), 2)
        ok = np.isfinite(sample).all(axis=1)
        if len(set(sources)) != len(sources):
            return sum(
                self.update(s, r[i], None if corrections is None else sample[i] - r[i] * r[i])
                for i, s in enumerate(sources)
            )
        old = self.variances(sources)
        new = np.maximum((1.0 - self.alpha) * old + self.alpha * sample, self.floor)
        for i in np.flatnonzero(ok).tolist():
            s = sources[i]
            self._var[s] = new[i]
            self._count[s] = self._count.get(s, 0) + 1
        return int(ok.sum())

    def snapshot(self) -> dict[str, np.ndarray]:
        return {s: v.copy() for s, v in self._var.items()}


class CovarianceScale:
    """Per-source scale factors on each estimate's own covariance, learnt online by maximum likelihood from
    leave-one-out residuals (never from ground truth).

    Why: residuals against the fused result (``SensorAccuracy``) show only the sum of two sources' variances, so with
    two sources the learnt variances drift to an equal split and the better sensor cannot be told apart. This model
    keeps each sensor's own covariance (its shape, and the ratio between sensors that the sensor models give) and
    learns how far off each claim is. Source k's covariance is ``C_k' = sum_a s_ka lam_a e_a e_a^T`` over the principal
    axes a (major, minor) of its claimed ``C_k``. After a fusion of K >= 2 sources, the residual
    ``r_k = x_k - x_(-k)`` against the product of the others has covariance ``S_k = C_k' + P_(-k)``; one gradient step
    on its Gaussian log-likelihood in ``log s_ka`` is ``g_ka = u^T B_a u - tr(S_k^-1 B_a)`` with ``u = S_k^-1 r_k``
    and ``B_a = s_ka lam_a e_a e_a^T`` (zero on average when the claim is honest); then
    ``log s <- log s + rate g - shrink log s``, clipped to ``+-max_log``.

    The scales are identifiable with K >= 3 independent sources, and with K = 2 where the ratio of the two claims
    changes over time; ``shrink`` pulls them back towards the claims (scale 1) where the data say nothing.
    """

    def __init__(self, rate: float = 0.05, shrink: float = 0.01, max_log: float = 3.0):
        if not 0.0 < rate <= 1.0:
            raise ValueError("rate must be in (0, 1]")
        if not 0.0 <= shrink < 1.0:
            raise ValueError("shrink must be in [0, 1)")
        if not max_log > 0:
            raise ValueError("max_log must be positive")
        self.rate, self.shrink, self.max_log = float(rate), float(shrink), float(max_log)
        self._log: dict[str, np.ndarray] = {}  # source -> (2,) log scale of the (major, minor) axis
        self._count: dict[str, int] = {}

    def scales(self, source: str) -> np.ndarray:
        """``(2,)`` current scale of ``source``'s (major, minor) claimed axis; ones for an unknown source."""
        return np.exp(self._log.get(source, np.zeros(2)))

    def count(self, source: str) -> int:
        return self._count.get(source, 0)

    @property
    def sources(self) -> list[str]:
        return sorted(self._log)

    def _parts(self, sources: Sequence[str], covs: np.ndarray) -> np.ndarray:
        """``(K, 2, 2, 2)``: per source, the scaled major (index 0) and minor (index 1) parts of its covariance."""
        c = _sym(np.asarray(covs, dtype=float).reshape(len(sources), 2, 2))
        lam, vec = np.linalg.eigh(c)  # ascending eigenvalues
        lam, vec = lam[:, ::-1], vec[:, :, ::-1]  # major first
        s = np.array([self.scales(src) for src in sources], dtype=float).reshape(len(sources), 2)
        return np.einsum("ka,kia,kja->kaij", s * lam, vec, vec)

    def apply(self, sources: Sequence[str], covs: np.ndarray) -> np.ndarray:
        """``(K, 2, 2)`` the claimed covariances ``covs`` with each source's learnt scales applied."""
        return self._parts(sources, covs).sum(axis=1)

    def update(self, sources: Sequence[str], means: np.ndarray, covs: np.ndarray) -> int:
        """One step from one fusion of ``means (K, 2)`` with their claimed (unscaled) ``covs (K, 2, 2)``.

        Returns the number of sources updated (0 for fewer than two estimates; non-finite steps are skipped).
        """
        k = len(sources)
        if k < 2:
            return 0
        x = np.asarray(means, dtype=float).reshape(k, 2)
        parts = self._parts(sources, covs)
        c = parts.sum(axis=1)
        infos = np.linalg.inv(c)
        lam_others = infos.sum(axis=0)[None] - infos  # information of the fusion of the others
        eta_others = np.einsum("kij,kj->i", infos, x)[None] - np.einsum("kij,kj->ki", infos, x)
        p_others = np.linalg.inv(lam_others)
        r = x - np.einsum("kij,kj->ki", p_others, eta_others)
        s_inv = np.linalg.inv(c + p_others)
        u = np.einsum("kij,kj->ki", s_inv, r)
        g = np.einsum("ki,kaij,kj->ka", u, parts, u) - np.einsum("kij,kaji->ka", s_inv, parts)
        steps: dict[str, np.ndarray] = {}
        for src, gk in zip(sources, g, strict=True):
            if np.all(np.isfinite(gk)):
                steps[src] = steps.get(src, 0.0) + gk
        for src, gk in steps.items():
            old = self._log.get(src, np.zeros(2))
            self._log[src] = np.clip(old + self.rate * gk - self.shrink * old, -self.max_log, self.max_log)
            self._count[src] = self._count.get(src, 0) + 1
        return len(steps)

    def snapshot(self) -> dict[str, np.ndarray]:
        """Source -> ``(2,)`` current (major, minor) scales."""
        return {s: np.exp(v) for s, v in self._log.items()}


# --------------------------------------------------------------------------------------------------------------------
# the fuser


class MapFuser:
    """Fuses one target's estimates from several robots/sensors.

    * ``mode="map"``: product of Gaussians (eq. 10-12 in 2-D); ``mode="ci"``: covariance intersection.
    * ``prior="average"``: the paper's prior, centred on the unweighted average of the sensors. Its variance per
      axis is ``prior_scale`` x the mean sensor variance plus the sensors' spread (so it never counts for more
      than about one typical sensor). Because the prior is built from the same sensors, the reported MAP
      covariance is the exact covariance of the linear estimator (a sandwich form), not the naive inverse
      information sum, which would double-count them.
    * Variances: ``blend`` x learned accuracy (diagonal) + ``(1 - blend)`` x the estimate's own covariance.
    * After fusing, each source's residual against the fused result updates ``accuracy`` (bias-corrected).
    * ``scale`` (optional ``CovarianceScale``): each estimate's own covariance is first multiplied by its source's
      learnt scales, which the leave-one-out residuals update after each fusion. With two sources, use it with
      ``blend=0``: ``accuracy`` cannot tell two sources apart, the scaled own covariances can.

    Bad estimates (wrong shape, non-finite, non-SPD covariance) are dropped and counted in ``rejected``.
    ``fuse`` returns None when nothing valid is left.
    """

    def __init__(
        self,
        mode: str = "map",
        prior: str | None = "average",
        accuracy: SensorAccuracy | None = None,
        blend: float = 0.5,
        prior_scale: float = 1.0,
        learn: bool = True,
        scale: CovarianceScale | None = None,
    ):
        if mode not in ("map", "ci"):
            raise ValueError(f"mode must be 'map' or 'ci', not {mode!r}")
        if prior not in ("average", None):
            raise ValueError(f"prior must be 'average' or None, not {prior!r}")
        if not 0.0 <= blend <= 1.0:
            raise ValueError("blend must be in [0, 1]")
        self.mode = mode
        self.prior = prior
        self.accuracy = accuracy if accuracy is not None else SensorAccuracy()
        self.blend = float(blend)
        self.prior_scale = float(prior_scale)
        self.learn = learn
        self.scale = scale
        self.rejected = 0
        self.fused = 0

    # -- validation -------------------------------------------------------------------------------------------------
    def _screen(self, estimates: Iterable[object]) -> tuple[list[SensorEstimate], np.ndarray, np.ndarray]:
        """Shape check per item, then vectorised finiteness / symmetry / positive-definiteness checks."""
        cand: list[SensorEstimate] = []
        xys: list[np.ndarray] = []
        covs: list[np.ndarray] = []
        for e in estimates:
            xy, cov = getattr(e, "xy", None), getattr(e, "cov", None)
            if (
                isinstance(xy, np.ndarray)
                and isinstance(cov, np.ndarray)
                and xy.shape == (2,)
                and cov.shape == (2, 2)
                and isinstance(getattr(e, "source", None), str)
            ):
                cand.append(e)  # type: ignore[arg-type]
                xys.append(xy)
                covs.append(cov)
            else:
                self.rejected += 1
        if not cand:
            return [], np.zeros((0, 2)), np.zeros((0, 2, 2))
        m = np.array(xys, dtype=float)
        c = np.array(covs, dtype=float)
        with np.errstate(invalid="ignore", over="ignore"):
            a, b1, b2, d = c[:, 0, 0], c[:, 0, 1], c[:, 1, 0], c[:, 1, 1]
            scale = np.maximum(np.abs(c).reshape(-1, 4).max(axis=1), 1e-300)
            ok = (
                np.isfinite(m).all(axis=1)
                & np.isfinite(c).reshape(-1, 4).all(axis=1)
                & (np.abs(b1 - b2) <= 1e-9 * scale + 1e-12)
                & (a > 0)
                & (a * d - b1 * b2 > 1e-12 * scale * scale)
            )
        if not ok.all():
            self.rejected += int((~ok).sum())
            cand = [e for e, keep in zip(cand, ok, strict=True) if keep]
            m, c = m[ok], c[ok]
        return cand, m, c

    # -- main entry ---------------------------------------------------------------------------------------------------
    def fuse(self, estimates: Iterable[SensorEstimate]) -> FusedEstimate | None:
        good, means, own = self._screen(estimates)
        if not good:
            return None
        k = len(good)
        sources = [e.source for e in good]
        learned = self.accuracy.variances(sources)  # (K, 2)
        claimed = own
        if self.scale is not None:
            own = self.scale.apply(sources, own)
        covs = (1.0 - self.blend) * own
        covs[:, 0, 0] += self.blend * learned[:, 0]
        covs[:, 1, 1] += self.blend * learned[:, 1]
        infos = np.linalg.inv(covs)

        pinfo = None
        if self.prior == "average" and k > 1:
            # prior mean = means.mean(axis=0); it enters below through its gain spread over the K sensors
            pvar = self.prior_scale * np.einsum("kii->ki", covs).mean(axis=0) + means.var(axis=0)
            pinfo = np.diag(1.0 / np.maximum(pvar, 1e-12))

        if self.mode == "map":
            lam = infos.sum(axis=0) + (pinfo if pinfo is not None else 0.0)
            p_info = np.linalg.inv(lam)
            # x = sum_k A_k x_k, A_k = P (I_k + I_H / K): the prior is a linear function of the sensors too
            gains = infos + (pinfo / k if pinfo is not None else 0.0)
            gains = np.einsum("ij,kjl->kil", p_info, gains)  # (K, 2, 2), sum_k A_k = I
            xy = np.einsum("kij,kj->i", gains, means)
            cov = _sym(np.einsum("kij,kjl,kml->im", gains, covs, gains))  # exact cov for independent sensors
        else:
            ci_covs = covs if pinfo is None else np.concatenate([covs, np.linalg.inv(pinfo)[None]])
            ci_infos = np.linalg.inv(ci_covs)
            w = _ci_weights(ci_infos, "trace")
            lam = np.tensordot(w, ci_infos, axes=1)
            cov = _sym(np.linalg.inv(lam))
            wi = w[:, None, None] * ci_infos
            gains = np.einsum("ij,kjl->kil", cov, wi)
            if pinfo is not None:  # fold the prior's gain back onto the sensors it averages
                gains = gains[:k] + gains[k][None] / k
            xy = np.einsum("kij,kj->i", gains, means)

        weights: dict[str, float] = {}
        by_source: dict[str, np.ndarray] = {}
        tr = np.einsum("kii->k", gains) / 2.0
        for src, wk, gk in zip(sources, tr.tolist(), gains, strict=True):
            weights[src] = weights.get(src, 0.0) + wk
            by_source[src] = by_source.get(src, np.zeros((2, 2))) + gk

        if self.learn and k > 1:
            self._learn(sources, means, covs, gains, xy, cov)
            if self.scale is not None:
                self.scale.update(sources, means, claimed)
        self.fused += 1
        return FusedEstimate(xy=xy, cov=cov, weights=weights, n=k, t=max(float(e.t) for e in good), gains=by_source)

    def _learn(self, sources, means, covs, gains, xy, cov) -> None:
        # residual r_k = x_k - x_f = (I - A_k) x_k - sum_{j != k} A_j x_j. Under the model its per-axis variance is
        # diag(C_k) - c_k with c_k = diag(A_k C_k + C_k A_k^T - P); adding c_k back makes the truth a fixed point.
        ac = np.einsum("kij,kjl->kil", gains, covs)
        corr = np.einsum("kii->ki", ac + np.swapaxes(ac, 1, 2)) - np.diag(cov)[None, :]
        if self.mode == "ci":
            corr = np.broadcast_to(np.diag(cov), corr.shape)
        self.accuracy.update_many(sources, means - xy[None, :], corrections=corr)
