"""Decide-and-act behaviours: watchdog stop, follow, go to the last known position, search, hold lost,
wait for a first detection, and obstacle avoidance as a filter on whatever command was chosen.

All timeouts run on the mission clock (the frame time), so they mean the same in a fast
simulation as on the robot.
"""

from __future__ import annotations

import math

import numpy as np
import py_trees

from behaviours.context import (
    AVOID_STAGE,
    CLOCK,
    CMD_VELOCITY,
    FLEET_ASSIGNMENT,
    FLEET_ESTIMATE,
    FRAME_LAST_GOOD_T,
    FREE_SPACE,
    LOCALISATION_OK,
    MAP_GRID,
    MODE,
    OBSTACLE_MEMORY,
    RECOVERY_PATH,
    ROBOT_POSE,
    TARGET_BOX,
    TARGET_ESTIMATE,
    TARGET_EVER_SEEN,
    TARGET_LAST_KNOWN,
    TARGET_LAST_VELOCITY,
    TARGET_RAY,
    TARGET_STATUS,
    TARGET_VELOCITY,
    MissionBehaviour,
)
from perception.avoidance import ADJUST, CLEAR, SLOW, STEER, AvoidEscalation, safe_speed, stopping_distance
from perception.mapping.planner import PlannerConfig, Replanner
from perception.obstacles import path_distance, world_to_body_xy
from perception.target_state import LOST, expected_position

Status = py_trees.common.Status
STOP = (0.0, 0.0, 0.0)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def body_frame(pose: np.ndarray, xy) -> tuple[float, float]:
    """Range and bearing (body frame, positive left) of a world point from a robot pose."""
    dx, dy = float(xy[0]) - pose[0], float(xy[1]) - pose[1]
    return math.hypot(dx, dy), _wrap(math.atan2(dy, dx) - pose[2])


class Stale(MissionBehaviour):
    """Condition: frames stopped arriving or localisation is no longer trustworthy."""

    READS = (CLOCK, FRAME_LAST_GOOD_T, LOCALISATION_OK)

    def update(self) -> Status:
        w = self.ctx.config.watchdog
        age = self.get(CLOCK, 0.0) - self.get(FRAME_LAST_GOOD_T, -math.inf)
        if age > w.frame_timeout_s:
            self.feedback_message = f"no good frame for {age:.2f} s"
            return Status.SUCCESS
        if age < -w.frame_timeout_s:  # the clock went back: the last good frame is from a time line left behind
            self.feedback_message = f"clock went back {-age:.2f} s"
            return Status.SUCCESS
        if self.get(LOCALISATION_OK, True) is False:
            self.feedback_message = "localisation stale"
            return Status.SUCCESS
        return Status.FAILURE


class Command(MissionBehaviour):
    """Write a fixed command and a mode (stop, hold still)."""

    WRITES = (CMD_VELOCITY, MODE)

    def __init__(self, name: str, ctx, mode: str, cmd=STOP, status: Status = Status.SUCCESS) -> None:
        super().__init__(name, ctx)
        self.mode, self.cmd, self.result = mode, cmd, status

    def update(self) -> Status:
        self.set(CMD_VELOCITY, self.cmd)
        self.set(MODE, self.mode)
        return self.result


class TargetInSight(MissionBehaviour):
    """Condition: this robot has the target (a box or an estimate), or, with ``fleet.follow_fleet``, the fleet has."""

    READS = (TARGET_BOX, TARGET_ESTIMATE, FLEET_ESTIMATE)

    def update(self) -> Status:
        if self.get(TARGET_BOX) is not None or self.get(TARGET_ESTIMATE) is not None:
            return Status.SUCCESS
        if self.ctx.config.fleet.follow_fleet and self.get(FLEET_ESTIMATE) is not None:
            self.feedback_message = "the fleet sees it"
            return Status.SUCCESS
        return Status.FAILURE


class TargetWasSeen(MissionBehaviour):
    READS = (TARGET_EVER_SEEN,)

    def update(self) -> Status:
        return Status.SUCCESS if self.get(TARGET_EVER_SEEN, False) else Status.FAILURE


