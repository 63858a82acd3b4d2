"""The simulator: a scenario's world stepped in fixed ticks, yielding one FrameBundle per robot per tick.

Usage, the whole loop::

    sim = Simulator(load_scenario("square"))
    bundles = sim.reset()                       # t = 0
    while not sim.done:
        bundles = sim.step({"tracker": (0.2, 0.0, 0.1)})   # body velocity command for the next dt

The command given to ``step`` acts over the coming ``dt``; robots without one follow their scripted
``commands`` (or stand still). Everything is drawn from generators spawned from the scenario seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np

from perception.frames import (
    ActorTruth,
    CameraInfo,
    FrameBundle,
    ImuSample,
    LaserInfo,
    MarkerPose,
    Odometry,
    Truth,
)
from sim_fixtures.kinematics import HolonomicGeometry, HolonomicRobot, Imu, MarkerLocalizer
from sim_fixtures.kinematics import Odometry as OdometryIntegrator
from sim_fixtures.laser import SimLaser
from sim_fixtures.render import Light, Prim
from sim_fixtures.scenario import Actor, RobotSpec, Scenario
from sim_fixtures.sensors import THERMAL_RANGE_C, SceneTables, SimCamera, make_cameras, thermal_grey_levels
from sim_fixtures.textures import make_texture
from sim_fixtures.world import (
    Body,
    HumanBodyModel,
    ScriptedPath,
    build_world_materials,
    obstacle_penetration,
    wall_penetration,
)

Command = tuple[float, float, float]


def _pack_bgra(atlas: np.ndarray) -> np.ndarray:
    packed = np.full(atlas.shape[:-1] + (4,), 255, np.uint8)
    packed[..., :3] = atlas
    return packed.view(np.uint32).reshape(-1)


class SimActor:
    def __init__(self, name: str, spec: Actor, body: Body) -> None:
        self.name, self.spec, self.body = name, spec, body
        self.path = ScriptedPath(spec.waypoints_m, spec.speed_mps, spec.loop, spec.pause_s, spec.start_delay_s,
                                 spec.pause_turn_deg)
        self.state = self.path.state(0.0)
        self.t = 0.0

    def update(self, t: float) -> None:
        self.state = self.path.state(t)
        self.t = t

    def prims(self, offset_s: float = 0.0) -> list[Prim]:
        """The body's primitives now, or ``offset_s`` seconds later (a camera whose frame is taken then)."""
        t = self.t + offset_s
        x, y, heading, speed, travelled = self.state if offset_s == 0.0 else self.path.state(max(t, 0.0))
        return self.body.prims(x, y, heading, travelled, speed > 0, t)

    def truth(self) -> ActorTruth:
        x, y, heading, speed, _ = self.state
        return ActorTruth(self.body.kind, x, y, heading, speed)


class SimRobot:
    def __init__(self, spec: RobotSpec, body: Body, cameras: list[SimCamera], seed_seq: np.random.SeedSequence):
        rng_drive, rng_imu, rng_marker = (np.random.default_rng(s) for s in seed_seq.spawn(3))
        self.spec, self.body, self.cameras = spec, body, cameras
        self.geom = HolonomicGeometry()
        self.drive = HolonomicRobot(spec.start_pose, self.geom, spec.noise, rng_drive)
        self.odometry = OdometryIntegrator(spec.start_pose, self.geom)
        self.imu = Imu(spec.noise, rng_imu)
        self.marker = MarkerLocalizer(spec.noise, rng_marker)
        self.encoder = np.zeros(3)
        self.imu_sample = (0.0, 0.0, 0.0)
        self.collisions: tuple[str, ...] = ()
        self.marker_fix: np.ndarray | None = None
        self.laser: SimLaser | None = None

    def scripted_command(self, t: float) -> Command:
        cmd: Command = (0.0, 0.0, 0.0)
        for step in self.spec.commands:
            if step[0] <= t + 1e-9:
                cmd = (step[1], step[2], step[3])
        return cmd


