"""The Fleet branch's nodes alone, on the real in-process transport (app.transport.inprocess, wrapped in
app.fleet_link.FleetLink by app.robot_runner.attach_fleet): ShareObservation publishes this robot's view and
keeps it in FLEET_TABLE, GatherFleet takes the peers' messages and forgets a silent peer after the lease,
FuseFleet fuses the table and assigns the target. A test clock is the fleet's time line."""

from __future__ import annotations

import math

import numpy as np
import pytest
from py_trees.common import Status

from app.config import mission_config
from app.fleet_link import FleetLink
from app.robot_runner import attach_fleet, build_context
from app.transport.inprocess import InProcessBus, InProcessTransport
from behaviours.context import (
    CLOCK,
    FLEET_ASSIGNMENT,
    FLEET_ESTIMATE,
    FLEET_PEERS,
    FLEET_TABLE,
    ROBOT_POSE,
    TARGET_RAY,
    TARGET_WORLD,
)
from behaviours.fleet import FuseFleet, GatherFleet, ShareObservation
from perception.cameras import PinholeCamera
from perception.fleet_fusion import Observation
from perception.projection import WorldEstimate
from perception.triangulation import Ray
from tests.behaviours.conftest import Board, FixedDetector, FixedTracker, tick

T0 = 100.0


