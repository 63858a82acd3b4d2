"""The objects layer: where objects of interest were seen, one entry per physical object.

An observation (class, world position, confidence, time) joins the nearest object of the same class
within that class's gate, which then moves to the confidence-weighted mean of its observations
(``last_xy`` keeps the latest one for things that move) and counts it; otherwise it starts a new
object. After each observation, objects of one class closer than their gate are merged, so two
tracks that turn out to be one object become one. Keyed objects (:meth:`ObjectsLayer.set_keyed`)
are single entries that are replaced, not merged: the mission's "last known position of the target".
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

# a hot spot's position is the centroid of the hot returns in one view, which moves with the face seen
DEFAULT_GATES_M = {"person": 0.8, "robot": 0.8, "hot_spot": 1.5}
TARGET_LAST_KNOWN = "target_last_known"


@dataclass
class MapObject:
    id: int
    label: str
    x: float
    y: float
    confidence: float  # highest confidence of any observation
    first_seen: float
    last_seen: float
    count: int = 1
    last_xy: tuple[float, float] = (0.0, 0.0)
    temperature_c: float | None = None  # highest temperature measured on it, where known
    source: str = ""
    key: str | None = None  # set for keyed objects
    weight: float = field(default=0.0, repr=False)  # sum of confidences behind (x, y)

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x, self.y)

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["last_xy"] = list(self.last_xy)
        d.pop("weight")
        return d


class ObjectsLayer:
    def __init__(self, gates_m: dict[str, float] | None = None, default_gate_m: float = 0.8) -> None:
        self.gates = {**DEFAULT_GATES_M, **(gates_m or {})}
        self.default_gate = float(default_gate_m)
        self.objects: list[MapObject] = []
        self._next_id = 1

    def gate(self, label: str) -> float:
        return self.gates.get(label, self.default_gate)

    def observe(self, label: str, xy, confidence: float, t: float, temperature_c: float | None = None,
                source: str = "") -> MapObject:
        """Add one detection in world coordinates; returns the object it joined or started."""
        x, y = (float(v) for v in xy)
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"objects: {label} observed at a non-finite position ({x}, {y})")
        w = max(float(confidence), 1e-3)
        best, best_d = None, self.gate(label)
        for o in self.objects:
            if o.label == label and o.key is None:
                d = math.hypot(o.x - x, o.y - y)
                if d <= best_d:
                    best, best_d = o, d
        if best is None:
            best = MapObject(self._next_id, label, x, y, float(confidence), float(t), float(t), 1, (x, y),
                             temperature_c, source, None, w)
            self._next_id += 1
            self.objects.append(best)
        else:
            best.x = (best.x * best.weight + x * w) / (best.weight + w)
            best.y = (best.y * best.weight + y * w) / (best.weight + w)
            best.weight += w
            best.count += 1
            best.confidence = max(best.confidence, float(confidence))
            best.first_seen, best.last_seen = min(best.first_seen, float(t)), max(best.last_seen, float(t))
            best.last_xy = (x, y)
            if temperature_c is not None:
                best.temperature_c = temperature_c if best.temperature_c is None else max(best.temperature_c,
                                                                                           temperature_c)
            if source and source not in best.source.split("+"):
                best.source = f"{best.source}+{source}" if best.source else source
        return self._merge_into(best)

    def _merge_into(self, obj: MapObject) -> MapObject:
        """Fold every other unkeyed object of the same class within the gate into ``obj``."""
        gate = self.gate(obj.label)
        others = [o for o in self.objects if o is not obj and o.key is None and o.label == obj.label
                  and math.hypot(o.x - obj.x, o.y - obj.y) <= gate]
        for o in others:
            tot = obj.weight + o.weight
            obj.x, obj.y = (obj.x * obj.weight + o.x * o.weight) / tot, (obj.y * obj.weight + o.y * o.weight) / tot
            obj.weight, obj.count = tot, obj.count + o.count
            obj.confidence = max(obj.confidence, o.confidence)
            if o.last_seen > obj.last_seen:
                obj.last_xy = o.last_xy
            obj.first_seen, obj.last_seen = min(obj.first_seen, o.first_seen), max(obj.last_seen, o.last_seen)
            if o.temperature_c is not None:
                obj.temperature_c = o.temperature_c if obj.temperature_c is None else max(obj.temperature_c,
                                                                                          o.temperature_c)
            obj.id = min(obj.id, o.id)
            self.objects.remove(o)
        return obj

    def set_keyed(self, key: str, label: str, xy, t: float, confidence: float = 1.0, source: str = "") -> MapObject:
        """Create or replace the single object called ``key`` (never merged with detections)."""
        x, y = (float(v) for v in xy)
        for o in self.objects:
            if o.key == key:
                o.label, o.x, o.y, o.last_xy = label, x, y, (x, y)
                o.confidence, o.last_seen, o.count, o.source = float(confidence), float(t), o.count + 1, source
                return o
        o = MapObject(self._next_id, label, x, y, float(confidence), float(t), float(t), 1, (x, y), None, source, key,
                      1.0)
        self._next_id += 1
        self.objects.append(o)
        return o

    def set_last_known_target(self, xy, t: float, confidence: float = 1.0, source: str = "mission") -> MapObject:
        """The mission's last known position of its target, as one object labelled ``target_last_known``."""
        return self.set_keyed(TARGET_LAST_KNOWN, TARGET_LAST_KNOWN, xy, t, confidence, source)

    def keyed(self, key: str) -> MapObject | None:
        return next((o for o in self.objects if o.key == key), None)

    def near(self, xy, radius_m: float, label: str | None = None) -> list[MapObject]:
        """Objects within ``radius_m`` of ``xy``, nearest first."""
        x, y = (float(v) for v in xy)
        found = [(math.hypot(o.x - x, o.y - y), o) for o in self.objects if label is None or o.label == label]
        return [o for d, o in sorted(found, key=lambda p: p[0]) if d <= radius_m]

    def of_label(self, label: str) -> list[MapObject]:
        return [o for o in self.objects if o.label == label]

    def __len__(self) -> int:
        return len(self.objects)

    def to_json(self, min_count: int = 1) -> dict[str, Any]:
        """JSON-ready: ``{"frame": "map", "objects": [...]}``, objects seen fewer than ``min_count`` times left out
        (keyed objects always kept)."""
        objs = [o.as_dict() for o in sorted(self.objects, key=lambda o: o.id) if o.key or o.count >= min_count]
        return {"frame": "map", "units": {"position": "m", "time": "s", "temperature": "degC"}, "objects": objs}

    def dumps(self, min_count: int = 1) -> str:
        return json.dumps(self.to_json(min_count), indent=2) + "\n"
