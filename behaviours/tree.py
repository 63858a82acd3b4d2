"""The single-robot mission tree, composed from config.

    Mission (sequence, guards re-checked every tick)
    ├── Perceive (selector)
    │   ├── Pipeline (sequence)
    │   │   ├── CheckFrame            skip and count a bad frame
    │   │   ├── Localise              EKF: odometry + IMU + marker
    │   │   ├── Target (selector)     Luo Algorithm 1
    │   │   │   ├── KeepLock: IsLocked -> TrackStep (KCF) -> VerifyTrack (pHash, IoU) -> ConfirmLock -> MarkTracking
    │   │   │   ├── Acquire           detect, choose the target, (re-)initialise the tracker
    │   │   │   └── NoTarget          coasting, then lost (perception.target_state, [mission.target])
    │   │   ├── EstimateTarget        depth -> eq. 3-5 -> target filter
    │   │   ├── MapObstacles          free space from depth
    │   │   └── UpdateMap             occupancy grid (depth free space, laser); last known position
    │   └── SkipFrame                 clear the per-frame keys; the target coasts
    ├── Fleet (sequence; only with a transport)
    │   ├── ShareObservation      publish own estimate / bearing ray and pose
    │   ├── GatherFleet           peers' messages; drop robots silent past the lease
    │   └── FuseFleet             MAP fusion (TMF eq. 10-12) with ray triangulation; assignment
    └── Act (parallel: both every tick)
        ├── Decide (selector)
        │   ├── Watchdog: Stale? -> Stop
        │   ├── Follow: TargetInSight? -> Follow
        │   ├── Recover (sequence)
        │   │   ├── TargetWasSeen?
        │   │   └── RecoverOrHold (selector, memory)
        │   │       ├── Retry x recovery.attempts
        │   │       │   └── Attempt (sequence, memory): RecoveryAttempt -> GoToLastKnown -> Search
        │   │       └── HoldLost              every attempt failed: mode "lost", turn slowly in place
        │   └── WaitForTarget (hold still, "detecting")
        └── AvoidObstacles            filter on the chosen command; perception.avoidance's escalation

Recover's stages are timed on the mission clock (``recovery.go_to_last_known_s``, ``recovery.search_s``);
GoToLastKnown ends on arrival or time-out, Search fails when it has swept all round or its time is up.
The moment the target is back (FollowTarget succeeds) the selector stops Recover, resetting every stage.
"""

from __future__ import annotations

import py_trees

from behaviours.act import (
    AvoidObstacles,
    Command,
    Follow,
    GoToLastKnown,
    HoldLost,
    RecoveryAttempt,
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
    SkipFrame,
    TrackStep,
    UpdateMap,
    VerifyTrack,
)

Sequence = py_trees.composites.Sequence
Selector = py_trees.composites.Selector


def build_recover(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    """Go to the last known position, search; retry ``recovery.attempts`` times; then hold and report lost."""
    attempt = Sequence("Attempt", memory=True, children=[
        RecoveryAttempt("RecoveryAttempt", ctx), GoToLastKnown("GoToLastKnown", ctx), Search("Search", ctx)])
    retry = py_trees.decorators.Retry("Retry", attempt, num_failures=ctx.config.recovery.attempts)
    return Sequence("Recover", memory=False, children=[
        TargetWasSeen("TargetWasSeen", ctx),
        Selector("RecoverOrHold", memory=True, children=[retry, HoldLost("HoldLost", ctx)])])


def build_mission_tree(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    keep_lock = Sequence("KeepLock", memory=False, children=[
        IsLocked("IsLocked", ctx), TrackStep("TrackStep", ctx), VerifyTrack("VerifyTrack", ctx),
        ConfirmLock("ConfirmLock", ctx), MarkTracking("MarkTracking", ctx)])
    target = Selector("Target", memory=False, children=[keep_lock, Acquire("Acquire", ctx), NoTarget("NoTarget", ctx)])
    pipeline = Sequence("Pipeline", memory=False, children=[
        CheckFrame("CheckFrame", ctx), Localise("Localise", ctx), target, EstimateTarget("EstimateTarget", ctx),
        MapObstacles("MapObstacles", ctx), UpdateMap("UpdateMap", ctx)])
    perceive = Selector("Perceive", memory=False, children=[pipeline, SkipFrame("SkipFrame", ctx)])
    decide = Selector("Decide", memory=False, children=[
        Sequence("Watchdog", memory=False, children=[Stale("Stale", ctx), Command("Stop", ctx, "stopped")]),
        Sequence("FollowTarget", memory=False, children=[TargetInSight("TargetInSight", ctx), Follow("Follow", ctx)]),
        build_recover(ctx),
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
