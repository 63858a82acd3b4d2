"""Tracker plugins: pick one by name with :func:`create_tracker` (see ``registry.TRACKERS``; default "kcf")."""

from perception.trackers.base import Tracker, TrackerError
from perception.trackers.registry import DEFAULT_TRACKER, TRACKERS, create_tracker, tracker_options

__all__ = ["DEFAULT_TRACKER", "TRACKERS", "Tracker", "TrackerError", "create_tracker", "tracker_options"]
