"""Procedural, seeded textures: enough surface detail for trackers and detectors to have something to hold on to.

Every texture is TEX x TEX texels of BGR uint8 covering TEX / TEXELS_PER_M metres and tiles
seamlessly enough for a floor or wall; all of them come from one ``numpy.random.Generator`` so a
scenario seed fixes the look of the world.
"""

from __future__ import annotations

import cv2
import numpy as np

TEX = 256
TEXELS_PER_M = 64.0
FLOOR_KINDS = ("tiles", "wood", "concrete", "carpet")
WALL_KINDS = ("plaster", "brick", "panels")
SURFACE_KINDS = ("fabric", "plastic", "cardboard", "metal", "skin", "rubber")


def _noise(rng: np.random.Generator, scale_px: float, size: int = TEX) -> np.ndarray:
    """Smooth noise in [-1, 1] with features about ``scale_px`` texels wide (wraps at the border)."""
    n = rng.standard_normal((size, size)).astype(np.float32)
    if scale_px > 0.5:
        k = int(scale_px * 3) | 1
        pad = k // 2 + 1  # wrap by hand: GaussianBlur has no BORDER_WRAP
        n = cv2.GaussianBlur(np.pad(n, pad, mode="wrap"), (k, k), scale_px)[pad:-pad, pad:-pad]
    return n / (np.abs(n).max() + 1e-6)


def _tint(gray: np.ndarray, rgb: tuple[int, int, int]) -> np.ndarray:
    """Modulate an intensity field (around 1.0) by an RGB colour; returns BGR uint8."""
    bgr = np.array(rgb[::-1], dtype=np.float32)
    return np.clip(gray[..., None] * bgr, 0, 255).astype(np.uint8)


def _random_colour(rng: np.random.Generator, lo: int = 40, hi: int = 230) -> tuple[int, int, int]:
    return tuple(int(v) for v in rng.integers(lo, hi, size=3))  # type: ignore[return-value]


def make_texture(kind: str, rng: np.random.Generator, rgb: tuple[int, int, int] | None = None) -> np.ndarray:
    """One BGR texture of the given kind; ``rgb`` tints it (None draws a plausible colour)."""
    y, x = np.mgrid[0:TEX, 0:TEX].astype(np.float32)
    if kind == "tiles":
        rgb = rgb or _random_colour(rng, 120, 230)
        tile = 32
        ids = (y // tile) * (TEX // tile) + (x // tile)
        shade = rng.uniform(0.85, 1.1, size=int(ids.max()) + 1).astype(np.float32)[ids.astype(int)]
        grout = ((x % tile) < 2) | ((y % tile) < 2)
        g = shade + 0.06 * _noise(rng, 2.0)
        g[grout] = 0.45
        return _tint(g, rgb)
    if kind == "wood":
        rgb = rgb or (150 + int(rng.integers(-20, 20)), 100 + int(rng.integers(-20, 20)), 60)
        plank = 24
        ids = (y // plank).astype(int)
        offset = rng.uniform(0, TEX, size=TEX // plank + 1)[ids]
        grain = np.sin((x + offset) * 0.35 + 4.0 * _noise(rng, 6.0)) * 0.12
        g = 0.9 + grain + 0.08 * rng.uniform(-1, 1, size=TEX // plank + 1)[ids].astype(np.float32)
        g[(y % plank) < 1.5] = 0.5
        return _tint(g, rgb)
    if kind == "concrete":
        rgb = rgb or (150, 150, 145)
        g = 0.95 + 0.12 * _noise(rng, 8.0) + 0.08 * _noise(rng, 1.0)
        return _tint(g, rgb)
    if kind == "carpet":
        rgb = rgb or _random_colour(rng, 50, 160)
        g = 0.9 + 0.2 * _noise(rng, 0.0) * 0.5 + 0.1 * _noise(rng, 12.0)
        return _tint(g, rgb)
    if kind == "plaster":
        rgb = rgb or _random_colour(rng, 170, 240)
        g = 0.97 + 0.05 * _noise(rng, 3.0) + 0.08 * _noise(rng, 20.0)
        return _tint(g, rgb)
    if kind == "brick":
        rgb = rgb or (170 + int(rng.integers(-30, 30)), 80 + int(rng.integers(-20, 20)), 60)
        bh, bw = 8, 24
        row = (y // bh).astype(int)
        shift = (row % 2) * (bw // 2)
        ids = row * 64 + ((x + shift) // bw).astype(int)
        shade = rng.uniform(0.8, 1.15, size=int(ids.max()) + 1).astype(np.float32)[ids]
        mortar = ((y % bh) < 1.5) | (((x + shift) % bw) < 1.5)
        g = shade + 0.07 * _noise(rng, 1.0)
        g[mortar] = 1.25
        return _tint(g, rgb)
    if kind == "panels":
        rgb = rgb or _random_colour(rng, 120, 220)
        g = 1.0 + 0.04 * _noise(rng, 4.0) + 0.1 * np.sin(y * 0.02).astype(np.float32)
        g[(x % 64) < 2] = 0.6
        return _tint(g, rgb)
    if kind == "fabric":
        rgb = rgb or _random_colour(rng)
        stripes = rng.random() < 0.3
        g = 0.95 + 0.06 * _noise(rng, 0.7)
        if stripes:
            g = g + 0.2 * (np.sin(y * rng.uniform(0.5, 1.5)) > 0)
        return _tint(g, rgb)
    if kind in ("plastic", "rubber", "skin", "metal"):
        rgb = rgb or _random_colour(rng)
        amp = {"plastic": 0.03, "rubber": 0.08, "skin": 0.03, "metal": 0.06}[kind]
        g = 1.0 + amp * _noise(rng, 2.0)
        if kind == "metal":
            g = g + 0.1 * np.sin(x * 0.05).astype(np.float32)
        return _tint(g, rgb)
    if kind == "cardboard":
        rgb = rgb or (190, 150, 100)
        g = 0.95 + 0.06 * _noise(rng, 1.5) + 0.05 * np.sin(x * 0.9).astype(np.float32)
        g[(y % 96) < 2] = 0.7
        return _tint(g, rgb)
    raise ValueError(f"unknown texture kind {kind!r}; known: {FLOOR_KINDS + WALL_KINDS + SURFACE_KINDS}")