class Follow(MissionBehaviour):
    """Keep the target centred and hold the standoff distance, with speed scaled by range; never closer
    than ``min_distance_m`` (it backs away).

    Where the target is: this robot's own estimate; else the fleet's fused estimate (a robot that does not
    see the target goes where the fleet says it is); else the bearing of its own box, without range. With a
    fleet, only the robot the target is assigned to drives to it; the others keep it in view ("observing").
    """

    READS = (TARGET_BOX, TARGET_ESTIMATE, TARGET_VELOCITY, ROBOT_POSE, TARGET_STATUS, TARGET_RAY, FLEET_ESTIMATE,
             FLEET_ASSIGNMENT, MAP_GRID, CLOCK)
    WRITES = (CMD_VELOCITY, MODE, RECOVERY_PATH)

    GIVE_PASS_GAP_S = 0.5

    def __init__(self, name: str, ctx) -> None:
        super().__init__(name, ctx)
        self.route = _replanner(ctx.config.recovery)
        # the side of the target's line a step aside keeps to, once chosen, and when it last stepped (Follow
        # returns each tick, so py_trees re-initialises it each tick: the pass is timed on the mission clock)
        self.give_side: float | None = None
        self.give_t = -math.inf

    def round_obstacle(self, pose: np.ndarray, xy, rng: float, standoff: float) -> np.ndarray | None:
        """Where to steer for a target out of sight behind what the map shows occupied: a point on the shortest
        path round it (``perception.mapping.planner``); None when the way is open, or the map has no path."""
        grid = self.get(MAP_GRID)
        if grid is None or not self.ctx.config.recovery.plan or self.get(TARGET_BOX) is not None \
                or rng <= standoff + 0.3:
            self.route.reset()
            return None
        xy = np.asarray(xy, dtype=np.float64)
        short = pose[:2] + (xy - pose[:2]) * max(0.0, rng - self.ctx.target_radius_m - 0.2) / rng
        if not grid.occupied_along(pose[:2], short):
            self.route.reset()
            return None
        aim = self.route.aim(grid, pose[:2], xy, self.ctx.obstacle_config.robot_radius_m, self.get(CLOCK, 0.0))
        self.set(RECOVERY_PATH, self.route.path)
        return aim

    def standoff(self) -> float:
        """``follow.standoff_m``, or farther when the whole target would not fit in the camera's view nearer
        (``follow.keep_in_view``; a level pinhole camera: the top of the target at the top of the image)."""
        f, cam = self.ctx.config.follow, self.ctx.camera
        if not f.keep_in_view or cam.model != "pinhole" or not cam.fy:
            return f.standoff_m
        half_v = math.atan((cam.height / 2.0) / float(cam.fy))
        above = self.ctx.target_height_m - float(cam.mount_m[2])
        fits = (above / math.tan(half_v) if above > 0 else 0.0) + float(cam.mount_m[0]) + self.ctx.target_radius_m
        return max(f.standoff_m, fits + 0.1)

    def feedforward(self, pose: np.ndarray, xy, rng: float) -> tuple[float, float]:
        """The target's own motion as (speed away from the robot, bearing rate), from the filter's velocity,
        weighted down as its uncertainty grows past ``feedforward_std_mps``; (0, 0) without one."""
        f = self.ctx.config.follow
        vel = self.get(TARGET_VELOCITY)
        if vel is None or rng < 1e-3 or f.k_feedforward == 0.0:
            return 0.0, 0.0
        v, cov = vel
        std = math.sqrt(max(0.0, float(np.trace(cov)) / 2.0))
        weight = f.k_feedforward / (1.0 + (std / max(f.feedforward_std_mps, 1e-6)) ** 2)
        ux, uy = (float(xy[0]) - pose[0]) / rng, (float(xy[1]) - pose[1]) / rng
        away = ux * float(v[0]) + uy * float(v[1])
        across = ux * float(v[1]) - uy * float(v[0])  # positive: it moves to the robot's left
        return weight * away, weight * across / rng

    def give_way(self, pose: np.ndarray, xy) -> float:
        """Sideways speed (body frame, positive left) that steps the robot out of the line of a target walking at
        it: one that turns back along its way would walk into the robot, which cannot back away as fast as a
        person walks; 0 when the target will pass clear, is slow, or far off in time (a holonomic base only).

        The side is chosen once for a pass (:attr:`give_side`) and kept until the step is over: near a head-on
        line the side of it the robot is on flips with the velocity's noise, and a step that turns back at the
        last moment walks into the target."""
        now = float(self.get(CLOCK, 0.0))
        kept = self.give_side if now - self.give_t <= self.GIVE_PASS_GAP_S else None  # else another pass
        vy, side = self._step_aside(pose, xy, kept)
        self.give_side = side if vy != 0.0 else None
        if vy != 0.0:
            self.give_t = now
        return vy

    def _step_aside(self, pose: np.ndarray, xy, kept: float | None) -> tuple[float, float | None]:
        """(sideways speed, the side of the target's line it steps to), keeping to ``kept`` if that is set."""
        f = self.ctx.config.follow
        vel = self.get(TARGET_VELOCITY)
        if f.give_way_mps <= 0.0 or vel is None:
            return 0.0, None
        v = np.asarray(vel[0], dtype=float)
        speed2 = float(v @ v)
        if speed2 < 0.3 ** 2:
            return 0.0, None
        rel = np.asarray(pose[:2], dtype=float) - np.asarray(xy, dtype=float)  # target to robot
        closest_in = float(rel @ v) / speed2
        if not 0.0 < closest_in <= f.give_way_horizon_s:
            return 0.0, None
        cross = float(v[0] * rel[1] - v[1] * rel[0])
        miss = abs(cross) / math.sqrt(speed2)
        if miss >= f.give_way_clearance_m:
            return 0.0, None
        side = 1.0 if cross >= 0.0 else -1.0  # step further to the side of its line the robot is on
        # ... the side chosen for this pass, unless the robot is now well over on the other one
        if kept is not None and (side == kept or miss < 0.5 * f.give_way_clearance_m):
            side = kept
            miss = cross * side / math.sqrt(speed2)  # negative: still on the other side
        normal = side * np.array([-v[1], v[0]]) / math.sqrt(speed2)
        lateral = -math.sin(pose[2]) * normal[0] + math.cos(pose[2]) * normal[1]  # its body-frame y part
        # as fast as clears its line in the time left, and at least in proportion to how near it passes
        need = (f.give_way_clearance_m - miss) / max(closest_in, 1e-3)
        scale = max(1.0 - miss / f.give_way_clearance_m, need / f.give_way_mps)
        return f.give_way_mps * min(1.0, scale) * lateral, side

    def update(self) -> Status:
        f = self.ctx.config.follow
        est, box, pose = self.get(TARGET_ESTIMATE), self.get(TARGET_BOX), self.get(ROBOT_POSE)
        fleet, ray = self.get(FLEET_ESTIMATE), self.get(TARGET_RAY)
        cam = self.ctx.camera
        from_fleet = False
        if est is not None:
            rng, bearing = body_frame(pose, est[0])
        elif fleet is not None and self.ctx.config.fleet.follow_fleet:
            rng, bearing = body_frame(pose, fleet.xy)
            from_fleet = True
        elif ray is not None:  # no range (omnidirectional camera): the bearing of the ray
            rng, bearing = None, _wrap(math.atan2(ray.direction[1], ray.direction[0]) - pose[2])
        else:  # a box without depth: bearing from the pixel only, no range
            u = box[0] + box[2] / 2
            rng, bearing = None, cam.yaw_rad - math.atan((u - cam.cx) / cam.fx)
        assigned = (self.get(FLEET_ASSIGNMENT) or {}).get("target")
        observing = assigned is not None and assigned != self.ctx.robot
        away = turn = 0.0
        standoff = self.standoff()
        detour = None
        if est is not None and rng is not None:
            away, turn = self.feedforward(pose, est[0], rng)
            detour = None if observing or f.rotate_only else self.round_obstacle(pose, est[0], rng, standoff)
            if detour is not None:  # out of sight behind an obstacle: steer along the path round it
                bearing, turn = body_frame(pose, detour)[1], 0.0
        wz = float(np.clip(f.k_yaw * bearing + turn, -f.max_yaw_rate_rps, f.max_yaw_rate_rps))
        v = 0.0
        if rng is not None and not f.rotate_only and not observing:
            if rng < f.min_distance_m:  # too close: back away, faster from a target walking at it
                v = -min(f.max_reverse_mps, max(0.3, -away))
            else:
                # near the standoff it creeps in, unless the target walks away: then it keeps pace
                v_max = min(f.max_speed_mps,
                            max(away, 0.0) + f.approach_speed_mps * min(1.0, rng / (2.0 * standoff)))
                v = float(np.clip(away + f.k_linear * (rng - standoff), -f.max_reverse_mps, v_max))
            v *= max(0.0, math.cos(min(abs(bearing) * 1.5, math.pi / 2)))  # turn to it before driving at it
        # drive along the camera axis only: the path the robot sweeps is then the one its camera checks; the one
        # exception is stepping aside for a target walking at it
        vy = self.give_way(pose, est[0]) if est is not None and not observing and not f.rotate_only else 0.0
        self.set(CMD_VELOCITY, (v, vy, wz))
        status = self.get(TARGET_STATUS)
        if abs(vy) > 0.05:
            mode = "giving_way"
        elif detour is not None:
            mode = "going_round"
        elif from_fleet:
            mode = "following_fleet"
        elif observing:
            mode = "observing"
        elif status == "reacquiring":
            mode = "reacquiring"
        elif rng is not None and rng > standoff + 0.4 and not f.rotate_only:
            mode = "approaching"
        else:
            mode = "tracking"
        self.set(MODE, mode)
        self.feedback_message = f"{mode}: range {rng if rng is None else round(rng, 2)} m, " \
                                f"bearing {math.degrees(bearing):.0f} deg"
        return Status.SUCCESS


