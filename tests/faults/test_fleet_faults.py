"""Fleet faults (issue 22): what a robot does when a peer, or someone posing as one, sends what decodes but must
not be believed, floods it, or when a robot's transport cannot open. Each test names its fault and asserts the
outcome: a rejection counted by reason with the loop alive, or a one-line error with exit status 2.

Most run on the in-process bus (the same receive path as zenoh: ``app.transport.Inbox``); the forgery on our
own key and the port in use need zenoh itself, on loopback."""

from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from app.fleet_link import FleetLink, RejectionNotice
from app.transport import DEFAULT_PEER_QUEUE_LEN, TransportError, TransportStats
from app.transport.inprocess import InProcessBus, InProcessTransport
from app.transport.messages import EstimateMessage, Limits
from perception.fleet_fusion import FleetFusion, Observation
from tests import net
from tests.net import free_port

ROOT = Path(__file__).resolve().parents[2]
NOW = 1000.0
COV = [[0.04, 0.0], [0.0, 0.04]]


class Clock:
    def __init__(self, t: float = NOW) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def msg(robot: str, t: float = NOW, mean=(2.0, 3.0), cov=COV, pose=(1.0, 1.0, 0.0)) -> EstimateMessage:
    return EstimateMessage(robot=robot, t=t, sensor="depth_image", mean=mean, cov=cov, pose=pose)


def raw(robot: str, t: float = NOW, **fields) -> bytes:
    """A message as a peer could put it on the wire, unchecked (EstimateMessage would refuse some of these)."""
    body = {"version": 2, "robot": robot, "t": t, "sensor": "depth_image", "target": "target", "mean": [2.0, 3.0],
            "cov": COV, "pose": [1.0, 1.0, 0.0], **fields}
    return json.dumps(body).encode()


def pair(**kw):
    bus, clock = InProcessBus(), Clock()
    return bus, clock, InProcessTransport("a", bus, clock, **kw), InProcessTransport("b", bus, clock)


def wait_for(cond, timeout: float = 5.0) -> bool:
    return net.wait_for(cond, timeout)


# ---------------------------------------------------------------- 1. a finite but absurd estimate


def test_fault_absurd_peer_estimate_is_rejected_out_of_bounds():
    bus, _, a, b = pair()
    bus.inject("a", raw("b", mean=[1e300, -1e300]), "b")  # finite, normal covariance: passed validation before
    b.publish(msg("b"))
    assert a.poll() == [msg("b")]
    assert dict(a.stats.rejected) == {"out_of_bounds": 1} and a.stats.received == 1


@pytest.mark.parametrize(("fields", "reason"), [
    ({"cov": [[1e-9, 0.0], [0.0, 1e-9]]}, "cov_bounds"),  # a claim of certainty to 0.03 mm would outweigh all
    ({"cov": [[1e5, 0.0], [0.0, 0.04]]}, "cov_bounds"),  # 316 m of standard deviation
    ({"cov": [[0.04, 0.01], [0.0, 0.04]]}, "covariance"),  # not symmetric
    ({"cov": [[0.04, 0.05], [0.05, 0.04]]}, "covariance"),  # not positive definite
    ({"pose": [0.0, 1e200, 0.0]}, "out_of_bounds"),
    ({"ray": {"origin": [1e9, 0.0, 0.5], "direction": [1.0, 0.0, 0.0]}}, "out_of_bounds"),
])
def test_fault_implausible_covariance_pose_or_ray_is_rejected_by_reason(fields, reason):
    bus, _, a, _ = pair()
    bus.inject("a", raw("b", **fields), "b")
    assert a.poll() == [] and dict(a.stats.rejected) == {reason: 1}


def test_fault_absurd_estimate_beyond_the_configured_bound_is_rejected_whoever_built_the_transport():
    """``fleet.max_position_m`` reaches the transport's receive path (``configure``), and a transport that does
    not take it (here a bare double) is held to it by the fleet link itself."""
    bus, clock, a, b = pair()
    link = FleetLink(a, clock, max_age_s=0.5, limits=Limits(max_position_m=20.0))
    b.publish(msg("b", mean=(50.0, 3.0)))
    b.publish(msg("b", mean=(5.0, 3.0)))
    assert [o.xy.tolist() for o in link.poll()] == [[5.0, 3.0]]
    assert dict(a.stats.rejected) == {"out_of_bounds": 1}

    class Bare:  # a transport with no configure: only poll and stats
        robot, stats = "a", TransportStats()

        def poll(self):
            return [msg("b", mean=(50.0, 3.0)), msg("b", t=NOW - 1.0), msg("b")]

    bare = Bare()
    assert [o.t for o in FleetLink(bare, clock, max_age_s=0.5, limits=Limits(max_position_m=20.0)).poll()] == [NOW]
    assert dict(bare.stats.rejected) == {"out_of_bounds": 1, "stale": 1}


