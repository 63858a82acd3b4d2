"""Tracker plugins by name. Adding one is one module and one line in :data:`TRACKERS`.

A plugin class takes its config as keyword arguments and says which it accepts through
``options()`` (a dict of keys and defaults).
"""

from __future__ import annotations

from typing import Any

from perception.plugins import plugin_class, refuse_unknown_keys
from perception.trackers.base import Tracker, TrackerError

TRACKERS: dict[str, str] = {
    "kcf": "perception.trackers.opencv_trackers:KcfTracker",
    "csrt": "perception.trackers.opencv_trackers:CsrtTracker",
    "mil": "perception.trackers.opencv_trackers:MilTracker",
}

DEFAULT_TRACKER = "kcf"


def tracker_class(name: str) -> type:
    """The class registered as ``name``; TrackerError listing the known names otherwise."""
    return plugin_class(TRACKERS, name, "tracker", TrackerError)


def tracker_options(name: str) -> dict[str, Any]:
    """Config keys ``name`` accepts, with their defaults."""
    return dict(tracker_class(name).options())


def create_tracker(name: str = DEFAULT_TRACKER, **config: Any) -> Tracker:
    """Build the plugin ``name`` from its config; unknown names and unknown keys are refused by name."""
    cls = tracker_class(name)
    refuse_unknown_keys("tracker", name, config, sorted(cls.options()), TrackerError)
    return cls(**config)