class TimedStage(MissionBehaviour):
    """A recovery stage with a timeout on the mission clock."""

    READS = (CLOCK,)
    timeout_s = 10.0

    def initialise(self) -> None:
        self.t0 = None

    def elapsed(self) -> float:
        now = self.get(CLOCK, 0.0)
        if self.t0 is None:
            self.t0 = now
        return now - self.t0


class GoToLastKnown(TimedStage):
    """Drive to where the target was last measured, carried on at its last velocity (``recovery.predict_s``,
    :func:`expected_target`), stopping short; done on arrival or timeout.

    With a map, it drives along the shortest path on the map that keeps clear of what the map shows occupied
    (``perception.mapping.planner``), re-planned every ``replan_s`` as the map fills in: where the target was
    is behind an obstacle as often as not. Without a map, or with no path on it, it drives straight there and
    leaves the obstacles to AvoidObstacles."""

    READS = (CLOCK, TARGET_LAST_KNOWN, TARGET_LAST_VELOCITY, ROBOT_POSE, MAP_GRID)
    WRITES = (CMD_VELOCITY, MODE, RECOVERY_PATH)

    def __init__(self, name: str, ctx) -> None:
        super().__init__(name, ctx)
        self.route = _replanner(ctx.config.recovery)

    def initialise(self) -> None:
        super().initialise()
        self.route.reset()

    def update(self) -> Status:
        r = self.ctx.config.recovery
        if self.elapsed() > r.go_to_last_known_s:
            self.feedback_message = "timed out"
            return Status.SUCCESS
        grid = self.get(MAP_GRID)
        goal, carried = expected_target(self, grid)
        if goal is None:
            return Status.SUCCESS
        if grid is not None and grid.is_occupied(goal):  # measured on an obstacle's face: go to free floor by it
            free = grid.nearest_free(goal, max_radius_m=1.0, clearance_m=0.2)
            goal = goal if free is None else free
        pose = self.get(ROBOT_POSE)
        rng, _ = body_frame(pose, goal)
        if rng <= r.arrive_m:
            self.feedback_message = "arrived"
            return Status.SUCCESS
        aim, how = goal, ""
        if grid is not None and r.plan:
            on_path = self.route.aim(grid, pose[:2], goal, self.ctx.obstacle_config.robot_radius_m,
                                     self.get(CLOCK, 0.0))
            self.set(RECOVERY_PATH, self.route.path)
            path = self.route.path
            if on_path is None:
                aim, how = goal, " (no path on the map: straight there)"
            else:
                aim = on_path
                how = f", round an obstacle ({path.length_m:.1f} m path)" if len(path.points) > 2 else ""
        _, bearing = body_frame(pose, aim)
        f = self.ctx.config.follow
        v = min(r.max_speed_mps, 0.6 * (rng - r.arrive_m) + 0.1) * max(0.0, math.cos(min(abs(bearing) * 1.5,
                                                                                           math.pi / 2)))
        wz = float(np.clip(f.k_yaw * bearing, -f.max_yaw_rate_rps, f.max_yaw_rate_rps))
        self.set(CMD_VELOCITY, (v, 0.0, wz))
        self.set(MODE, "going_to_last_known")
        where = "where it was heading" if carried else "the last known position"
        self.feedback_message = f"{rng:.2f} m to {where}{how}"
        return Status.RUNNING