def test_fault_fusion_output_stays_finite_for_extreme_accepted_input_and_skips_absurd_own_input():
    """What passes the limits (1 km away, 1 mm or 100 m of standard deviation) fuses to finite numbers, tick
    after tick as the learnt accuracies move; an absurd own observation (never on the wire) is left out."""
    ff = FleetFusion(max_age_s=0.5)
    for k in range(20):
        t = NOW + k * 0.1
        obs = [Observation("a", t, "depth_image", np.array([1000.0, -1000.0]), np.eye(2) * 1e4, None,
                           np.array([0.0, 0.0, 0.0])),
               Observation("b", t, "depth_image", np.array([-1000.0, 1000.0]), np.eye(2) * 1e-6, None,
                           np.array([1.0, 0.0, 0.0])),
               Observation("c", t, "depth_image", np.array([1e300, -1e300]), np.eye(2) * 0.04),
               Observation("d", t, "depth_image", np.array([math.nan, 0.0]), np.eye(2) * 0.04)]
        fused = ff.fuse(obs, now=t)
        assert fused is not None and set(fused.sources) == {"a", "b"}
        assert np.all(np.isfinite(fused.xy)) and np.all(np.isfinite(fused.cov))
        assert np.all(np.abs(fused.xy) <= 1000.0 + 1e-6)
        robots = {o.robot: o.pose[:2] for o in obs if o.pose is not None}
        assert ff.assign(robots, {"target": fused.xy}) == {}  # 1.4 km away: beyond the gate, nobody is sent
    assert ff.fuse([obs[2], obs[3]], now=t) is None


# ---------------------------------------------------------------- 2. and 5. forgeries


def test_fault_forged_own_id_is_counted_as_forged_own():
    bus, _, a, _ = pair()
    bus.inject("a", msg("a").encode(), "b")  # our id, from someone else's channel
    bus.inject("a", msg("a").encode(), "a")  # on our own key
    bus.inject("a", b"\xffgarbage", "a")  # whatever arrives on our own key is forged, readable or not
    assert a.poll() == [] and dict(a.stats.rejected) == {"forged_own": 3}


def test_fault_forged_other_robot_identity_is_counted_as_robot_mismatch():
    bus, _, a, _ = pair()
    bus.inject("a", msg("c").encode(), "b")  # b speaking for c
    assert a.poll() == [] and dict(a.stats.rejected) == {"robot_mismatch": 1}


@pytest.fixture
def zenoh_pair():
    for a, b, _ in net.zenoh_pair_of():
        yield a, b


def test_fault_forged_message_on_own_zenoh_key_is_counted_not_silently_dropped(zenoh_pair):
    """Before: anything on ``fleet/a/estimate`` was dropped uncounted at ``a`` (its own puts came back there).
    Now a's own puts go to remote sessions only, so a put on a's key from elsewhere is a forgery, counted."""
    a, b = zenoh_pair
    a.publish(msg("a", t=time.time()))  # a's own publication: not a rejection
    b.publish_raw(msg("a", t=time.time()).encode(), as_robot="a")  # b on a's key, in a's name
    b.publish_raw(msg("c", t=time.time()).encode())  # b on its own key, in c's name
    b.publish(msg("b", t=time.time()))
    got: list[EstimateMessage] = []
    assert wait_for(lambda: (got.extend(a.poll()), a.stats.rejected_total == 2 and got)[1])
    assert [m.robot for m in got] == ["b"]
    assert dict(a.stats.rejected) == {"forged_own": 1, "robot_mismatch": 1}


# ---------------------------------------------------------------- 5. flood, replay, the future


def test_fault_flooding_peer_is_bounded_counted_and_does_not_push_others_out():
    bus, clock = InProcessBus(), Clock()
    a, b, c = (InProcessTransport(r, bus, clock) for r in ("a", "b", "c"))
    c.publish(msg("c"))  # an honest peer's one message, queued before the flood
    for i in range(20 * DEFAULT_PEER_QUEUE_LEN):
        b.publish(msg("b", mean=(2.0, 0.001 * i)))
    got = a.poll()
    assert [m.robot for m in got].count("c") == 1
    assert [m.robot for m in got].count("b") == DEFAULT_PEER_QUEUE_LEN  # the flooder's newest only
    assert got[-1].mean == (2.0, 0.001 * (20 * DEFAULT_PEER_QUEUE_LEN - 1))
    assert dict(a.stats.rejected) == {"flood": 19 * DEFAULT_PEER_QUEUE_LEN}


