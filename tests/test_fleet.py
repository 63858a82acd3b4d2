"""The fleet: bearing triangulation and its covariance, fusion of shared observations, assignment, the fleet
behaviours in the mission tree over the in-process bus, a frozen peer dropping out within its lease, and
whole-scenario outcomes (a robot without sight goes where the fleet says; the TMF pair in the tree)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.config import ConfigError, load_mission_config, mission_config
from app.fleet_link import to_message, to_observation
from app.mission import run_mission
from app.transport.inprocess import InProcessBus, InProcessTransport
from app.transport.messages import decode
from perception.fleet_fusion import FleetFusion, Observation, intersect_bearings
from perception.triangulation import Ray
from sim_fixtures.scenario import load_scenario


def bearing_ray(origin_xy, target_xy, z=0.5) -> Ray:
    d = np.array([target_xy[0] - origin_xy[0], target_xy[1] - origin_xy[1], -0.2])
    return Ray(np.array([origin_xy[0], origin_xy[1], z]), d)


# ---------------------------------------------------------------- geometry and fusion


@settings(max_examples=60, deadline=None)
@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(0.5, 4.0), st.floats(0.0, 2 * math.pi),
       st.floats(0.4, 2.7))
def test_two_exact_bearings_meet_at_the_target(tx, ty, r, a, spread):
    target = (tx, ty)
    o1 = (tx + r * math.cos(a), ty + r * math.sin(a))
    o2 = (tx + r * math.cos(a + spread), ty + r * math.sin(a + spread))
    hit = intersect_bearings(bearing_ray(o1, target), bearing_ray(o2, target), math.radians(1.0))
    assert hit is not None
    np.testing.assert_allclose(hit[0], target, atol=1e-6)
    assert np.all(np.linalg.eigvalsh(hit[1]) > 0)


def test_bearing_covariance_matches_monte_carlo():
    rng = np.random.default_rng(3)
    target, o1, o2 = (2.0, 3.0), (0.0, 0.0), (4.0, 0.5)
    sigma = math.radians(1.5)
    _, cov = intersect_bearings(bearing_ray(o1, target), bearing_ray(o2, target), sigma)
    pts = []
    for _ in range(3000):
        rays = []
        for o in (o1, o2):
            base = math.atan2(target[1] - o[1], target[0] - o[0]) + rng.normal(0, sigma)
            rays.append(Ray(np.array([o[0], o[1], 0.0]), np.array([math.cos(base), math.sin(base), 0.0])))
        hit = intersect_bearings(rays[0], rays[1], sigma, max_gap_m=1.0)
        pts.append(hit[0])
    emp = np.cov(np.array(pts).T)
    np.testing.assert_allclose(np.sqrt(np.diag(emp)), np.sqrt(np.diag(cov)), rtol=0.12)


def test_parallel_bearings_give_nothing():
    assert intersect_bearings(bearing_ray((0, 0), (5, 0)), bearing_ray((0, 1), (5, 1)), 0.02) is None


def test_fusion_uses_fresh_estimates_and_ray_pairs_and_assigns_the_closest_robot():
    ff = FleetFusion(max_age_s=0.5)
    target = np.array([3.0, 2.0])
    obs = [
        Observation("a", 10.0, "depth_image", target + [0.05, 0.0], np.eye(2) * 0.01,
                    bearing_ray((0.0, 2.0), target), np.array([0.0, 2.0, 0.0])),
        Observation("b", 10.0, "bearing", None, None, bearing_ray((3.0, 0.0), target),
                    np.array([3.0, 0.0, 1.5])),
        Observation("c", 8.0, "depth_image", target + [3.0, 3.0], np.eye(2) * 0.01, None,
                    np.array([9.0, 9.0, 0.0])),
    ]
    fused = ff.fuse(obs, now=10.1)
    assert set(fused.sources) == {"a", "a+b"}  # c is stale
    assert np.linalg.norm(fused.xy - target) < 0.05
    assert np.all(np.linalg.eigvalsh(fused.cov) > 0)
    poses = {o.robot: o.pose[:2] for o in obs}
    assert ff.assign(poses, {"target": fused.xy}) == {"target": "b"}  # b is 2.0 m away, a 3.0 m
    # a claim held by the farther robot survives a small difference, not a large one
    assert ff.assign({"a": np.array([0.0, 2.0]), "b": np.array([3.0, 0.0])}, {"target": target},
                     claims={"a": "target"}) == {"target": "b"}  # 3.0 against 2.0 m
    assert ff.assign({"a": np.array([0.0, 2.0]), "b": np.array([3.0, -0.6])}, {"target": target},
                     claims={"a": "target"}) == {"target": "a"}  # 3.0 against 2.6 m: under the 0.5 m penalty


def test_observations_survive_the_wire():
    ray = bearing_ray((1.0, 2.0), (3.0, 3.0))
    obs = Observation("omni_ir", 5.0, "bearing", None, None, ray, np.array([1.0, 2.0, 0.3]), "target")
    back = to_observation(decode(to_message(obs).encode(), now=5.0))
    assert back.robot == "omni_ir" and back.xy is None and back.claim == "target"
    np.testing.assert_allclose(back.ray.direction, ray.direction)
    np.testing.assert_allclose(back.pose, obs.pose)


# ---------------------------------------------------------------- config


def test_per_robot_tables_override_the_shared_settings_and_are_checked():
    cfg = mission_config({"follow": {"standoff_m": 2.0},
                          "robots": {"b": {"camera": "omni", "ranging": {"source": "bearing"}}}})
    assert cfg.for_robot("a").camera == "left" and cfg.for_robot("b").camera == "omni"
    assert cfg.for_robot("b").follow.standoff_m == 2.0 and cfg.for_robot("b").ranging.source == "bearing"
    with pytest.raises(ConfigError) as info:
        mission_config({"robots": {"b": {"ranging": {"source": "sonar"}}, "c": {"camra": "x"}},
                        "fleet": {"transport": "pigeon"}})
    text = "\n".join(info.value.problems)
    assert "robots.b.ranging.source: unknown source 'sonar'" in text
    assert "robots.c.camra: unknown key (did you mean 'camera'?)" in text
    assert "fleet.transport: unknown transport 'pigeon'" in text


def test_a_robot_named_in_the_config_but_not_in_the_scenario_is_refused():
    scenario = load_scenario("fleet_relay")
    config = load_mission_config(None, {**scenario.mission, "robots": {"nobody": {"camera": "left"}}})
    with pytest.raises(ConfigError, match="no robot 'nobody'"):
        run_mission(scenario, config, max_ticks=1)


# ---------------------------------------------------------------- in the tree


class FreezeAfter:
    """A robot's transport that stops publishing at ``t_freeze`` (a frozen peer: no goodbye, just silence)."""

    def __init__(self, inner: InProcessTransport, t_freeze: float) -> None:
        self.inner, self.t_freeze = inner, t_freeze
        self.robot, self.stats, self.clock = inner.robot, inner.stats, inner.clock

    def publish(self, msg) -> None:
        if self.clock() < self.t_freeze:
            self.inner.publish(msg)

    def poll(self):
        return self.inner.poll()

    def peers_alive(self, now=None):
        return self.inner.peers_alive(now)

    def close(self) -> None:
        self.inner.close()