class Clock:
    def __init__(self, t: float = T0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def _link(name: str, bus: InProcessBus, clock: Clock, lease_s: float) -> InProcessTransport:
    return InProcessTransport(name, bus, clock=clock, lease_s=lease_s)


def _fleet(make_ctx, settings=None):
    """This robot ("robot") with its fleet link on a bus, and a peer's link on the same bus."""
    ctx = make_ctx(settings)
    clock, bus, lease = Clock(), InProcessBus(), ctx.config.fleet.lease_s
    attach_fleet(ctx, _link("robot", bus, clock, lease), clock)
    peer = FleetLink(_link("peer", bus, clock, lease))
    return ctx, Board(ctx), clock, peer


def _world(xy, var: float = 0.01) -> WorldEstimate:
    return WorldEstimate(np.array(xy, float), np.eye(2) * var, 0.9, 2.0, 0.0)


def _obs(robot: str, t: float, xy=None, pose=(0.0, 0.0, 0.0), var: float = 0.04, ray=None, claim=None):
    return Observation(robot, t, "depth_image", None if xy is None else np.array(xy, float),
                       None if xy is None else np.eye(2) * var, ray, None if pose is None else np.array(pose, float),
                       claim)


# -- ShareObservation ------------------------------------------------------------------------------------------
def test_share_publishes_the_measurement_and_keeps_it_in_the_table(make_ctx) -> None:
    ctx, bb, clock, peer = _fleet(make_ctx)
    node = ShareObservation("ShareObservation", ctx)
    ray = Ray(np.array([0.05, 0.03, 0.4]), np.array([1.0, 0.2, 0.0]))
    bb.write(**{CLOCK: 3.0, TARGET_WORLD: _world((2.5, 0.5)), TARGET_RAY: ray, ROBOT_POSE: np.array([0.0, 0.0, 0.1])})
    assert tick(node) == Status.SUCCESS
    assert ctx.counters.fleet_sent == 1 and ctx.counters.fleet_errors == 0
    assert node.feedback_message == "shared estimate, bearing"

    own = bb[FLEET_TABLE]["robot"]
    assert set(bb[FLEET_TABLE]) == {"robot"}
    assert own.t == T0, "stamped on the fleet clock, not the mission clock"
    np.testing.assert_allclose(own.xy, (2.5, 0.5))
    np.testing.assert_allclose(own.pose, (0.0, 0.0, 0.1))
    assert own.claim is None

    (got,) = peer.poll()
    assert got.robot == "robot" and got.t == T0 and got.sensor == ctx.config.ranging.source == "depth_image"
    np.testing.assert_allclose(got.xy, (2.5, 0.5))
    np.testing.assert_allclose(got.cov, np.eye(2) * 0.01)
    np.testing.assert_allclose(got.ray.origin, ray.origin)
    np.testing.assert_allclose(got.ray.direction, ray.direction)
    np.testing.assert_allclose(got.pose, (0.0, 0.0, 0.1))
    assert peer.peers_alive(T0) == {"robot"}


def test_share_keeps_the_peers_entries_and_shares_its_claim(make_ctx) -> None:
    ctx, bb, clock, peer = _fleet(make_ctx)
    node = ShareObservation("ShareObservation", ctx)
    theirs = _obs("peer", T0 - 0.1, (2.0, 1.0))
    bb.write(**{FLEET_TABLE: {"peer": theirs}, FLEET_ASSIGNMENT: {"target": "robot"}, ROBOT_POSE: np.zeros(3)})
    assert tick(node) == Status.SUCCESS
    assert bb[FLEET_TABLE]["peer"] is theirs and bb[FLEET_TABLE]["robot"].claim == "target"
    assert peer.poll()[0].claim == "target"
    assert node.feedback_message == "shared pose", "nothing measured: the pose alone"

    bb[FLEET_ASSIGNMENT] = {"target": "peer"}
    tick(node)
    assert bb[FLEET_TABLE]["robot"].claim is None


@pytest.mark.parametrize("why", ["closed transport", "nothing to share"])
def test_a_transport_error_is_counted_and_never_fails_the_tick(make_ctx, why) -> None:
    ctx, bb, clock, peer = _fleet(make_ctx)
    node = ShareObservation("ShareObservation", ctx)
    if why == "closed transport":
        ctx.transport.close()  # publish raises TransportError
        bb[ROBOT_POSE] = np.zeros(3)
    # else: no estimate, ray or pose: the message is refused (MessageError, a ValueError)
    assert tick(node) == Status.SUCCESS
    assert ctx.counters.fleet_errors == 1 and ctx.counters.fleet_sent == 0
    assert node.feedback_message.startswith("publish failed")
    assert "robot" in bb[FLEET_TABLE], "its own view still counts for its own fusion"
    assert peer.poll() == []


# -- GatherFleet -----------------------------------------------------------------------------------------------
def _gather(make_ctx, settings=None):
    ctx, bb, clock, peer = _fleet(make_ctx, settings)
    bb[FLEET_TABLE] = {"robot": _obs("robot", T0, (2.0, 1.0))}
    return ctx, bb, clock, peer, GatherFleet("GatherFleet", ctx)


def test_gather_takes_the_peers_messages(make_ctx) -> None:
    ctx, bb, clock, peer, node = _gather(make_ctx)
    peer.publish(_obs("peer", T0, (2.1, 0.9), pose=(3.0, 1.0, math.pi)))
    clock.t = T0 + 0.05
    assert tick(node) == Status.SUCCESS
    table = bb[FLEET_TABLE]
    assert set(table) == {"robot", "peer"}
    np.testing.assert_allclose(table["peer"].xy, (2.1, 0.9))
    np.testing.assert_allclose(table["peer"].pose, (3.0, 1.0, math.pi))
    assert bb[FLEET_PEERS] == ["peer"]
    assert node.feedback_message == "1 messages, peers: peer"


def test_gather_keeps_the_newer_message(make_ctx) -> None:
    ctx, bb, clock, peer, node = _gather(make_ctx)
    clock.t = T0 + 0.2
    peer.publish(_obs("peer", T0 + 0.2, (2.2, 1.0)))
    peer.publish(_obs("peer", T0 + 0.1, (2.1, 1.0)))  # delayed on the way: arrives after the newer one
    tick(node)
    assert bb[FLEET_TABLE]["peer"].t == T0 + 0.2
    peer.publish(_obs("peer", T0 + 0.15, (2.15, 1.0)))  # older than the one held
    tick(node)
    assert bb[FLEET_TABLE]["peer"].t == T0 + 0.2
    clock.t = T0 + 0.3
    peer.publish(_obs("peer", T0 + 0.3, (2.3, 1.0)))
    tick(node)
    assert bb[FLEET_TABLE]["peer"].t == T0 + 0.3
    np.testing.assert_allclose(bb[FLEET_TABLE]["peer"].xy, (2.3, 1.0))


def test_a_silent_peer_is_dropped_after_the_lease(make_ctx) -> None:
    ctx, bb, clock, peer, node = _gather(make_ctx)
    lease = ctx.config.fleet.lease_s
    peer.publish(_obs("peer", T0, (2.1, 0.9)))
    tick(node)
    clock.t = T0 + 0.8 * lease
    tick(node)
    assert bb[FLEET_PEERS] == ["peer"] and "peer" in bb[FLEET_TABLE]
    clock.t = T0 + lease + 0.05
    assert tick(node) == Status.SUCCESS
    assert bb[FLEET_PEERS] == [] and set(bb[FLEET_TABLE]) == {"robot"}, "its own entry stays"


def test_a_peer_whose_news_is_older_than_the_lease_is_dropped_though_it_publishes(make_ctx) -> None:
    ctx, bb, clock, peer, node = _gather(make_ctx)
    peer.publish(_obs("peer", T0 - 1.2 * ctx.config.fleet.lease_s, (2.1, 0.9)))  # sent now, stamped long ago
    tick(node)
    assert bb[FLEET_PEERS] == [] and "peer" not in bb[FLEET_TABLE]


def test_the_lease_is_fleet_lease_s(make_ctx) -> None:
    ctx, bb, clock, peer, node = _gather(make_ctx, {"fleet": {"lease_s": 3.0}})
    peer.publish(_obs("peer", T0, (2.1, 0.9)))
    tick(node)
    clock.t = T0 + 2.5
    tick(node)
    assert bb[FLEET_PEERS] == ["peer"]
    clock.t = T0 + 3.1
    tick(node)
    assert bb[FLEET_PEERS] == []


# -- FuseFleet -------------------------------------------------------------------------------------------------
def _fuse(make_ctx, table):
    ctx, bb, clock, peer = _fleet(make_ctx)
    bb[FLEET_TABLE] = table
    return ctx, bb, FuseFleet("FuseFleet", ctx)


def test_fuse_combines_the_table_and_sends_the_nearer_robot(make_ctx) -> None:
    ctx, bb, node = _fuse(make_ctx, {"robot": _obs("robot", T0, (2.0, 1.0), pose=(0.0, 1.0, 0.0)),
                                     "peer": _obs("peer", T0 - 0.1, (2.2, 1.0), pose=(3.0, 1.0, math.pi))})
    assert tick(node) == Status.SUCCESS
    fused = bb[FLEET_ESTIMATE]
    assert set(fused.sources) == {"robot", "peer"}
    assert 2.0 < fused.xy[0] < 2.2 and fused.xy[1] == pytest.approx(1.0, abs=1e-6)
    assert np.trace(fused.cov) < np.trace(np.eye(2) * 0.04), "two views are better than one"
    assert bb[FLEET_ASSIGNMENT] == {"target": "peer"}, "0.9 m from the peer, 2.1 m from this robot"
    assert "target -> peer" in node.feedback_message


def test_fuse_leaves_out_stale_views_but_assigns_robots_that_measure_nothing(make_ctx) -> None:
    ctx, bb, node = _fuse(make_ctx, {"robot": _obs("robot", T0, (2.0, 1.0), pose=(0.0, 1.0, 0.0)),
                                     "peer": _obs("peer", T0 - 1.0, (5.0, 5.0), pose=(3.0, 5.0, 0.0)),
                                     "scout": _obs("scout", T0, None, pose=(2.5, 1.5, 0.0))})
    tick(node)
    assert set(bb[FLEET_ESTIMATE].sources) == {"robot"}
    np.testing.assert_allclose(bb[FLEET_ESTIMATE].xy, (2.0, 1.0), atol=1e-6)
    assert bb[FLEET_ASSIGNMENT] == {"target": "scout"}


def test_fuse_triangulates_two_bearings(make_ctx) -> None:
    target = np.array([2.0, 2.0])
    rays = {}
    for name, origin in (("robot", (0.0, 0.0)), ("peer", (4.0, 0.0))):
        o = np.array([*origin, 0.4])
        rays[name] = _obs(name, T0, None, pose=(*origin, 0.0), ray=Ray(o, np.array([*(target - origin), 0.0])))
    ctx, bb, node = _fuse(make_ctx, rays)
    assert tick(node) == Status.SUCCESS
    fused = bb[FLEET_ESTIMATE]
    np.testing.assert_allclose(fused.xy, target, atol=1e-6)
    assert set(fused.sources) == {"peer+robot"} or set(fused.sources) == {"robot+peer"}
    assert bb[FLEET_ASSIGNMENT].get("target") in {"robot", "peer"}


def test_a_claim_holds_the_target_against_a_slightly_nearer_robot(make_ctx) -> None:
    def table(claim):
        return {"robot": _obs("robot", T0, (2.0, 1.0), pose=(0.8, 1.0, 0.0), claim=claim),
                "peer": _obs("peer", T0, (2.0, 1.0), pose=(3.0, 1.0, math.pi))}

    ctx, bb, node = _fuse(make_ctx, table(None))
    tick(node)
    assert bb[FLEET_ASSIGNMENT] == {"target": "peer"}  # 1.0 m against 1.2 m
    bb[FLEET_TABLE] = table("target")
    tick(node)
    assert bb[FLEET_ASSIGNMENT] == {"target": "robot"}, "within fleet.switch_penalty_m (0.5 m)"


def test_fuse_with_nothing_to_fuse(make_ctx) -> None:
    ctx, bb, node = _fuse(make_ctx, {"robot": _obs("robot", T0, None)})
    assert tick(node) == Status.SUCCESS
    assert bb[FLEET_ESTIMATE] is None and bb[FLEET_ASSIGNMENT] == {}
    assert node.feedback_message == "no fleet estimate"


# -- the three together, two robots on one bus -----------------------------------------------------------------
def test_one_robots_measurement_reaches_the_others_fusion(make_ctx) -> None:
    ctx = make_ctx()
    camera = PinholeCamera.from_hfov(640, 480, 90.0).info("left", (0.05, 0.03, 0.4), 0.0, "rgb", True)
    other = build_context("chaser", camera, mission_config({}), "person", (3.0, 1.0, math.pi), FixedDetector(),
                          FixedTracker)
    other.seed_blackboard()
    clock, bus, lease = Clock(), InProcessBus(), ctx.config.fleet.lease_s
    attach_fleet(ctx, _link("robot", bus, clock, lease), clock)
    attach_fleet(other, _link("chaser", bus, clock, lease), clock)
    robots = {c.robot: (c, Board(c), [ShareObservation("Share", c), GatherFleet("Gather", c), FuseFleet("Fuse", c)])
              for c in (ctx, other)}
    robots["robot"][1].write(**{TARGET_WORLD: _world((2.0, 1.0)), ROBOT_POSE: np.zeros(3)})
    robots["chaser"][1].write(**{ROBOT_POSE: np.array([3.0, 1.0, math.pi])})  # it sees nothing
    for _ in range(2):
        clock.t += 1 / 15
        for _c, _bb, nodes in robots.values():
            assert [tick(n) for n in nodes] == [Status.SUCCESS] * 3
    for name, (c, bb, _nodes) in robots.items():
        assert bb[FLEET_PEERS] == [r for r in ("chaser", "robot") if r != name]
        np.testing.assert_allclose(bb[FLEET_ESTIMATE].xy, (2.0, 1.0), atol=1e-6)
        assert set(bb[FLEET_ESTIMATE].sources) == {"robot"}
        assert bb[FLEET_ASSIGNMENT] == {"target": "chaser"}, "both agree: the chaser is nearer"
        assert c.counters.fleet_sent == 2 and c.counters.fleet_errors == 0
