"""Rendered frames with their ground truth, shared by the tracker and verification tests."""

from __future__ import annotations

from sim_fixtures.simulator import run_stream


def left_frames(sc, n: int) -> list:
    """(left image, {actor: BoxTruth}) for the first ``n`` ticks of robot 'tracker'."""
    out = []
    for bundles in run_stream(sc, max_ticks=n):
        b = bundles["tracker"]
        out.append((b.images["left"], {t.actor: t for t in b.truth.boxes["left"]}))
    return out
