"""The mission's map: an occupancy grid built from the depth camera's free space, used by the recovery
behaviours (search never sweeps first into a wall; the last known position is moved off an obstacle's
face), with the target's last known position as an object in the map."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest

from app.config import ConfigError, mission_config
from app.robot_runner import build_context
from behaviours.act import GoToLastKnown, Search
from behaviours.context import CLOCK, ROBOT_POSE, TARGET_LAST_KNOWN
from perception.cameras import PinholeCamera


class _NoDetector:
    names = ("person", "robot")

    def detect(self, image):
        return []


def _ctx(pose=(5.0, 5.0, 0.0)):
    py_trees.blackboard.Blackboard.clear()
    config = mission_config({})
    camera = PinholeCamera.from_hfov(640, 480, 90.0).info("left", (0.05, 0.03, 0.4), 0.0, "rgb", True)
    ctx = build_context("robot", camera, config, "person", pose, _NoDetector())
    ctx.seed_blackboard()  # the map reaches the behaviours through the blackboard
    return ctx


def _wall(grid, a, b):
    n = int(np.hypot(*np.subtract(b, a)) / grid.resolution) * 2 + 1
    pts = np.linspace(a, b, n)
    cr = grid.to_cell(pts)
    grid.log_odds[cr[:, 1], cr[:, 0]] = grid.l_max


def _blackboard(ctx, **values):
    client = py_trees.blackboard.Client(name="test", namespace=ctx.namespace)
    for key, value in values.items():
        client.register_key(key=key, access=py_trees.common.Access.WRITE)
        client.set(key, value)
    return client


def _first_yaw_rate(behaviour, client, pose):
    client.set(ROBOT_POSE, np.array(pose))
    behaviour.tick_once()
    cmd = py_trees.blackboard.Blackboard.get(f"{behaviour.ctx.namespace}/cmd/velocity")
    return cmd[2], behaviour.feedback_message


def test_search_turns_away_from_a_wall_on_its_left_first():
    ctx = _ctx()
    pose = (5.0, 5.0, 0.0)
    client = _blackboard(ctx, **{CLOCK: 0.0, ROBOT_POSE: np.array(pose)})
    wz, why = _first_yaw_rate(Search("Search", ctx), client, pose)
    assert wz > 0 and why == "left"  # open floor: left first, as without a map
    _wall(ctx.world_map, (5.0, 5.4), (6.0, 6.2))  # a wall 0.5-0.8 m away on the left-front diagonal
    wz, why = _first_yaw_rate(Search("Search2", ctx), client, pose)
    assert wz < 0 and "wall on the left" in why


def test_go_to_last_known_aims_at_free_floor_beside_an_obstacle():
    ctx = _ctx()
    grid = ctx.world_map
    for x in np.arange(3.0, 9.0, 0.1):  # everything seen free ...
        grid.update_scan((5.0, 5.0), np.array([[x, 7.5]]), np.array([False]))
    _wall(grid, (7.0, 6.0), (7.0, 9.0))  # ... but the last known position lies on this wall's face
    last = np.array([7.0, 7.5])
    assert grid.is_occupied(last)
    _blackboard(ctx, **{CLOCK: 0.0, ROBOT_POSE: np.array([5.0, 7.5, 0.0]), TARGET_LAST_KNOWN: (last, 0.0)})
    b = GoToLastKnown("GoToLastKnown", ctx)
    b.tick_once()
    vx, _, wz = py_trees.blackboard.Blackboard.get(f"{ctx.namespace}/cmd/velocity")
    assert vx > 0 and abs(wz) < 0.3  # still heads there, aiming at free floor short of the wall
    assert "to the last known position" in b.feedback_message


def test_the_map_is_refused_when_it_would_be_huge():
    with pytest.raises(ConfigError, match="map: resolution_m"):
        mission_config({"map": {"resolution_m": 0.001, "size_m": 100.0}})