def test_fault_many_made_up_senders_fill_the_queue_and_are_counted_queue_full():
    bus, _, a, _ = pair(queue_len=32)
    for i in range(100):
        bus.inject("a", raw(f"ghost{i}"), f"ghost{i}")
    assert len(a.poll()) == 32 and dict(a.stats.rejected) == {"queue_full": 68}


def test_fault_replayed_older_message_is_rejected_as_replay():
    bus, clock, a, b = pair()
    old = msg("b", t=NOW - 0.3).encode()
    b.publish(msg("b"))
    assert len(a.poll()) == 1
    bus.inject("a", old, "b")  # recorded earlier, sent again: within max_age_s but older than the last seen
    bus.inject("a", msg("b").encode(), "b")  # an identical stamp is a harmless resend
    assert [m.t for m in a.poll()] == [NOW] and dict(a.stats.rejected) == {"replay": 1}


def test_fault_message_older_than_fleet_max_age_is_rejected_as_stale():
    """``fleet.max_age_s`` (0.5 s here) reaches a transport built with the default 2 s."""
    bus, clock, a, b = pair()
    link = FleetLink(a, clock, max_age_s=0.5)
    bus.inject("a", msg("b", t=NOW - 1.0).encode(), "b")
    bus.inject("a", msg("b", t=NOW - 0.2).encode(), "b")
    assert [o.t for o in link.poll()] == [NOW - 0.2] and dict(a.stats.rejected) == {"stale": 1}


def test_fault_message_from_the_future_is_rejected_as_future():
    bus, _, a, _ = pair(max_future_s=0.5)
    bus.inject("a", msg("b", t=NOW + 5.0).encode(), "b")  # beyond now + the tolerance
    bus.inject("a", msg("b", t=NOW + 0.3).encode(), "b")  # clock skew within the tolerance
    assert [m.t for m in a.poll()] == [NOW + 0.3] and dict(a.stats.rejected) == {"future": 1}


# ---------------------------------------------------------------- all of them in a mission: loop alive, 3. shown


@pytest.fixture(scope="module")
def faulty_mission(tmp_path_factory):
    """``fleet_relay`` for 30 ticks while the chaser's inbox gets, every tick: an absurd estimate in the scout's
    name, a replay of an older one, one from the future, one too old for ``fleet.max_age_s``, a forgery of its
    own id and of a third robot's, and a flood of 300 from a made-up peer."""
    from app.config import load_mission_config
    from app.mission import run_mission
    from sim_fixtures.scenario import load_scenario

    scenario = load_scenario("fleet_relay")
    config = load_mission_config(None, scenario.mission)
    bus = InProcessBus()

    def factory(robot, clock):
        return InProcessTransport(robot, bus, clock=clock, lease_s=config.fleet.lease_s)

    def inject(name, bundle) -> None:
        if name != "chaser":
            return
        t = bundle.t
        for data, source in [(raw("scout", t, mean=[1e300, -1e300]), "scout"),
                             (raw("scout", t - 0.3), "scout"), (raw("scout", t + 5.0), "scout"),
                             (raw("scout", t - 1.0), "scout"), (raw("chaser", t), "scout"),
                             (raw("ghost", t), "scout"), *[(raw("mallory", t), "mallory")] * 300]:
            bus.inject("chaser", data, source)

    trace = tmp_path_factory.mktemp("fleet_faults") / "trace.jsonl"
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr):
        report = run_mission(scenario, config, max_ticks=30, trace=trace, transport_factory=factory,
                             before_tick=inject)
    lines = [json.loads(x) for x in trace.read_text().splitlines()]
    return report, lines, stderr.getvalue()


def test_fault_every_peer_fault_in_a_mission_is_counted_and_the_loop_lives(faulty_mission):
    report, lines, _ = faulty_mission
    chaser = report["robots"]["chaser"]
    assert report["ended"] == "completed" and chaser["ticks"] == 30
    rejected = chaser["counters"]["transport"]["rejected"]
    for reason in ("out_of_bounds", "future", "stale", "forged_own", "robot_mismatch", "flood"):
        assert rejected.get(reason, 0) >= 29, (reason, rejected)
    assert rejected.get("replay", 0) >= 20, rejected
    assert chaser["counters"]["transport"]["received"] > 0
    json.dumps(report, allow_nan=False)  # every number in the report is finite
    fused = [ln["fleet_est"] for ln in lines if ln["robot"] == "chaser" and ln["fleet_est"] is not None]
    assert fused and all(0.0 <= x <= 9.0 and 0.0 <= y <= 7.0 for x, y in fused)  # inside the room
    assert not any("mallory" in (ln["fleet_peers"] or []) for ln in lines)  # never alive: out of the table


