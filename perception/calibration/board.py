"""The thesis's calibration checkerboard: 9 x 7 squares of 50 mm (Haider sec. 4.3), hence 8 x 6 inner corners.

Reading of the thesis: "the chess pattern is of 9 x 7 square size where each square is 50mm x
50mm", so 9 x 7 counts squares and OpenCV's pattern size (inner corners) is 8 x 6 = 48 corners.
(The thesis also says the pattern is printed on A3 paper; 450 x 350 mm of squares does not fit
A3's 420 x 297 mm, so one of the two figures is loose; the square count is the one the
calibration depends on.) The board plate (the wooden plane it is glued on) extends ``margin_m``
beyond the squares on every side; laser beams that hit the plate count as board points.

Board frame: origin at the first inner corner, x along a row of corners, y along a column, z
into the board (OpenCV's object-point convention), so every board point has z = 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Board:
    squares_x: int = 9
    squares_y: int = 7
    square_m: float = 0.05
    margin_m: float = 0.025

    @property
    def pattern_size(self) -> tuple[int, int]:
        """Inner corners per row and per column, as ``cv2.findChessboardCorners`` wants them."""
        return self.squares_x - 1, self.squares_y - 1

    @property
    def n_corners(self) -> int:
        return (self.squares_x - 1) * (self.squares_y - 1)

    def object_points(self) -> np.ndarray:
        """(N, 3) float64 inner-corner positions in the board frame, row by row (OpenCV's order)."""
        nx, ny = self.pattern_size
        yy, xx = np.mgrid[0:ny, 0:nx]
        pts = np.stack([xx.ravel(), yy.ravel(), np.zeros(nx * ny)], axis=1) * self.square_m
        return pts.astype(np.float64)

    def squares_extent(self) -> tuple[float, float, float, float]:
        """x0, y0, x1, y1 of the squares in the board frame (metres)."""
        s = self.square_m
        return -s, -s, (self.squares_x - 1) * s, (self.squares_y - 1) * s

    def plate_extent(self) -> tuple[float, float, float, float]:
        x0, y0, x1, y1 = self.squares_extent()
        m = self.margin_m
        return x0 - m, y0 - m, x1 + m, y1 + m

    def centre(self) -> np.ndarray:
        x0, y0, x1, y1 = self.squares_extent()
        return np.array([(x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.0])

    def inside_plate(self, xy: np.ndarray) -> np.ndarray:
        """True where board-frame points (N, 2+) lie on the plate."""
        x0, y0, x1, y1 = self.plate_extent()
        p = np.atleast_2d(xy)
        return (p[:, 0] >= x0) & (p[:, 0] <= x1) & (p[:, 1] >= y0) & (p[:, 1] <= y1)

    def is_dark_square(self, i: np.ndarray, j: np.ndarray) -> np.ndarray:
        """Square (i, j), counted from the top-left square (-1, -1) at (0, 0): the corner squares are dark
        (absorb more of the heating lamps' light, so they are the warm ones)."""
        return (np.asarray(i) + np.asarray(j)) % 2 == 0


THESIS_BOARD = Board()
