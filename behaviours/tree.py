"""The single-robot mission tree, composed from config.

    Mission (sequence, guards re-checked every tick)
    ├── Perceive (selector)
    │   ├── Pipeline (sequence)
    │   │   ├── CheckFrame            skip and count a bad frame
    │   │   ├── Localise              EKF: odometry + IMU + marker
    │   │   ├── Target (selector)     Luo Algorithm 1
    │   │   │   ├── KeepLock: IsLocked -> TrackStep (KCF) -> VerifyTrack (pHash, IoU) -> ConfirmLock -> MarkTracking
    │   │   │   ├── Acquire           detect, choose the target, (re-)initialise the tracker
    │   │   │   └── NoTarget          count misses; report unseen, then lost
    │   │   ├── EstimateTarget        depth -> eq. 3-5 -> target filter
    │   │   ├── MapObstacles          free space from depth
    │   │   └── UpdateMap             occupancy grid (depth free space, laser); last known position
    │   └── FrameSkipped
    ├── Fleet (sequence; only with a transport)
    │   ├── ShareObservation      publish own estimate / bearing ray and pose
    │   ├── GatherFleet           peers' messages; drop robots silent past the lease
    │   └── FuseFleet             MAP fusion (TMF eq. 10-12) with ray triangulation; assignment
    └── Act (parallel: both every tick)
        ├── Decide (selector)
        │   ├── Watchdog: Stale? -> Stop
        │   ├── Follow: TargetInSight? -> Follow
        │   ├── Recover: TargetWasSeen? -> (memory) GoToLastKnown -> Search -> HoldLost
        │   └── WaitForTarget (hold still, "detecting")
        └── AvoidObstacles            staged filter on the chosen command
"""

from __future__ import annotations

import py_trees

from behaviours.act import (
    AvoidObstacles,
    Command,
    Follow,
    GoToLastKnown,
    HoldLost,
    Search,
    Stale,
    TargetInSight,
    TargetWasSeen,
)
from behaviours.context import MissionContext
from behaviours.fleet import FuseFleet, GatherFleet, ShareObservation
from behaviours.perceive import (
    Acquire,
    CheckFrame,
    ConfirmLock,
    EstimateTarget,
    IsLocked,
    Localise,
    MapObstacles,
    MarkTracking,
    NoTarget,
    TrackStep,
    UpdateMap,
    VerifyTrack,
)

Sequence = py_trees.composites.Sequence
Selector = py_trees.composites.Selector


def build_mission_tree(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    keep_lock = Sequence("KeepLock", memory=False, children=[
        IsLocked("IsLocked", ctx), TrackStep("TrackStep", ctx), VerifyTrack("VerifyTrack", ctx),
        ConfirmLock("ConfirmLock", ctx), MarkTracking("MarkTracking", ctx)])
    target = Selector("Target", memory=False, children=[keep_lock, Acquire("Acquire", ctx), NoTarget("NoTarget", ctx)])
    pipeline = Sequence("Pipeline", memory=False, children=[
        CheckFrame("CheckFrame", ctx), Localise("Localise", ctx), target, EstimateTarget("EstimateTarget", ctx),
        MapObstacles("MapObstacles", ctx), UpdateMap("UpdateMap", ctx)])
    perceive = Selector("Perceive", memory=False, children=[
        pipeline, py_trees.behaviours.Success("FrameSkipped")])
    recover = Sequence("Recover", memory=False, children=[
        TargetWasSeen("TargetWasSeen", ctx),
        Sequence("Stages", memory=True, children=[
            GoToLastKnown("GoToLastKnown", ctx), Search("Search", ctx), HoldLost("HoldLost", ctx)])])
    decide = Selector("Decide", memory=False, children=[
        Sequence("Watchdog", memory=False, children=[Stale("Stale", ctx), Command("Stop", ctx, "stopped")]),
        Sequence("FollowTarget", memory=False, children=[TargetInSight("TargetInSight", ctx), Follow("Follow", ctx)]),
        recover,
        Command("WaitForTarget", ctx, "detecting"),
    ])
    # a parallel ticks both every tick: the avoidance filter also sees the command of a recovery stage that
    # is still running, and the stage keeps its progress (a sequence would skip the filter while it runs)
    act = py_trees.composites.Parallel("Act", policy=py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=False),
                                       children=[decide, AvoidObstacles("AvoidObstacles", ctx)])
    children = [perceive, act]
    if ctx.transport is not None:
        fleet = Sequence("Fleet", memory=False, children=[
            ShareObservation("ShareObservation", ctx), GatherFleet("GatherFleet", ctx), FuseFleet("FuseFleet", ctx)])
        children = [perceive, fleet, act]
    return Sequence("Mission", memory=False, children=children)
