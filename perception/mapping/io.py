"""Map files a robotics engineer already knows: the ROS ``map_server`` pair, a temperature image with its YAML,
the objects as JSON.

- ``map.pgm`` + ``map.yaml``: trinary occupancy (``mode: trinary``, ``negate: 0``): occupied 0 (black),
  free 254 (white), unknown 205, the first image row at the top of the map (largest y); ``origin`` is the
  world pose of the lower-left pixel, so ``map_server`` / ``nav2_map_server`` load it as it is.
- ``temperature.png`` + ``temperature.yaml``: the highest temperature per cell as a 16-bit PNG on the same
  grid (``degC = offset_c + value * scale_c``, ``value 0`` = never seen), and ``temperature_latest.png`` with
  the latest temperature in the same encoding.
- ``objects.json``: see :meth:`perception.mapping.objects.ObjectsLayer.to_json`.

YAML is written by hand (flat keys, flow lists) and read back by :func:`read_simple_yaml`, which
understands only that subset.
"""

from __future__ import annotations

import ast
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception.mapping.grid import FREE, OCCUPIED, UNKNOWN, GridConfig, OccupancyGrid
from perception.mapping.temperature import TemperatureLayer

PGM_OCCUPIED, PGM_FREE, PGM_UNKNOWN = 0, 254, 205
TEMP_SCALE_C = 0.01
TEMP_OFFSET_C = -100.0  # value 0 (and so -100 degC) means "never seen"


def _fmt(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(round(v, 9))
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    if isinstance(v, str):
        return v if v and all(ch.isalnum() or ch in "._-/" for ch in v) else '"' + v.replace('"', '\\"') + '"'
    return str(v)


def write_simple_yaml(path: Path, items: dict[str, Any], comment: str = "") -> None:
    lines = [f"# {line}" for line in comment.splitlines()] if comment else []
    lines += [f"{k}: {_fmt(v)}" for k, v in items.items()]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")


def read_simple_yaml(path: Path) -> dict[str, Any]:
    """Flat ``key: value`` YAML with numbers, booleans, strings and flow lists (what this module writes)."""
    out: dict[str, Any] = {}
    for n, raw in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), start=1):
        line = raw.split(" #")[0].strip() if not raw.lstrip().startswith("#") else ""
        if not line:
            continue
        if ":" not in line:
            raise ValueError(f"{path}:{n}: expected 'key: value', got {raw!r}")
        key, val = (s.strip() for s in line.split(":", 1))
        if val in ("true", "false"):
            out[key] = val == "true"
            continue
        try:
            out[key] = ast.literal_eval(val)
        except (ValueError, SyntaxError):
            out[key] = val.strip('"')
    return out


def _origin(cfg: GridConfig) -> list[float]:
    return [float(cfg.origin_m[0]), float(cfg.origin_m[1]), 0.0]


def occupancy_image(grid: OccupancyGrid) -> np.ndarray:
    """The trinary map_server image (uint8), top row = largest y."""
    cls = grid.classes()
    img = np.full(cls.shape, PGM_UNKNOWN, np.uint8)
    img[cls == FREE] = PGM_FREE
    img[cls == OCCUPIED] = PGM_OCCUPIED
    return np.ascontiguousarray(img[::-1])


def write_occupancy(grid: OccupancyGrid, out_dir: Path, stem: str = "map") -> tuple[Path, Path]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pgm, yml = out_dir / f"{stem}.pgm", out_dir / f"{stem}.yaml"
    if not cv2.imwrite(str(pgm), occupancy_image(grid)):
        raise OSError(f"could not write {pgm}")
    cfg = grid.config
    write_simple_yaml(yml, {
        "image": pgm.name, "mode": "trinary", "resolution": float(cfg.resolution_m), "origin": _origin(cfg),
        "negate": 0, "occupied_thresh": float(cfg.occupied_thresh), "free_thresh": float(cfg.free_thresh),
    }, comment="ROS map_server map (target-tracker map): occupied 0, free 254, unknown 205")
    return pgm, yml


def read_occupancy(yaml_path: Path) -> tuple[np.ndarray, dict[str, Any]]:
    """Classes (int8, row 0 at the origin's y, like ``OccupancyGrid.classes()``) and the YAML's fields, decoded the
    way map_server does (``p = (255 - v) / 255``, or ``v / 255`` with ``negate``)."""
    meta = read_simple_yaml(yaml_path)
    for k in ("image", "resolution", "origin", "occupied_thresh", "free_thresh"):
        if k not in meta:
            raise ValueError(f"{yaml_path}: missing key {k!r}")
    img_path = Path(yaml_path).parent / meta["image"]
    img = cv2.imread(str(img_path), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise ValueError(f"{img_path}: cannot be read as an image")
    v = img.astype(np.float64)
    p = v / 255.0 if meta.get("negate", 0) else (255.0 - v) / 255.0
    cls = np.full(img.shape, UNKNOWN, np.int8)
    cls[p > meta["occupied_thresh"]] = OCCUPIED
    cls[p < meta["free_thresh"]] = FREE
    return cls[::-1].copy(), meta


def _encode_temps(t: np.ndarray) -> np.ndarray:
    v = np.rint((t - TEMP_OFFSET_C) / TEMP_SCALE_C)
    v = np.where(np.isfinite(t), np.clip(v, 1, 65535), 0)
    return np.ascontiguousarray(v.astype(np.uint16)[::-1])


def decode_temperature_image(img: np.ndarray) -> np.ndarray:
    """The 16-bit temperature image back to degC per cell (row 0 at the origin's y), NaN where never seen."""
    t = TEMP_OFFSET_C + img.astype(np.float32) * np.float32(TEMP_SCALE_C)
    t[img == 0] = np.nan
    return t[::-1].copy()


def write_temperature(layer: TemperatureLayer, out_dir: Path, stem: str = "temperature") -> tuple[Path, Path, Path]:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    hi, latest, yml = out_dir / f"{stem}.png", out_dir / f"{stem}_latest.png", out_dir / f"{stem}.yaml"
    for path, arr in ((hi, layer.highest), (latest, layer.latest)):
        if not cv2.imwrite(str(path), _encode_temps(arr)):
            raise OSError(f"could not write {path}")
    cfg = layer.config
    seen = np.isfinite(layer.highest)
    write_simple_yaml(yml, {
        "image": hi.name, "latest_image": latest.name, "layer": "highest", "encoding": "mono16",
        "resolution": float(cfg.resolution_m), "origin": _origin(cfg),
        "scale_c": TEMP_SCALE_C, "offset_c": TEMP_OFFSET_C, "unknown_value": 0,
        "cells_seen": int(np.count_nonzero(seen)),
        **({"max_c": float(np.nanmax(layer.highest))} if seen.any() else {}),
    }, comment="temperature layer (target-tracker map): degC = offset_c + value * scale_c; value 0 = never seen;\n"
               "same grid as map.yaml, first image row = largest y")
    return hi, latest, yml


def read_temperature(yaml_path: Path, latest: bool = False) -> tuple[np.ndarray, dict[str, Any]]:
    meta = read_simple_yaml(yaml_path)
    path = Path(yaml_path).parent / meta["latest_image" if latest else "image"]
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None or img.dtype != np.uint16:
        raise ValueError(f"{path}: not a 16-bit temperature image")
    return decode_temperature_image(img), meta