def test_fault_rejections_reach_the_trace_and_the_console(faulty_mission):
    _, lines, stderr = faulty_mission
    chaser = [ln for ln in lines if ln["robot"] == "chaser"]
    counts = [ln["fleet_rejected"].get("out_of_bounds", 0) for ln in chaser]
    assert counts == sorted(counts) and counts[-1] >= 29  # a running count on every trace line
    assert all(ln["fleet_rejected"] == {} for ln in lines if ln["robot"] == "scout")
    notices = [x for x in stderr.splitlines() if x.startswith("fleet: messages rejected")]
    assert notices and len(notices) <= 3, stderr  # the first at once, the rest held back (a few s each)
    assert "chaser" in notices[0] and "out_of_bounds" in notices[0] and "scout" not in notices[0]


def test_fault_rejection_notice_is_rate_limited_and_names_counts_by_reason():
    class Link:
        stats = TransportStats()

    link, now, written = Link(), [0.0], []
    notice = RejectionNotice({"r1": link}, period_s=5.0, write=written.append, clock=lambda: now[0])
    assert notice.check() is None  # nothing rejected: nothing said
    link.stats.count("replay", 2)
    assert notice.check() == "fleet: messages rejected since the last notice: r1 2 (replay 2)"
    link.stats.count("flood", 10)
    now[0] = 4.0
    assert notice.check() is None  # within the period
    now[0] = 5.5
    link.stats.count("replay")
    assert notice.check() == "fleet: messages rejected since the last notice: r1 11 (flood 10, replay 1)"
    link.stats.count("future")
    assert notice.check(final=True).endswith("r1 1 (future 1)")
    assert len(written) == 3


# ---------------------------------------------------------------- 4. a transport that cannot open


def test_fault_failed_transport_open_closes_those_already_opened():
    from app.config import load_mission_config
    from app.mission import run_mission
    from sim_fixtures.scenario import load_scenario

    scenario = load_scenario("fleet_relay")
    config = load_mission_config(None, scenario.mission)
    bus, opened = InProcessBus(), []

    def factory(robot, clock):
        if opened:
            raise TransportError(f"transport for {robot!r} failed to open: address in use")
        opened.append(InProcessTransport(robot, bus, clock=clock))
        return opened[-1]

    with pytest.raises(TransportError, match="address in use"):
        run_mission(scenario, config, max_ticks=3, transport_factory=factory)
    assert opened and all(t._closed for t in opened) and bus.robots == set()


def test_fault_port_in_use_exits_2_with_one_line_error_instead_of_hanging():
    """Both robots of one process listening on one port: the second cannot bind. Before, the first robot's zenoh
    threads kept the process alive forever after the error."""
    pytest.importorskip("zenoh")
    cmd = [sys.executable, "-m", "app", "run", "tmf_two_robots", "--transport", "zenoh", "--listen",
           f"tcp/127.0.0.1:{free_port()}", "--max-ticks", "3", "--quiet"]
    try:
        done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail("the run hung after its transport failed to open")
    assert done.returncode == 2, done.stdout + done.stderr
    err = done.stderr.strip().splitlines()
    assert len(err) == 1 and "Address already in use" in err[0] and "omni_ir" in err[0], done.stderr


# ---------------------------------------------------------------- our own implausible view


def test_fault_own_over_tight_covariance_is_widened_and_absurd_own_parts_withheld_not_refused_by_peers():
    """A robot never sends what its peers would refuse: a covariance under ``min_std_m`` is widened to it (more
    cautious), an absurd estimate is left out and its pose still goes, so it stays in the fleet."""
    from app.fleet_link import sendable
    from perception.triangulation import Ray

    bus, clock, a, b = pair()
    link_b = FleetLink(b, clock, max_age_s=0.5, limits=Limits())
    tight = Observation("b", NOW, "depth_image", np.array([2.0, 3.0]), np.diag([1e-8, 1e-2]), None,
                        np.array([1.0, 1.0, 0.0]))
    absurd = Observation("b", NOW, "depth_image", np.array([1e300, 3.0]), np.eye(2) * 0.04,
                         Ray(np.array([1.0, 1.0, 0.5]), np.array([1.0, 0.0, 0.0])), np.array([1.0, 1.0, 0.0]))
    for obs in (tight, absurd):
        link_b.publish(link_b.sendable(obs))
    got = a.poll()
    assert not a.stats.rejected and len(got) == 2
    assert np.sqrt(np.linalg.eigvalsh(np.asarray(got[0].cov))).min() == pytest.approx(1e-3, rel=1e-2)
    assert got[1].mean is None and got[1].ray is not None and got[1].pose == (1.0, 1.0, 0.0)
    nothing = Observation("b", NOW, "depth_image", np.array([math.inf, 0.0]), np.eye(2), None, np.array([1e9, 0, 0]))
    assert sendable(nothing, Limits()) is None