def expected_target(behaviour: MissionBehaviour, grid) -> tuple[np.ndarray | None, bool]:
    """Where the lost target should be now (``perception.target_state.expected_position`` over
    ``recovery.predict_s``), and whether it was carried on from where it was last measured; (None, False)
    without a last known position. The carried part stops short of the first thing the map shows occupied
    on the way: a walker turns at a wall."""
    last = behaviour.get(TARGET_LAST_KNOWN)
    if last is None:
        return None, False
    xy = np.asarray(last[0], dtype=np.float64)
    now = behaviour.get(CLOCK, float(last[1]))
    goal = expected_position(xy, float(last[1]), behaviour.get(TARGET_LAST_VELOCITY), now,
                             behaviour.ctx.config.recovery.predict_s)
    if grid is not None and float(np.hypot(*(goal - xy))) > 1e-6:
        hit = grid.first_occupied_along(xy, goal)
        if hit is not None:
            back = xy - np.asarray(hit, dtype=np.float64)
            gap = float(np.hypot(*back))
            goal = np.asarray(hit, dtype=np.float64) + back * min(1.0, 0.25 / gap) if gap > 1e-6 else xy
    return goal, float(np.hypot(*(goal - xy))) > 0.05


def _replanner(r) -> Replanner:
    """A path planner on the recovery config's settings."""
    return Replanner(PlannerConfig(clearance_m=r.plan_clearance_m), replan_s=r.replan_s, lookahead_m=r.lookahead_m)


