"""Ros2Node on loopback: a zenoh router in this process (as rmw_zenohd would be), client-mode nodes on both
key layouts, samples decoded with their attachments checked, bad samples dropped and counted, and the
liveliness tokens that ROS 2's graph tools read. Real zenoh and rosbags throughout; waits poll a deadline."""

from __future__ import annotations

import json
import math
import socket
import threading
import time

import numpy as np
import pytest

zenoh = pytest.importorskip("zenoh")
pytest.importorskip("rosbags")

from app.ros2 import types as rt  # noqa: E402
from app.ros2.keys import SENSOR_QOS, Attachment, Qos  # noqa: E402
from app.ros2.node import Ros2Error, Ros2Node  # noqa: E402

DEADLINE_S = 5.0


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _config(mode: str, **sections) -> zenoh.Config:
    return zenoh.Config.from_json5(json.dumps({"mode": mode, "scouting": {"multicast": {"enabled": False}},
                                               **sections}))


@pytest.fixture(scope="module")
def endpoint():
    """A zenoh router on a free 127.0.0.1 port for the module (retried: another process may take the port)."""
    for _ in range(5):
        ep = f"tcp/127.0.0.1:{_free_port()}"
        try:
            router = zenoh.open(_config("router", listen={"endpoints": [ep]}))
        except zenoh.ZError:
            continue
        yield ep
        router.close()
        return
    pytest.fail("no free port for the zenoh router")


@pytest.fixture
def raw(endpoint):
    """A plain zenoh client session: what a broken or foreign publisher puts on the wire."""
    session = zenoh.open(_config("client", connect={"endpoints": [endpoint]}))
    yield session
    session.close()


@pytest.fixture
def nodes(endpoint):
    made: list[Ros2Node] = []

    def make(**kw) -> Ros2Node:
        kw.setdefault("name", f"tt_test_{len(made)}")
        made.append(Ros2Node(endpoint, **kw))
        return made[-1]

    yield make
    for node in made:
        node.close()


def until(predicate, every=None, deadline_s: float = DEADLINE_S) -> bool:
    """Poll ``predicate`` (calling ``every`` first each round, e.g. to publish again) until true or the deadline."""
    end = time.monotonic() + deadline_s
    while time.monotonic() < end:
        if every is not None:
            every()
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


class Collect:
    """A thread-safe callback that keeps every Received."""

    def __init__(self) -> None:
        self.items: list = []
        self._lock = threading.Lock()

    def __call__(self, received) -> None:
        with self._lock:
            self.items.append(received)

    def snapshot(self) -> list:
        with self._lock:
            return list(self.items)


# -- data both ways


def test_rmw_zenoh_commands_and_odometry_with_attachments(nodes):
    tracker, driver = nodes(), nodes(name="base_driver")
    cmds, odoms = Collect(), Collect()
    driver.subscribe("/cmd_vel", rt.TWIST, cmds)
    odom_sub = tracker.subscribe("/odom", rt.ODOMETRY, odoms)
    cmd_pub = tracker.publisher("/cmd_vel", rt.TWIST)
    odom_pub = driver.publisher("/odom", rt.ODOMETRY)
    assert cmd_pub.key == f"0/cmd_vel/geometry_msgs::msg::dds_::Twist_/{rt.type_hash(rt.TWIST)}"
    assert odom_sub.key == "0/odom/*/*"
    t0 = time.time_ns()
    assert until(lambda: len(cmds.snapshot()) >= 20, lambda: cmd_pub.publish(rt.make_twist(0.25, -0.5)))
    assert until(lambda: odom_sub.received >= 3,
                 lambda: odom_pub.publish(rt.make_odometry(1.0, 2.0, 0.5, 0.2, 0.1, stamp=100.0)))
    t1 = time.time_ns()
    got = cmds.snapshot()
    assert {r.value for r in got} == {rt.Velocity(vx=0.25, vy=0.0, wz=-0.5)}
    seqs = [r.attachment.seq for r in got]
    assert seqs == list(range(seqs[0], seqs[0] + len(seqs)))  # consecutive once the route is up
    assert all(r.attachment.gid == cmd_pub.gid and len(cmd_pub.gid) == 16 for r in got)
    assert all(t0 <= r.attachment.timestamp_ns <= t1 for r in got)
    assert got[0].key == cmd_pub.key
    odom = odom_sub.latest().value
    assert (odom.x, odom.y, odom.vx, odom.wz, odom.stamp) == (1.0, 2.0, 0.2, 0.1, 100.0)
    assert odom.yaw == pytest.approx(0.5)
    assert odom_sub.latest().attachment.gid == odom_pub.gid != cmd_pub.gid
    report = tracker.report()
    assert report["published"]["/cmd_vel"] == cmd_pub.seq >= 20 and report["received"]["/odom"] >= 3
    assert tracker.drops() == {} and driver.drops() == {}