class Simulator:
    """``body_model``: people are drawn by :class:`sim_fixtures.world.HumanBodyModel` (tapered, bent legs, a coat,
    a bag, sway; its draws from their own generator, ``[seed, 2323]``) instead of cylinders under a box;
    ``time_offsets_s``: per robot, how much later than the tick its cameras take their frames (the people move
    meanwhile; the truth stays at the tick). Both default to the plain simulator, bit for bit."""

    def __init__(self, scenario: Scenario, render: bool = True, body_model: HumanBodyModel | None = None,
                 time_offsets_s: dict[str, float] | None = None) -> None:
        self.scenario, self.render_enabled = scenario, render
        self.time_offsets_s = dict(time_offsets_s or {})
        unknown = set(self.time_offsets_s) - {r.name for r in scenario.robots}
        if unknown:
            raise KeyError(f"time offsets for unknown robots {sorted(unknown)}")
        for name, v in self.time_offsets_s.items():
            if not math.isfinite(v):
                raise ValueError(f"time_offsets_s[{name!r}] must be finite, got {v!r}")
        self.dt = scenario.dt_s
        root = np.random.SeedSequence(scenario.seed)
        s_world, s_actors, s_robots, s_ticks, s_cams = root.spawn(5)
        rng_world = np.random.default_rng(s_world)
        world = scenario.world
        self.table, self.static_prims = build_world_materials(world, rng_world)
        rng_bodies = np.random.default_rng(s_actors)
        actor_specs = [("target", scenario.target)] + [
            (b.name or f"bystander{i}", b) for i, b in enumerate(scenario.bystanders)]
        model_rng = np.random.default_rng([int(scenario.seed), 2323]) if body_model is not None else None
        self.actors = [SimActor(name, spec, Body(spec.kind, i, self.table, rng_bodies, world.ambient_c, spec.color,
                                                 spec.height_m, name, body_model, model_rng))
                       for i, (name, spec) in enumerate(actor_specs)]
        light = Light(math.radians(world.lighting.light_azimuth_deg), math.radians(world.lighting.light_elevation_deg))
        room = tuple(world.size_m)
        cam_seeds = s_cams.spawn(len(scenario.robots))
        robot_seeds = s_robots.spawn(len(scenario.robots))
        self.robots: dict[str, SimRobot] = {}
        for j, rs in enumerate(scenario.robots):
            body = Body("robot", len(self.actors) + j, self.table, rng_bodies, world.ambient_c, None, name=rs.name)
            rng_cam = np.random.default_rng(cam_seeds[j])
            cams = [c for kind in rs.sensors if kind in rs.cameras
                    for c in make_cameras(kind, rs.cameras[kind], room, world.wall_height_m, light, rng_cam)]
            self.robots[rs.name] = SimRobot(rs, body, cams, robot_seeds[j])
            if rs.laser is not None:  # its own generator (a 4th child of the robot's seed): other draws unchanged
                rng_laser = np.random.default_rng(robot_seeds[j].spawn(1)[0])
                self.robots[rs.name].laser = SimLaser(rs.laser, room, world.wall_height_m, rng_laser)
        self.tables = self._tables(rng_world)
        self.rng_ticks = np.random.default_rng(s_ticks)
        lighting = world.lighting
        self._gain_phase = rng_world.uniform(0, 2 * np.pi, 2)
        self._brightness, self._variation = lighting.brightness, lighting.variation
        self.tick, self.t = -1, 0.0

    # -- set-up -----------------------------------------------------------------------------------------------
    def _tables(self, rng: np.random.Generator) -> SceneTables:
        t = self.table
        atlas = np.stack([make_texture(m.texture, rng, m.rgb) for m in t.materials])
        grey = atlas.astype(np.float32).mean(axis=3)
        mean = grey.reshape(len(t.materials), -1).mean(axis=1)[:, None, None]
        detail = np.clip((grey - mean) / (mean + 1e-3) * 4.0, -1.0, 1.0)  # texture contrast, -1..1
        temps = np.array([m.temperature_c for m in t.materials], dtype=np.float32)[:, None, None]
        amps = np.array([m.thermal_texture_c for m in t.materials], dtype=np.float32)[:, None, None]
        surface_c = temps + amps * detail
        thermal = thermal_grey_levels(surface_c, THERMAL_RANGE_C)
        ranges = [(a.name, a.body.kind, *a.body.id_range) for a in self.actors]
        ranges += [(name, "robot", *r.body.id_range) for name, r in self.robots.items()]
        other_ranges = {tuple(c.info.temp_range_c) for r in self.robots.values() for c in r.cameras
                        if c.info.temp_range_c is not None and tuple(c.info.temp_range_c) != THERMAL_RANGE_C}
        return SceneTables(
            mat_of_obj=np.array(t.obj_material, dtype=np.int16),
            temp_of_obj=np.array([t.materials[m].temperature_c for m in t.obj_material], dtype=np.float32),
            atlas=_pack_bgra(atlas), thermal_atlas=np.rint(thermal).astype(np.uint8).reshape(-1),
            actor_ranges=ranges,
            thermal_by_range={rng: np.rint(thermal_grey_levels(surface_c, rng)).astype(np.uint8).reshape(-1)
                              for rng in sorted(other_ranges)},
        )

    def camera_infos(self) -> dict[str, dict[str, CameraInfo]]:
        return {name: {c.info.name: c.info for c in r.cameras} for name, r in self.robots.items()}

    def laser_infos(self) -> dict[str, dict[str, LaserInfo]]:
        """Robot name -> laser name -> LaserInfo, for the robots that carry a laser."""
        return {name: {r.laser.info.name: r.laser.info} for name, r in self.robots.items() if r.laser is not None}

    @property
    def done(self) -> bool:
        return self.tick + 1 >= self.scenario.n_ticks

    # -- stepping ---------------------------------------------------------------------------------------------
    def reset(self) -> dict[str, FrameBundle]:
        """Observation at t = 0 (call once, before ``step``)."""
        if self.tick >= 0:
            raise RuntimeError("reset() starts a simulator once; build a new Simulator to start again")
        self.tick, self.t = 0, 0.0
        for r in self.robots.values():
            r.marker_fix = r.marker.measure(0.0, r.drive.pose)
        return self._observe()

    def step(self, commands: dict[str, Command] | None = None) -> dict[str, FrameBundle]:
        if self.tick < 0:
            return self.reset()
        commands = commands or {}
        unknown = set(commands) - set(self.robots)
        if unknown:
            raise KeyError(f"commands for unknown robots {sorted(unknown)}; robots: {sorted(self.robots)}")
        dt = self.dt
        t_prev = self.t
        self.tick += 1
        self.t = self.tick * dt
        for a in self.actors:
            a.update(self.t)
        for name, r in self.robots.items():
            cmd = commands.get(name)
            if cmd is None:
                cmd = r.scripted_command(t_prev)
            theta_prev, v_prev = float(r.drive.pose[2]), r.drive.velocity_body.copy()
            res = r.drive.step(np.asarray(cmd, dtype=float), dt)
            before = self._contacts(name, r, r.drive.pose)
            after = self._contacts(name, r, res.next_pose)
            # a move is refused if it makes a new contact or pushes deeper into one; backing out is allowed
            blocked = any(depth > before.get(what, 0.0) + 1e-9 for what, depth in after.items())
            r.drive.commit(res.next_pose, blocked=blocked)
            r.collisions = tuple((before or after) if blocked else after)
            r.encoder = res.encoder_wheel_speeds
            r.odometry.update(res.encoder_wheel_speeds, dt)
            r.imu_sample = r.imu.measure(theta_prev, v_prev, float(r.drive.pose[2]), r.drive.velocity_body, dt)
            r.marker_fix = r.marker.measure(self.t, r.drive.pose)
        return self._observe()

    def render_view(self, robot_poses: dict[str, tuple[float, float, float]],
                    actor_states: dict[str, tuple[float, float, float, bool, float]] | None = None,
                    t: float = 0.0, yaw_rates: dict[str, float] | None = None) -> dict[str, FrameBundle]:
        """A still view with robots and actors placed by hand (datasets, calibration views).

        ``actor_states`` maps an actor name to (x, y, heading, moving, distance travelled: the gait
        phase). Time only sets the exposure; odometry and the other sensors are not advanced, so do
        not mix this with ``step``.
        """
        self.t = t
        for name, pose in robot_poses.items():
            self.robots[name].drive.pose = np.array(pose, dtype=float)
            self.robots[name].drive.velocity_body = np.array([0.0, 0.0, (yaw_rates or {}).get(name, 0.0)])
        by_name = {a.name: a for a in self.actors}
        for name, (x, y, heading, moving, travelled) in (actor_states or {}).items():
            by_name[name].state = (x, y, heading, 0.5 if moving else 0.0, travelled)
        for r in self.robots.values():
            r.marker_fix = None
        return self._observe()

    def _contacts(self, name: str, robot: SimRobot, pose) -> dict[str, float]:
        """Everything the robot's footprint overlaps at ``pose``, with the overlap depth in metres."""
        x, y = float(pose[0]), float(pose[1])
        rad = robot.spec.radius_m
        found: dict[str, float] = {}
        depth = wall_penetration(x, y, rad, self.scenario.world.size_m)
        if depth > 0:
            found["wall"] = depth
        for i, ob in enumerate(self.scenario.world.obstacles):
            depth = obstacle_penetration(x, y, rad, ob)
            if depth > 0:
                found[f"obstacle:{ob.name or i}"] = depth
        for a in self.actors:
            depth = rad + a.body.radius - math.hypot(x - a.state[0], y - a.state[1])
            if depth > 0:
                found[a.name] = depth
        for other, o in self.robots.items():
            depth = rad + o.spec.radius_m - math.hypot(x - o.drive.pose[0], y - o.drive.pose[1])
            if other != name and depth > 0:
                found[f"robot:{other}"] = depth
        return found

    def _gain(self) -> float:
        t, (p1, p2) = self.t, self._gain_phase
        wave = 0.6 * math.sin(2 * math.pi * t / 17.0 + p1) + 0.4 * math.sin(2 * math.pi * t / 5.3 + p2)
        return self._brightness * (1.0 + self._variation * wave)

    def scene_prims(self, offset_s: float = 0.0) -> list[Prim]:
        prims = list(self.static_prims)
        for a in self.actors:
            prims.extend(a.prims(offset_s))
        for r in self.robots.values():
            x, y, th = r.drive.pose
            prims.extend(r.body.prims(float(x), float(y), float(th)))
        return prims

    def _observe(self) -> dict[str, FrameBundle]:
        actors = {a.name: a.truth() for a in self.actors}
        for name, r in self.robots.items():
            x, y, th = (float(v) for v in r.drive.pose)
            v = r.drive.velocity_body
            actors[name] = ActorTruth("robot", x, y, th, float(math.hypot(v[0], v[1])))
        lasers = any(r.laser is not None for r in self.robots.values())
        all_prims = self.scene_prims() if self.render_enabled or lasers else []
        gain = self._gain()
        out = {}
        for name, r in self.robots.items():
            pose = tuple(float(v) for v in r.drive.pose)
            images, boxes, depth, scans = {}, {}, None, {}
            own = set(range(*r.body.id_range))
            offset = self.time_offsets_s.get(name, 0.0)
            seen = all_prims if offset == 0.0 or not self.render_enabled else self.scene_prims(offset)
            prims = [p for p in seen if p.obj not in own]
            if r.laser is not None:  # scans come with or without rendering: they are cheap
                scan = r.laser.scan(prims, pose, self.t)
                if scan is not None:
                    scans[r.laser.info.name] = scan
            if self.render_enabled:
                yaw_rate = float(r.drive.velocity_body[2])
                for cam in r.cameras:
                    pick = int(self.rng_ticks.integers(0, 1 << 30)) % len(cam.noise)
                    img, d, bx = cam.render(prims, pose, self.tables, gain, yaw_rate, pick)
                    images[cam.info.name] = img
                    boxes[cam.info.name] = bx
                    if d is not None:
                        depth = d
            odo = r.odometry
            fix = r.marker_fix
            out[name] = FrameBundle(
                t=self.t, tick=self.tick, robot=name, images=images, depth=depth,
                odometry=Odometry(float(odo.pose[0]), float(odo.pose[1]), float(odo.pose[2]),
                                  float(odo.velocity_body[0]), float(odo.velocity_body[1]),
                                  float(odo.velocity_body[2]), tuple(float(w) for w in r.encoder)),
                imu=ImuSample(*(float(v) for v in r.imu_sample)),
                marker=None if fix is None else MarkerPose(float(fix[0]), float(fix[1]), float(fix[2])),
                truth=Truth(pose, {k: v for k, v in actors.items() if k != name}, boxes, r.collisions),
                scans=scans,
            )
        return out


def run_stream(scenario: Scenario, controller: Callable[[dict[str, FrameBundle]], dict[str, Command]] | None = None,
               max_ticks: int | None = None, render: bool = True) -> Iterator[dict[str, FrameBundle]]:
    """Yield every tick's bundles; ``controller`` maps the last bundles to the next commands."""
    sim = Simulator(scenario, render=render)
    bundles = sim.reset()
    yield bundles
    n = scenario.n_ticks if max_ticks is None else min(max_ticks, scenario.n_ticks)
    for _ in range(n - 1):
        bundles = sim.step(controller(bundles) if controller else None)
        yield bundles
