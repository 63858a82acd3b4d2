"""Property tests draw the same examples on every run (the project is deterministic given a seed): hypothesis'
``derandomize`` profile, unless ``HYPOTHESIS_PROFILE`` names another."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))