def test_bridge_layout_plain_cdr_under_a_namespace(nodes, raw):
    tracker = nodes(layout="bridge", namespace="bot1")
    driver = nodes(layout="bridge", namespace="bot1", name="base_driver")
    cmd_sub = driver.subscribe("/cmd_vel", rt.TWIST)
    pub = tracker.publisher("/cmd_vel", rt.TWIST)
    assert pub.key == cmd_sub.key == "bot1/cmd_vel"
    assert tracker.liveliness_keys == []  # the bridge declares the ROS side itself
    seen_raw = Collect()
    watcher = raw.declare_subscriber("bot1/cmd_vel", lambda s: seen_raw((s.payload.to_bytes(), s.attachment)))
    assert until(lambda: cmd_sub.received >= 3 and seen_raw.snapshot(),
                 lambda: pub.publish(rt.make_twist(0.1, 0.2)))
    assert cmd_sub.latest().value == rt.Velocity(0.1, 0.0, 0.2) and cmd_sub.latest().attachment is None
    watcher.undeclare()
    payload, attachment = seen_raw.snapshot()[-1]
    assert attachment is None and payload[:4] == b"\x00\x01\x00\x00" and len(payload) == 52


def test_camera_frames_and_intrinsics_over_the_wire(nodes):
    camera, tracker = nodes(name="camera_driver"), nodes()
    image_sub = tracker.subscribe("/camera/image_raw", rt.IMAGE, qos=SENSOR_QOS)
    jpeg_sub = tracker.subscribe("/camera/image_raw/compressed", rt.COMPRESSED_IMAGE, qos=SENSOR_QOS)
    info_sub = tracker.subscribe("/camera/camera_info", rt.CAMERA_INFO)
    rng = np.random.default_rng(3)
    frame = rng.integers(0, 256, (480, 640, 3), dtype=np.uint8)
    pubs = [(camera.publisher("/camera/image_raw", rt.IMAGE, SENSOR_QOS),
             rt.make_image(frame[:, :, ::-1], "rgb8", 7.0)),
            (camera.publisher("/camera/image_raw/compressed", rt.COMPRESSED_IMAGE, SENSOR_QOS),
             rt.make_compressed_image(np.full((48, 64, 3), 90, np.uint8), 7.0)),
            (camera.publisher("/camera/camera_info", rt.CAMERA_INFO),
             rt.make_camera_info(640, 480, [[600, 0, 320], [0, 600, 240], [0, 0, 1]], (0.01, 0, 0, 0, 0)))]
    subs = (image_sub, jpeg_sub, info_sub)
    assert until(lambda: all(s.received for s in subs), lambda: [p.publish(m) for p, m in pubs])
    np.testing.assert_array_equal(image_sub.latest().value.image, frame)
    assert image_sub.latest().value.stamp == 7.0
    assert np.abs(jpeg_sub.latest().value.image.astype(int) - 90).max() <= 2
    assert info_sub.latest().value.K[0, 0] == 600 and info_sub.latest().value.width == 640


# -- bad samples: dropped, counted, never raised


def test_bad_samples_are_dropped_and_counted_by_reason(nodes, raw):
    tracker = nodes()
    odom_sub = tracker.subscribe("/odom", rt.ODOMETRY)
    key = f"0/odom/nav_msgs::msg::dds_::Odometry_/{rt.type_hash(rt.ODOMETRY)}"
    gid = bytes(range(16))
    good = rt.encode(rt.ODOMETRY, rt.make_odometry(1, 2, 0.3, 0.1, 0.0, 5.0))
    seq = iter(range(1, 10_000))

    def put(k: str, payload: bytes, attachment: bytes | None = None) -> None:
        raw.put(k, payload, attachment=attachment)

    def att() -> bytes:
        return Attachment(next(seq), time.time_ns(), gid).pack()

    assert until(lambda: odom_sub.received >= 1, lambda: put(key, good, att()))  # the route is up
    nan_odom = rt.make_odometry(1, 2, 0.3, 0.1, 0.0, 5.0)
    nan_odom.pose.pose.position.x = math.nan
    put(key, b"\x00\x01\x00\x00garbage", att())
    put(key, good)  # no attachment: rmw_zenoh drops these too
    put(key, good, b"\x01" * 10)
    put(key, bytes(rt.typestore("jazzy").serialize_cdr(nan_odom, rt.ODOMETRY)), att())
    put(f"0/odom/std_msgs::msg::dds_::String_/{rt.type_hash(rt.STRING)}", rt.encode(rt.STRING, rt.make_string("x")),
        att())
    put("0/odom/nav_msgs::msg::dds_::Odometry_/TypeHashNotSupported", good, att())  # a Humble publisher
    before = odom_sub.received
    put(key, good, att())  # same session, so it arrives after the bad ones
    assert until(lambda: odom_sub.received > before)
    assert tracker.drops() == {"/odom": {"undecodable": 1, "no_attachment": 1, "bad_attachment": 1,
                                         "non_finite": 1, "wrong_type": 1, "type_hash_mismatch": 1}}
    assert tracker.report()["dropped"] == tracker.drops()
    assert odom_sub.latest().value.x == 1  # the NaN never replaced the good value


