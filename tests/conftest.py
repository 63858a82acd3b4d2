"""Property tests draw the same examples on every run (the project is deterministic given a seed): hypothesis'
``derandomize`` profile, unless ``HYPOTHESIS_PROFILE`` names another. No profile has a deadline: hypothesis'
default (200 ms an example) would be a wall-clock assertion, and speed is for the benchmarks (bench/)."""

from __future__ import annotations

import json
import os
from types import SimpleNamespace

import pytest
from hypothesis import settings

settings.register_profile("deterministic", derandomize=True, database=None, deadline=None)
settings.register_profile("explore", derandomize=False, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


class KeepRuns:
    """A mission observer that keeps each robot's run (its context: the map, the counters) for the asserts."""

    def start(self, world, runs, cameras) -> None:
        self.runs = runs

    def tick(self, lines, bundles, runs) -> None:
        pass

    def close(self, report) -> None:
        pass


@pytest.fixture(scope="session")
def hide_and_seek_run(tmp_path_factory):
    """The whole ``hide_and_seek`` mission, run once for every test that asserts on it (the scenario outcomes and
    the map): ``.report``, ``.lines`` (the trace), ``.runs`` (robot name -> RobotRun) and ``.scenario``."""
    from app.config import mission_config
    from app.mission import run_mission
    from sim_fixtures.scenario import load_scenario

    sc = load_scenario("hide_and_seek")
    trace = tmp_path_factory.mktemp("hide_and_seek") / "trace.jsonl"
    keep = KeepRuns()
    report = run_mission(sc, mission_config(sc.mission), trace=trace, observers=[keep])
    lines = [json.loads(line) for line in trace.read_text().splitlines()]
    return SimpleNamespace(report=report, lines=lines, runs=keep.runs, scenario=sc)
