"""Property tests draw the same examples on every run (the project is deterministic given a seed): hypothesis'
``derandomize`` profile, unless ``HYPOTHESIS_PROFILE`` names another. No profile has a deadline: hypothesis'
default (200 ms an example) would be a wall-clock assertion, and speed is for the benchmarks (bench/)."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))