def test_bridge_garbage_and_a_failing_callback_are_counted(nodes, raw):
    tracker = nodes(layout="bridge")

    def boom(received) -> None:
        raise RuntimeError("consumer bug")

    sub = tracker.subscribe("/odom", rt.ODOMETRY, boom)
    good = rt.encode(rt.ODOMETRY, rt.make_odometry(1, 2, 0.3, 0.1, 0.0, 5.0))
    assert until(lambda: sub.received >= 1, lambda: raw.put("odom", good))
    raw.put("odom", b"\xde\xad\xbe\xef" * 3)
    before = sub.received
    raw.put("odom", good)
    assert until(lambda: sub.received > before)
    drops = tracker.drops()["/odom"]
    assert drops["undecodable"] == 1 and drops["callback_error"] == sub.received


def test_humble_and_jazzy_nodes_do_not_mix(nodes):
    humble, jazzy, humble_sub_node = nodes(distro="humble"), nodes(distro="jazzy"), nodes(distro="humble")
    pub = humble.publisher("/cmd_vel", rt.TWIST)
    assert pub.key.endswith("/geometry_msgs::msg::dds_::Twist_/TypeHashNotSupported")
    jazzy_sub = jazzy.subscribe("/cmd_vel", rt.TWIST)
    humble_sub = humble_sub_node.subscribe("/cmd_vel", rt.TWIST)
    assert until(lambda: humble_sub.received >= 2 and jazzy.drops(),
                 lambda: pub.publish(rt.make_twist(0.1, 0.0, distro="humble")))
    assert jazzy_sub.received == 0 and set(jazzy.drops()["/cmd_vel"]) == {"type_hash_mismatch"}


# -- graph: liveliness tokens


def test_liveliness_tokens_appear_and_go_on_close(endpoint, raw):
    seen: dict[str, str] = {}
    lock = threading.Lock()

    def on_token(sample) -> None:
        with lock:
            seen[str(sample.key_expr)] = "up" if sample.kind == zenoh.SampleKind.PUT else "gone"

    graph = raw.liveliness().declare_subscriber("@ros2_lv/0/**", on_token, history=True)
    node = Ros2Node(endpoint, "target_tracker", namespace="/bot1")
    try:
        pub = node.publisher("/cmd_vel", rt.TWIST)
        sub = node.subscribe("odom", rt.ODOMETRY, qos=Qos(depth=5))
        zid = node.zid
        assert node.liveliness_keys == [
            f"@ros2_lv/0/{zid}/0/0/NN/%/%bot1/target_tracker",
            f"@ros2_lv/0/{zid}/0/1/MP/%/%bot1/target_tracker/%cmd_vel/geometry_msgs::msg::dds_::Twist_/"
            f"{rt.type_hash(rt.TWIST)}/::,10:,:,:,,",
            f"@ros2_lv/0/{zid}/0/2/MS/%/%bot1/target_tracker/%bot1%odom/nav_msgs::msg::dds_::Odometry_/"
            f"{rt.type_hash(rt.ODOMETRY)}/::,5:,:,:,,",
        ]
        assert pub.liveliness_key == node.liveliness_keys[1] and sub.key == "0/bot1/odom/*/*"
        assert until(lambda: all(seen.get(k) == "up" for k in node.liveliness_keys))
    finally:
        node.close()
    assert until(lambda: all(seen.get(k) == "gone" for k in node.liveliness_keys))
    graph.undeclare()


# -- lifetime and configuration


def test_no_router_is_a_clear_error_at_once():
    start = time.monotonic()
    with pytest.raises(Ros2Error, match="no zenoh router reachable"):
        Ros2Node(f"tcp/127.0.0.1:{_free_port()}")
    assert time.monotonic() - start < 3.0
    with pytest.raises(Ros2Error, match="bad zenoh endpoint"):
        Ros2Node("127.0.0.1:7447")
    with pytest.raises(ValueError, match="layout"):
        Ros2Node(layout="fastdds")


def test_close_is_idempotent_and_final(nodes):
    node = nodes()
    pub = node.publisher("/status", rt.STRING)
    node.close()
    node.close()
    with pytest.raises(Ros2Error, match="closed"):
        pub.publish(rt.make_string("mode=search"))
    with pytest.raises(Ros2Error, match="closed"):
        node.subscribe("/odom", rt.ODOMETRY)


def test_gids_are_per_publisher_and_reproducible_from_a_seed(nodes):
    a, b, c = nodes(gid_seed=7), nodes(gid_seed=7), nodes()
    ga = [a.publisher(t, rt.TWIST).gid for t in ("/cmd_vel", "/cmd_vel_2")]
    assert ga[0] != ga[1]
    assert [b.publisher(t, rt.TWIST).gid for t in ("/cmd_vel", "/cmd_vel_2")] == ga
    assert c.publisher("/cmd_vel", rt.TWIST).gid != ga[0]