class Search(TimedStage):
    """Turn by the search angle to the side where the target should be now, then the other way past the start by
    the same angle, then sweep all round. Where the target should be lies farther round than the search angle
    (it walked past the robot): turn as far as faces it, then on round the same way. Fails when the sweep is
    done or its time is up without the target (the attempt failed: Recover retries or gives up); while it runs,
    Decide's FollowTarget branch takes over the moment the target is back.

    The first side: the side of the robot's heading where the target should be now (:func:`expected_target`: its
    last measured position carried on at its last velocity); after GoToLastKnown the robot stands by where the
    target was, facing the way it came. Without a
    velocity worth the name, the side of the last known position; left when that is straight ahead. Never first
    toward a wall the map shows within ``map.search_clearance_m``.
    """

    READS = (CLOCK, ROBOT_POSE, MAP_GRID, TARGET_LAST_KNOWN, TARGET_LAST_VELOCITY)
    WRITES = (CMD_VELOCITY, MODE)

    SIDE_DEG = 10.0  # a predicted bearing nearer straight ahead than this picks no side

    def initialise(self) -> None:
        super().initialise()
        self.start_heading = None
        self.sign, self.why = 1.0, ""
        self.first_angle = math.radians(self.ctx.config.recovery.search_angle_deg)
        self.phase = 0
        self.turned = 0.0
        self.last_heading = None

    def update(self) -> Status:
        r = self.ctx.config.recovery
        if self.elapsed() > r.search_s:
            self.feedback_message = "search timed out"
            return Status.FAILURE
        pose = self.get(ROBOT_POSE)
        heading = float(pose[2])
        a = math.radians(r.search_angle_deg)
        if self.start_heading is None:
            self.start_heading = self.last_heading = heading
            self.sign = self._first_side(pose, a)
        self.turned += _wrap(heading - self.last_heading)
        self.last_heading = heading
        sides = ("left", "right") if self.sign > 0 else ("right", "left")
        if self.first_angle > a + 1e-9:  # turned to face it, behind: then on round the same way
            phases = ((self.first_angle, 1.0, sides[0]), (self.first_angle + 2 * math.pi - a, 1.0, "wide sweep"))
        else:  # first side, other side past the start, then a full sweep
            phases = ((a, 1.0, sides[0]), (-a, -1.0, sides[1]), (2 * math.pi - a, 1.0, "wide sweep"))
        while self.phase < len(phases):
            goal, way, _ = phases[self.phase]
            if (self.sign * goal - self.turned) * self.sign * way > 0.03:
                break
            self.phase += 1
        if self.phase >= len(phases):
            self.feedback_message = "searched all round"
            return Status.FAILURE
        _, way, label = phases[self.phase]
        self.set(CMD_VELOCITY, (0.0, 0.0, self.sign * way * r.search_yaw_rate_rps))
        self.set(MODE, "searching")
        self.feedback_message = label + self.why
        return Status.RUNNING

    def expected_bearing(self, pose) -> tuple[float | None, str]:
        """The bearing (from the robot's heading) of where the target should be now, and why; None without a
        last known position, or standing on it."""
        xy, carried = expected_target(self, self.get(MAP_GRID))
        if xy is None or float(np.hypot(*(xy - pose[:2]))) < 0.05:
            return None, ""
        return body_frame(pose, xy)[1], " (where it was heading)" if carried else " (toward the last known position)"

    def _first_side(self, pose, angle: float) -> float:
        """+1 (left first) or -1, and :attr:`first_angle`; see the class docstring."""
        bearing, why = self.expected_bearing(pose)
        sign, self.why = 1.0, ""
        self.first_angle = angle
        if bearing is not None and abs(bearing) >= math.radians(self.SIDE_DEG):
            sign, self.why = (1.0 if bearing > 0 else -1.0), why
            # a target that walked past the robot is behind it: the first turn goes as far as faces it
            self.first_angle = max(angle, abs(bearing))
        grid = self.get(MAP_GRID)
        if grid is None:
            return sign
        reach = self.ctx.config.map.search_clearance_m
        blocked = {}
        for side in (1.0, -1.0):
            h = pose[2] + side * angle
            end = (pose[0] + reach * math.cos(h), pose[1] + reach * math.sin(h))
            blocked[side] = grid.occupied_along(pose[:2], end)
        if blocked[sign] and not blocked[-sign]:
            self.why = f" (wall on the {'left' if sign > 0 else 'right'})"
            self.first_angle = angle
            return -sign
        return sign


