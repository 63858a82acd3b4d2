"""Calibration of thermal cameras and of a camera against a 2-D laser (Haider thesis ch. 4, TMF paper sec. V).

Pure computation on corner lists, images and laser points: no simulator, no CLI. The simulator
renders heated-checkerboard views in ``sim_fixtures.calibration_views``; ``app.calibrate_command``
runs the whole chain and writes the files :mod:`perception.calibration.calibration_file` reads.
"""

from __future__ import annotations


class CalibrationError(ValueError):
    """Calibration input that cannot give a trustworthy result; the message names the problem."""
