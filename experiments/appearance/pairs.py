"""The appearance model (perception.verification.AppearanceModel) on real people: similarity of frame pairs of
the same person in one shot, and of different people, on the real check set's tuning split.

The model is learnt on one labelled box and scored on another; pairs of one person are frames of one shot at
most ``max_gap`` frames apart (the carphone thirds are one man, so they never make a pair of different people).
``tracking.appearance_min`` must sit above what other people score and below what the same person does.

    python -m experiments.appearance.pairs [--split val] [--data runs/datasets/real_check] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

SAME_PERSON_SOURCES = {"carphone"}  # every segment of these shows the same person


def pair_similarities(data_dir: Path, split: str = "val", every_learn: int = 4, every_score: int = 3,
                      every_other: int = 6, max_gap: int = 60) -> tuple[np.ndarray, np.ndarray]:
    """(same-person, different-people) similarities over the labelled people of ``split``."""
    import cv2

    from app.real_check import load_labels
    from perception.verification import AppearanceModel

    items = [i for i in load_labels()["items"] if i["persons"] and i["split"] == split]
    by_segment: dict[str, list[dict]] = {}
    for i in items:
        by_segment.setdefault(i["segment"], []).append(i)
    cache: dict[str, np.ndarray] = {}

    def image(i: dict) -> np.ndarray:
        if i["id"] not in cache:
            img = cv2.imread(str(data_dir / "images" / split / f"{i['id']}.png"))
            if img is None:
                raise FileNotFoundError(f"{data_dir}: no image {i['id']} (build it: python -m app.real_check)")
            cache[i["id"]] = img
        return cache[i["id"]]

    same, other = [], []
    for seg, members in by_segment.items():
        for a in members[::every_learn]:
            model = AppearanceModel()
            model.learn(image(a), a["persons"][0])
            same += [model.similarity(image(b), b["persons"][0]) for b in members[::every_score]
                     if b["id"] != a["id"] and abs(b["frame"] - a["frame"]) <= max_gap]
            for seg2, members2 in by_segment.items():
                src, src2 = seg.split("/")[0], seg2.split("/")[0]
                if seg2 == seg or (src == src2 and src in SAME_PERSON_SOURCES):
                    continue
                other += [model.similarity(image(b), b["persons"][0]) for b in members2[::every_other]]
    return np.array(same), np.array(other)


def summary(same: np.ndarray, other: np.ndarray) -> dict:
    return {"same_pairs": int(len(same)), "other_pairs": int(len(other)),
            "same_p5": float(np.percentile(same, 5)), "same_median": float(np.median(same)),
            "other_p99": float(np.percentile(other, 99)), "other_max": float(other.max())}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", type=Path, default=Path("runs/datasets/real_check"))
    p.add_argument("--split", default="val")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    if not (args.data / "data.yaml").exists():
        from app.real_check import build_real_check

        build_real_check(args.data)
    out = summary(*pair_similarities(args.data, args.split))
    print(json.dumps(out) if args.json else
          f"same person: {out['same_pairs']} pairs, p5 {out['same_p5']:.2f}, median {out['same_median']:.2f}; "
          f"other people: {out['other_pairs']} pairs, p99 {out['other_p99']:.2f}, max {out['other_max']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