class RecoveryAttempt(MissionBehaviour):
    """Counts the recovery's attempts (go to the last known position, then search) in the robot's counters."""

    def update(self) -> Status:
        self.ctx.counters.recovery_attempts += 1
        self.feedback_message = f"attempt {self.ctx.counters.recovery_attempts}"
        return Status.SUCCESS


class HoldLost(MissionBehaviour):
    """Every recovery attempt failed: say so (mode ``lost``), and keep watching until the target shows up again:
    turn slowly in place (``recovery.lost_yaw_rps``; 0 holds still). A person who walked off in a room comes
    back round, often behind the robot; a turn in place sweeps no more floor than the robot stands on."""

    WRITES = (CMD_VELOCITY, MODE, TARGET_STATUS)

    def initialise(self) -> None:
        self.ctx.counters.lost_events += 1

    def update(self) -> Status:
        rate = self.ctx.config.recovery.lost_yaw_rps
        self.set(CMD_VELOCITY, (0.0, 0.0, rate) if rate > 0.0 else STOP)
        self.set(MODE, "lost")
        self.set(TARGET_STATUS, LOST)
        self.feedback_message = f"target lost; turning in place at {rate:.2f} rad/s" if rate > 0.0 else \
            "target lost; holding still"
        return Status.RUNNING


