"""Reliability weights of the O-D fusion and the stereo estimate under occlusion (TMF eq. 6, Fig. 7).

``w_OD = sum n_OD / sum (n_OD + n_S)`` over the last ``window`` ticks (the occlusion window), where
``n_OD`` and ``n_S`` are the feature points of the target found by the O-D/perspective fusion and by the
stereo pair; the stereo weight is ``1 - w_OD``. When neither sensor found any feature in the window the
two estimates are weighted equally.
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

    def weighted(self, est_od_xy, est_s_xy) -> np.ndarray:
        """``w_OD * est_od + w_S * est_s`` with the current weights.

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
        w_od, w_s = self.weights
        return w_od * od + w_s * s


def _estimate(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=np.float64).reshape(-1)
    if a.size == 0 or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite, non-empty position, got {x!r}")
    return a
