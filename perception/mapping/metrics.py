"""How good a map is, against a ground-truth map on the same grid.

The ground truth has three kinds of cells: *surface* (occupied: the cells a noise-free laser would hit,
the walls' and obstacles' outlines), *free* (inside the room, in no obstacle) and *don't care* (inside
solid obstacles, where no laser reaches; outside the room; near people and robots, which move).

- ``cell_accuracy``: of the evaluated cells the map has classified (free or occupied), the share
  classified as the truth says;
- ``coverage``: the share of evaluated cells the map has classified at all;
- ``occupied_iou``: intersection over union of the map's occupied cells and the surface cells, cell for cell;
- ``occupied_precision_1cell`` / ``occupied_recall_1cell``: the same occupied cells matched within one
  cell (8-neighbourhood), which forgives the half-cell ambiguity of a surface on a cell border.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import cv2
import numpy as np

from perception.mapping.grid import FREE, OCCUPIED


@dataclass(frozen=True)
class MapAccuracy:
    cell_accuracy: float
    coverage: float
    occupied_iou: float
    occupied_precision_1cell: float
    occupied_recall_1cell: float
    free_accuracy: float  # of the truly free cells the map classified, the share it calls free
    occupied_accuracy: float  # of the surface cells the map classified, the share it calls occupied
    cells_evaluated: int

    def as_dict(self) -> dict[str, float | int]:
        return asdict(self)


def _ratio(a: int, b: int) -> float:
    return float(a) / float(b) if b else float("nan")


def map_accuracy(classes: np.ndarray, truth_surface: np.ndarray, truth_free: np.ndarray,
                 dont_care: np.ndarray | None = None) -> MapAccuracy:
    """Compare a classified map (``OccupancyGrid.classes()``) with boolean ground-truth masks of the same shape."""
    if not (classes.shape == truth_surface.shape == truth_free.shape):
        raise ValueError(f"map_accuracy: shapes differ (map {classes.shape}, surface {truth_surface.shape}, "
                         f"free {truth_free.shape})")
    if np.any(truth_surface & truth_free):
        raise ValueError("map_accuracy: a cell cannot be both surface and free in the ground truth")
    care = truth_surface | truth_free
    if dont_care is not None:
        care &= ~dont_care
    surf, free = truth_surface & care, truth_free & care
    m_occ, m_free = classes == OCCUPIED, classes == FREE
    known = (m_occ | m_free) & care
    correct = (m_occ & surf) | (m_free & free)
    iou = _ratio(int(np.count_nonzero(m_occ & surf)), int(np.count_nonzero((m_occ & care) | surf)))
    k = np.ones((3, 3), np.uint8)
    near_surf = cv2.dilate(surf.astype(np.uint8), k) > 0
    near_occ = cv2.dilate((m_occ & care).astype(np.uint8), k) > 0
    occ_care = m_occ & (care | near_surf)
    return MapAccuracy(
        cell_accuracy=_ratio(int(np.count_nonzero(correct)), int(np.count_nonzero(known))),
        coverage=_ratio(int(np.count_nonzero(known)), int(np.count_nonzero(care))),
        occupied_iou=iou,
        occupied_precision_1cell=_ratio(int(np.count_nonzero(occ_care & near_surf)), int(np.count_nonzero(occ_care))),
        occupied_recall_1cell=_ratio(int(np.count_nonzero(surf & near_occ)), int(np.count_nonzero(surf))),
        free_accuracy=_ratio(int(np.count_nonzero(m_free & free)), int(np.count_nonzero((m_free | m_occ) & free))),
        occupied_accuracy=_ratio(int(np.count_nonzero(m_occ & surf)), int(np.count_nonzero((m_free | m_occ) & surf))),
        cells_evaluated=int(np.count_nonzero(care)),
    )
