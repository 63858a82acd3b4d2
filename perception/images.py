"""The one check every image consumer makes: a uint8 HxW grey or HxWx3 BGR array, or a clear error."""

from __future__ import annotations

import numpy as np


def checked_image(image: object, who: str, error: type[Exception]) -> np.ndarray:
    """``image`` as uint8 HxW or HxWx3 (an HxWx1 array becomes HxW); ``error`` naming ``who`` otherwise."""
    if not isinstance(image, np.ndarray):
        raise error(f"{who}: expected a numpy uint8 image (HxW grey or HxWx3 BGR), got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise error(f"{who}: expected a uint8 image, got dtype {image.dtype} (convert or scale it to 0..255)")
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    if not (image.ndim == 2 or (image.ndim == 3 and image.shape[2] == 3)):
        raise error(f"{who}: expected an HxW grey or HxWx3 BGR image, got shape {tuple(image.shape)}")
    if image.shape[0] < 1 or image.shape[1] < 1:
        raise error(f"{who}: empty image of shape {tuple(image.shape)}")
    return image