def test_a_frozen_peer_drops_out_of_the_fusion_within_its_lease():
    scenario = load_scenario("fleet_relay")
    config = load_mission_config(None, scenario.mission)
    bus, freeze_t, lease = InProcessBus(), 3.0, config.fleet.lease_s

    def factory(robot, clock):
        t = InProcessTransport(robot, bus, clock=clock, lease_s=lease)
        return FreezeAfter(t, freeze_t) if robot == "scout" else t

    lines = []
    run_mission(scenario, config, max_ticks=90, transport_factory=factory,
                on_tick=lambda by_robot, bundles: lines.append(by_robot["chaser"]))
    before = [ln for ln in lines if 1.0 < ln["t"] < freeze_t]
    after = [ln for ln in lines if ln["t"] > freeze_t + lease + 0.1]
    assert before and after
    assert all(ln["fleet_peers"] == ["scout"] for ln in before)
    assert any("scout" in (ln["fleet_sources"] or {}) for ln in before)
    assert all(ln["fleet_peers"] == [] for ln in after)
    assert all("scout" not in (ln["fleet_sources"] or {}) for ln in after)


@pytest.mark.slow
def test_a_robot_without_sight_goes_where_the_fleet_says_and_locks_on():
    """Outcome: with the fleet the chaser (its back to the person) turns, drives and locks on with its own
    camera; without the fleet it never sees the person."""
    scenario = load_scenario("fleet_relay")
    config = load_mission_config(None, scenario.mission)
    with_fleet = run_mission(scenario, config, max_ticks=180)["robots"]["chaser"]
    assert with_fleet["fleet"]["following_fleet_s"] > 0.5
    assert with_fleet["estimate_coverage"] > 0.6  # its own lock, from its own camera
    assert with_fleet["modes_s"].get("approaching", 0.0) + with_fleet["modes_s"].get("tracking", 0.0) > 4.0
    assert with_fleet["rmse_m"] < 0.25 and with_fleet["collisions"] == 0
    assert with_fleet["fleet"]["final_assignment"] == {"target": "chaser"}  # the closer robot goes
    alone = load_mission_config(None, {**scenario.mission, "fleet": {"enabled": False}})
    without = run_mission(scenario, alone, max_ticks=180)["robots"]["chaser"]
    assert without["estimate_coverage"] == 0.0 and "fleet" not in without