class AvoidObstacles(MissionBehaviour):
    """A filter on the chosen command, on what lies on the robot's path: the arc the command (vx, wz) drives, as
    wide as the robot plus ``side_margin_m`` a side. Obstacles beside the path do not count.

    - Driving along a planned path (``ADJUST_MODES``), something on the path within the steering band, where an arc
      within ``adjust_yaw_rps`` of the chosen one is clear as far as the robot needs to stop: drive that arc (stage
      ``adjust``; the mode stays what was chosen). A pursuit aiming at a point on the path past a box beside the
      robot bends its arc into the box's margin; the way itself is open.
    - Something on the path within ``danger_m`` of the robot's edge: the escalation of ``perception.avoidance``
      (stop, back off, turn to the other side) owns the command until it is over or the way is free again.
    - Within ``slow_m`` beyond that, when the chosen speed would reach the ``danger_m`` band within
      ``steer_horizon_s``: slow down and turn toward free space (stage ``steer``, mode ``avoiding``).
    - Farther: drive no faster than the robot can stop in the room it has, after its reaction time, braking at
      ``brake_decel_mps2`` (stage ``slow``; the chosen mode stays: it is still following, only slower).
    """

    READS = (CMD_VELOCITY, FREE_SPACE, CLOCK, MODE, ROBOT_POSE, OBSTACLE_MEMORY, MAP_GRID)
    WRITES = (CMD_VELOCITY, MODE, AVOID_STAGE)
    # the modes that drive along a planned path, where the arc is only the means: following, the arc keeps the
    # camera on the target, and bending it at the chosen speed loses a fast walker (the steering band slows first)
    ADJUST_MODES = ("going_to_last_known", "going_round")

    def __init__(self, name: str, ctx) -> None:
        super().__init__(name, ctx)
        # not in initialise(): py_trees calls that on every tick of a behaviour that returned SUCCESS,
        # and the escalation must survive from tick to tick
        a = ctx.config.avoid
        self.escalation = AvoidEscalation(stop_s=a.stop_s, back_off_s=a.back_off_s,
                                          back_off_speed_mps=a.back_off_speed_mps)

    def reach(self, free) -> tuple[float, float]:
        """The escalation's and the steering band's distances from the robot centre."""
        a = self.ctx.config.avoid
        stop = free.robot_radius_m + a.danger_m
        return stop, stop + a.slow_m

    def ahead(self, free, vx: float, wz: float, length_m: float) -> float:
        """How far along the path of (vx, wz) the nearest obstacle is, in view or remembered; inf beyond length_m."""
        curvature = wz / vx if vx > 0.02 else 0.0
        half = free.robot_radius_m + self.ctx.config.avoid.side_margin_m
        remembered = path_distance(self._out_of_view(free), curvature, half)
        return min(free.path_distance(curvature, half, length_m), remembered if remembered <= length_m else math.inf)

    def adjusted(self, free, vx: float, wz: float, length_m: float) -> float | None:
        """The yaw rate nearest ``wz``, within ``adjust_yaw_rps`` of it and the follow yaw limit, whose arc at
        ``vx`` is clear for ``length_m``; None when there is none."""
        a, limit = self.ctx.config.avoid, self.ctx.config.follow.max_yaw_rate_rps
        if a.adjust_yaw_rps <= 0.0:
            return None
        for step in np.linspace(a.adjust_yaw_rps / 4.0, a.adjust_yaw_rps, 4):
            for alt in (wz - step, wz + step):
                if abs(alt) <= limit and self.ahead(free, vx, alt, length_m) == math.inf:
                    return float(alt)
        return None

    def update(self) -> Status:
        status = self._filter()
        self._check_behind()
        vx, vy, wz = self.get(CMD_VELOCITY, STOP)
        free = self.get(FREE_SPACE)
        if abs(vy) > 0.02 and free is not None and not self._side_clear(free, vy):
            self.set(CMD_VELOCITY, (vx, 0.0, wz))
            self.feedback_message = "no room to step aside"
        return status

    def behind(self, vx: float, wz: float, length_m: float) -> float:
        """Backing along the arc of (vx < 0, wz): how far the nearest obstacle the memory or the map holds is along
        it (the camera does not see behind; they do), inf beyond ``length_m``."""
        pose = self.get(ROBOT_POSE)
        if pose is None:
            return math.inf
        parts = []
        memory = self.get(OBSTACLE_MEMORY)
        if memory is not None and len(memory):
            parts.append(memory.points_body(pose))
        grid = self.get(MAP_GRID)
        if grid is not None:
            world = grid.occupied_within(pose[:2], length_m + self.ctx.obstacle_config.robot_radius_m + 0.5)
            parts.append(world_to_body_xy(world, pose))
        pts = np.concatenate(parts) if parts else np.zeros((0, 2))
        if len(pts) == 0:
            return math.inf
        half = self.ctx.obstacle_config.robot_radius_m + self.ctx.config.avoid.side_margin_m
        # mirrored front to back, the backward arc is a forward one of the same wz / vx
        d = path_distance(pts * np.array([-1.0, 1.0]), wz / vx, half)
        return d if d <= length_m else math.inf

    def _check_behind(self) -> None:
        """Whatever backs the robot (Follow backing from a target walking at it, the escalation's back-off) backs
        no faster than it can stop before what lies behind, with ``danger_m`` to spare."""
        a = self.ctx.config.avoid
        vx, vy, wz = self.get(CMD_VELOCITY, STOP)
        if vx >= -0.02:
            return
        radius = self.ctx.obstacle_config.robot_radius_m
        need = radius + stopping_distance(-vx, a.reaction_s, a.brake_decel_mps2, a.danger_m)
        room = self.behind(vx, wz, max(need, radius + a.danger_m + a.slow_m))
        safe = safe_speed(room - radius, a.reaction_s, a.brake_decel_mps2, a.danger_m)
        if -vx <= safe:
            return
        self.set(CMD_VELOCITY, (-safe if safe > 0.02 else 0.0, vy, wz))
        if self.get(AVOID_STAGE) in (None, CLEAR):
            self.set(AVOID_STAGE, SLOW)
        self.feedback_message = f"obstacle {room - radius:.2f} m behind: backing at {safe:.2f} m/s"

    def _side_clear(self, free, vy: float) -> bool:
        """Room for a sideways step (``give_way``): no obstacle, in view or remembered, beside the robot within
        ``danger_m`` of its edge on that side."""
        a = self.ctx.config.avoid
        r = free.robot_radius_m
        memory = self.get(OBSTACLE_MEMORY)
        parts = [p for p in (free.points_body, None if memory is None else memory.points_body(self.get(ROBOT_POSE)))
                 if p is not None and len(p)]
        if not parts:
            return True
        pts = np.concatenate(parts)
        side = np.sign(vy) * pts[:, 1]
        beside = (np.abs(pts[:, 0]) <= r + a.side_margin_m) & (side > 0.0) & (side <= r + a.danger_m)
        return int(np.count_nonzero(beside)) < 2

    def _filter(self) -> Status:
        a = self.ctx.config.avoid
        free = self.get(FREE_SPACE)
        vx, vy, wz = self.get(CMD_VELOCITY, STOP)
        if self.get(MODE) == "stopped":  # the watchdog stopped the robot: its view is stale, nothing to drive on
            self.escalation.reset()
            self.set(AVOID_STAGE, CLEAR)
            return Status.SUCCESS
        if self.escalation.active:
            if free is not None:  # the way is free again (for what was chosen): the escalation ends early
                stop, slow = self.reach(free)
                ahead = self.ahead(free, vx, wz, slow)
                self.escalation.relieve(stop_clear=ahead > stop, slow_clear=ahead > slow)
            status = self._escalate()
            if self.escalation.active:
                return status
            # the escalation ended this tick: the chosen command is checked like any other
        if free is None or vx <= 0.02:  # not driving forward: nothing to filter
            self.set(AVOID_STAGE, CLEAR)
            return Status.SUCCESS
        stop, slow = self.reach(free)
        radius = free.robot_radius_m
        # the path is checked as far as the chosen speed needs to stop, and at least over the steering band
        need = radius + stopping_distance(vx, a.reaction_s, a.brake_decel_mps2, a.danger_m)
        length = max(slow, need)
        ahead = self.ahead(free, vx, wz, length)
        # steer only for what the chosen speed reaches within steer_horizon_s: a robot creeping up to its standoff
        # beside a box keeps facing its target (the speed cap below still holds it to what it can stop in)
        steer = ahead <= slow and vx * a.steer_horizon_s >= ahead - stop
        if (ahead <= stop or steer) and self.get(MODE) in self.ADJUST_MODES:
            alt = self.adjusted(free, vx, wz, length)
            if alt is not None:
                self.set(CMD_VELOCITY, (vx, vy, alt))
                self.set(AVOID_STAGE, ADJUST)
                self.feedback_message = f"obstacle by the path: arc adjusted by {alt - wz:+.2f} rad/s"
                return Status.SUCCESS
        safe = safe_speed(ahead - radius, a.reaction_s, a.brake_decel_mps2, a.danger_m)
        if ahead <= stop:
            left, right = free.nearest(0.05, 1.0), free.nearest(-1.0, -0.05)
            self.escalation.start(self.get(CLOCK, 0.0), 1.0 if left >= right else -1.0)
            return self._escalate()
        if steer:
            best = free.best_heading(0.0, slow)
            turn = self.escalation.side if best is None else (1.0 if best >= 0 else -1.0)
            scale = max(0.2, min(1.0, (ahead - stop) / max(slow - stop, 1e-6)))
            yaw = 0.9 * turn if best is None else float(np.clip(2.0 * best, -1.0, 1.0))
            self.set(CMD_VELOCITY, (min(vx * scale, safe), 0.0, yaw))
            self.set(MODE, "avoiding")
            self.set(AVOID_STAGE, STEER)
            self.feedback_message = f"obstacle {ahead - radius:.2f} m ahead: slowing, turning " \
                                    f"{'left' if yaw > 0 else 'right'}"
            return Status.SUCCESS
        if vx > safe:
            self.set(CMD_VELOCITY, (safe, vy, wz))
            self.set(AVOID_STAGE, SLOW)
            self.feedback_message = f"obstacle {ahead - radius:.2f} m ahead: {safe:.2f} m/s, to stop in time"
            return Status.SUCCESS
        self.set(AVOID_STAGE, CLEAR)
        return Status.SUCCESS

    def _out_of_view(self, free) -> np.ndarray:
        """Remembered obstacle points the camera cannot see now (beside the robot or below its view); what is in
        view is judged by the current depth image, so people who walked away leave no trail."""
        memory = self.get(OBSTACLE_MEMORY)
        if memory is None or len(memory) == 0:
            return np.zeros((0, 2))
        pts = memory.points_body(self.get(ROBOT_POSE))
        lo, hi = free.fov_rad
        bearing = np.arctan2(pts[:, 1], pts[:, 0])
        hidden = (bearing < lo + 0.05) | (bearing > hi - 0.05) | (np.hypot(pts[:, 0], pts[:, 1]) < free.blind_m)
        return pts[hidden]

    def _escalate(self) -> Status:
        cmd = self.escalation.step(self.get(CLOCK, 0.0))
        stage = self.escalation.stage
        self.set(AVOID_STAGE, stage)
        if cmd is None:  # the escalation is over: this tick's chosen command passes
            return Status.SUCCESS
        self.set(CMD_VELOCITY, cmd)
        self.set(MODE, "avoiding")
        self.feedback_message = f"avoiding: {stage.replace('_', ' ')}"
        return Status.SUCCESS
