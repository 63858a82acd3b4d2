"""Fleet behaviours: share this robot's view of the target, gather the others', fuse, and agree who goes.

``ctx.transport`` is a fleet link (``app.fleet_link.FleetLink``): it publishes and returns
:class:`perception.fleet_fusion.Observation` objects, so the behaviours know nothing of the wire format.
They never fail the tick: a transport error is counted and reported in the feedback message, and the
robot carries on with its own perception (a robot must keep working when the network does not).
"""

from __future__ import annotations

import numpy as np
import py_trees

from behaviours.context import (
    CLOCK,
    FLEET_ASSIGNMENT,
    FLEET_ESTIMATE,
    FLEET_PEERS,
    FLEET_TABLE,
    ROBOT_POSE,
    TARGET_RAY,
    TARGET_WORLD,
    MissionBehaviour,
    Stopwatch,
)
from perception.fleet_fusion import Observation

Status = py_trees.common.Status


def _now(ctx, bb_get) -> float:
    return float(ctx.fleet_clock()) if ctx.fleet_clock is not None else float(bb_get(CLOCK, 0.0))


class ShareObservation(MissionBehaviour):
    """Publish this tick's measurement (position and covariance, bearing ray) and the robot's pose."""

    READS = (CLOCK, TARGET_WORLD, TARGET_RAY, ROBOT_POSE, FLEET_ASSIGNMENT)
    WRITES = (FLEET_TABLE,)

    def update(self) -> Status:
        ctx = self.ctx
        now = _now(ctx, self.get)
        world, ray, pose = self.get(TARGET_WORLD), self.get(TARGET_RAY), self.get(ROBOT_POSE)
        held = [t for t, r in (self.get(FLEET_ASSIGNMENT) or {}).items() if r == ctx.robot]
        obs = Observation(ctx.robot, now, ctx.config.ranging.source,
                          None if world is None else np.asarray(world.xy, float),
                          None if world is None else np.asarray(world.cov, float), ray,
                          None if pose is None else np.asarray(pose, float), held[0] if held else None)
        # what the peers will accept (an over-tight covariance widened, an absurd part left out), and the same
        # in our own table, so that every robot still fuses the same observations (nothing left: sent as it is,
        # for the transport or the peers to refuse and count)
        shared = ctx.transport.sendable(obs) if hasattr(ctx.transport, "sendable") else obs
        obs = obs if shared is None else shared
        self.set(FLEET_TABLE, {**(self.get(FLEET_TABLE) or {}), ctx.robot: obs})
        try:
            ctx.transport.publish(obs)
            ctx.counters.fleet_sent += 1
        except (ValueError, RuntimeError) as exc:  # never let the network stop the robot
            ctx.counters.fleet_errors += 1
            self.feedback_message = f"publish failed: {exc}"
            return Status.SUCCESS
        what = [w for w, v in (("estimate", world), ("bearing", ray)) if v is not None]
        self.feedback_message = f"shared {', '.join(what) or 'pose'}"
        return Status.SUCCESS


class GatherFleet(MissionBehaviour):
    """Take the peers' messages off the transport; forget robots silent for longer than the lease."""

    READS = (CLOCK,)
    WRITES = (FLEET_PEERS, FLEET_TABLE)

    def update(self) -> Status:
        ctx = self.ctx
        now = _now(ctx, self.get)
        try:
            messages = ctx.transport.poll()
            alive = ctx.transport.peers_alive(now)
        except RuntimeError as exc:
            ctx.counters.fleet_errors += 1
            self.feedback_message = f"poll failed: {exc}"
            messages, alive = [], set()
        table = dict(self.get(FLEET_TABLE) or {})
        for m in messages:
            old = table.get(m.robot)
            if old is None or old.t <= m.t:  # out of order: keep the newer one
                table[m.robot] = m
        lease = ctx.config.fleet.lease_s
        for robot in [r for r in table if r != ctx.robot]:
            if robot not in alive or now - table[robot].t > lease:
                del table[robot]  # silent or gone: out of the fusion within its lease
        peers = sorted(r for r in table if r != ctx.robot)
        self.set(FLEET_TABLE, table)
        self.set(FLEET_PEERS, peers)
        self.feedback_message = f"{len(messages)} messages, peers: {', '.join(peers) or 'none'}"
        return Status.SUCCESS


class FuseFleet(MissionBehaviour):
    """MAP fusion of every robot's latest observation (own included), then the robot-to-target assignment."""

    READS = (CLOCK, FLEET_TABLE)
    WRITES = (FLEET_ESTIMATE, FLEET_ASSIGNMENT)

    def update(self) -> Status:
        ctx = self.ctx
        now = _now(ctx, self.get)
        table = self.get(FLEET_TABLE) or {}
        with Stopwatch(ctx, "fleet"):
            fused = ctx.fleet.fuse(list(table.values()), now)
            assignment: dict[str, str] = {}
            if fused is not None:
                robots = {r: o.pose[:2] for r, o in table.items() if o.pose is not None}
                claims = {r: o.claim for r, o in table.items() if o.claim is not None}
                assignment = ctx.fleet.assign(robots, {"target": fused.xy}, claims)
        self.set(FLEET_ESTIMATE, fused)
        self.set(FLEET_ASSIGNMENT, assignment)
        if fused is None:
            self.feedback_message = "no fleet estimate"
        else:
            self.feedback_message = (f"fused ({fused.xy[0]:.2f}, {fused.xy[1]:.2f}) from "
                                     f"{', '.join(sorted(fused.sources))}; target -> {assignment.get('target')}")
        return Status.SUCCESS