@pytest.mark.slow
def test_tmf_pair_in_the_tree_fused_estimate_beats_the_stereo_robot_alone_and_both_agree():
    scenario = load_scenario("tmf_two_robots")
    config = load_mission_config(None, scenario.mission)
    lines = []
    out = run_mission(scenario, config, max_ticks=120, on_tick=lambda by_robot, b: lines.append(dict(by_robot)))
    stereo, omni = out["robots"]["stereo_ir"], out["robots"]["omni_ir"]
    assert omni["estimate_coverage"] == 0.0  # a bearing alone gives the O-D robot no position of its own
    assert omni["fleet"]["coverage"] > 0.9 and omni["modes_s"].get("following_fleet", 0) > 10.0
    assert stereo["fleet"]["rmse_m"] < stereo["rmse_m"]
    assert stereo["fleet"]["rmse_m"] < 0.05
    nees = stereo["fleet"]["nees"]["mean"]
    assert 0.5 < nees < 4.0  # the fused covariance is roughly honest (the own filter's is not: ticks correlate)
    # from the third tick, once each robot has the other's first message (before it the two cannot share a claim);
    # apart after that only while the person walks, each robot fusing its own newest view with the peer's older one
    agree = [abs(np.subtract(t["stereo_ir"]["fleet_est"], t["omni_ir"]["fleet_est"])).max() < 0.03
             and t["stereo_ir"]["fleet_assignment"] == t["omni_ir"]["fleet_assignment"]
             for t in lines[2:] if t["stereo_ir"]["fleet_est"] and t["omni_ir"]["fleet_est"]]
    assert len(agree) > 100 and np.mean(agree) > 0.95  # 113 of 118 ticks


def test_tree_command_shows_the_fleet_branch_only_for_a_fleet():
    from app.tree_command import configured_tree

    names = [n.name for n in configured_tree(fleet=True).iterate()]
    assert {"Fleet", "ShareObservation", "GatherFleet", "FuseFleet"} <= set(names)
    assert names.index("FuseFleet") < names.index("Follow")  # fused before the robot decides
    assert "Fleet" not in [n.name for n in configured_tree().iterate()]
