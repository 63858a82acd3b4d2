"""Reliability weights of the O-D fusion and the stereo estimate under occlusion (TMF eq. 6, Fig. 7).

``w_OD = sum n_OD / sum (n_OD + n_S)`` over the last ``window`` ticks (the occlusion window), where
``n_OD`` and ``n_S`` are the feature points of the target found by the O-D/perspective fusion and by the
stereo pair; the stereo weight is ``1 - w_OD``. When neither sensor found any feature in the window the
two estimates are weighted equally.

The paper goes on (Section IV-B): "the MAP estimation will also be proportionally applied to the visual weighted
target position ... this proportion is attained from the success of each sensor in localizing the target".
:meth:`ReliabilityWeights.scaled` does that: each count weight times the sensor's share in the MAP fusion
(which its localisation record sets), renormalised. The counts say how much of the person each sensor still
sees; they do not say how well it ranges what it sees (stereo at 3 m: one pixel of disparity is 77 mm), which
the MAP share does.
"""

from __future__ import annotations

import numbers
from collections import deque

import numpy as np


def _count(x, name: str) -> int:
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise ValueError(f"{name} must be a non-negative integer feature count, got {x!r}")
    if x < 0:
        raise ValueError(f"{name} must be a non-negative feature count, got {x}")
    return int(x)


class ReliabilityWeights:
    """Sliding-window reliability weights (w_OD, w_S) from per-tick feature counts."""

    def __init__(self, window: int = 15) -> None:
        if isinstance(window, bool) or not isinstance(window, numbers.Integral) or window < 1:
            raise ValueError(f"window must be a positive integer, got {window!r}")
        self.window = int(window)
        self._counts: deque[tuple[int, int]] = deque(maxlen=self.window)
        self._sum_od = 0
        self._sum_s = 0

    @property
    def weights(self) -> tuple[float, float]:
        """Current (w_OD, w_S); (0.5, 0.5) before any features were seen in the window."""
        total = self._sum_od + self._sum_s
        if total == 0:
            return 0.5, 0.5
        w_od = self._sum_od / total
        return w_od, 1.0 - w_od

    def __len__(self) -> int:
        return len(self._counts)

    def reset(self) -> None:
        self._counts.clear()
        self._sum_od = self._sum_s = 0

    def update(self, n_od: int, n_stereo: int) -> tuple[float, float]:
        """Add one tick's feature counts and return the weights over the window (TMF eq. 6)."""
        n_od = _count(n_od, "n_od")
        n_stereo = _count(n_stereo, "n_stereo")
        if len(self._counts) == self.window:
            old_od, old_s = self._counts[0]
            self._sum_od -= old_od
            self._sum_s -= old_s
        self._counts.append((n_od, n_stereo))
        self._sum_od += n_od
        self._sum_s += n_stereo
        return self.weights

    def scaled(self, share_od: float, share_s: float) -> tuple[float, float]:
        """The current (w_OD, w_S) times each sensor's share in the MAP fusion, renormalised to sum to 1.

        ``share_od``/``share_s`` are non-negative (e.g. :attr:`perception.fusion.FusedEstimate.weights`); when
        both products are 0 the count weights alone are returned.
        """
        a = _share(share_od, "share_od")
        b = _share(share_s, "share_s")
        w_od, w_s = self.weights
        p_od, p_s = w_od * a, w_s * b
        if p_od + p_s <= 0.0:
            return w_od, w_s
        return p_od / (p_od + p_s), p_s / (p_od + p_s)

    def weighted(self, est_od_xy, est_s_xy, weights: tuple[float, float] | None = None) -> np.ndarray:
        """``w_OD * est_od + w_S * est_s`` with the current weights, or with ``weights`` (e.g. from :meth:`scaled`).

        An estimate given as None (that sensor produced nothing this tick) leaves the other one as the result.
        """
        if est_od_xy is None and est_s_xy is None:
            raise ValueError("at least one estimate is needed")
        if est_od_xy is None:
            return _estimate(est_s_xy, "est_s_xy")
        if est_s_xy is None:
            return _estimate(est_od_xy, "est_od_xy")
        od = _estimate(est_od_xy, "est_od_xy")
        s = _estimate(est_s_xy, "est_s_xy")
        if od.shape != s.shape:
            raise ValueError(f"estimates differ in shape: {od.shape} vs {s.shape}")
        w_od, w_s = self.weights if weights is None else _pair(weights)
        return w_od * od + w_s * s

    def weighted_gains(self, est_od_xy, est_s_xy, gain_od, gain_s) -> np.ndarray:
        """The matrix form of :meth:`scaled` and :meth:`weighted`: each sensor's MAP gain (its 2x2 share,
        :attr:`perception.fusion.FusedEstimate.gains`) times its count weight, renormalised,
        ``(w_OD G_OD + w_S G_S)^-1 (w_OD G_OD est_od + w_S G_S est_s)``.

        The paper fuses per axis, so its MAP proportion is per axis too; a scalar share (half a gain's trace) would
        give a stereo estimate as much say along its line of sight, where it ranges worst, as across it. Where the
        weighted gains are singular (a sensor's count weight 0 and the other's gain singular) the scalar shares of
        :meth:`scaled` are used.
        """
        od, s = _estimate(est_od_xy, "est_od_xy"), _estimate(est_s_xy, "est_s_xy")
        if od.shape != (2,) or s.shape != (2,):
            raise ValueError(f"weighted_gains needs two 2-D positions, got {od.shape} and {s.shape}")
        g_od, g_s = _gain(gain_od, "gain_od"), _gain(gain_s, "gain_s")
        w_od, w_s = self.weights
        m_od, m_s = w_od * g_od, w_s * g_s
        total = m_od + m_s
        if abs(float(np.linalg.det(total))) <= 1e-12 * max(float(np.abs(total).max()), 1e-300) ** 2:
            share = self.scaled(max(float(np.trace(g_od)) / 2, 0.0), max(float(np.trace(g_s)) / 2, 0.0))
            return self.weighted(od, s, weights=share)
        return np.linalg.solve(total, m_od @ od + m_s @ s)


def _gain(x, name: str) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite 2x2 gain, got {x!r}") from None
    if a.shape != (2, 2) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 2x2 gain, got {x!r}")
    return a


def _share(x, name: str) -> float:
    if isinstance(x, bool) or not isinstance(x, numbers.Real) or not np.isfinite(x) or x < 0:
        raise ValueError(f"{name} must be a finite number >= 0, got {x!r}")
    return float(x)


def _pair(weights) -> tuple[float, float]:
    if isinstance(weights, (str, bytes)) or not hasattr(weights, "__len__") or len(weights) != 2:
        raise ValueError(f"weights must be a pair (w_od, w_s), got {weights!r}")
    w_od, w_s = _share(weights[0], "w_od"), _share(weights[1], "w_s")
    if abs(w_od + w_s - 1.0) > 1e-9:
        raise ValueError(f"weights must sum to 1, got {weights!r}")
    return w_od, w_s


def _estimate(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64).reshape(-1)
    if a.size == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite, non-empty position, got {x!r}")
    return a
