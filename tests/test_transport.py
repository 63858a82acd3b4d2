"""Transport: message schema and validation, the in-process bus, and zenoh peers on loopback (plain and mTLS)."""

from __future__ import annotations

import json
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from app.transport import Transport, TransportError
from app.transport.inprocess import InProcessBus, InProcessTransport
from app.transport.messages import REASONS, VERSION, EstimateMessage, MessageError, decode
from app.transport.registry import TRANSPORTS, create_transport
from perception.fusion import SensorEstimate
from tests.net import free_port, wait_for, zenoh_pair_of

NOW = 1000.0


def msg(robot: str = "r1", t: float = NOW, **kw) -> EstimateMessage:
    fields = {"sensor": "thermal", "mean": [1.5, -2.0], "cov": [[0.5, 0.1], [0.1, 0.4]]}
    fields.update(kw)
    return EstimateMessage(robot=robot, t=t, **fields)


def raw(**overrides) -> bytes:
    d = msg().to_dict()
    for k, v in overrides.items():
        if v is KeyError:
            d.pop(k)
        else:
            d[k] = v
    return json.dumps(d).encode()


# ---------------------------------------------------------------- messages


def test_round_trip_and_compact_json():
    m = msg(target="person-3")
    data = m.encode()
    assert b" " not in data and json.loads(data)["version"] == VERSION == 2
    back = decode(data, now=NOW)
    assert back == m and back.target == "person-3"
    assert decode(raw(target=KeyError), now=NOW).target == "target"  # target defaults


def test_to_estimate_gives_sensor_estimate():
    est = msg().to_estimate()
    assert isinstance(est, SensorEstimate)
    assert est.source == "r1" and est.kind == "thermal" and est.t == NOW
    np.testing.assert_allclose(est.xy, [1.5, -2.0])
    np.testing.assert_allclose(est.cov, [[0.5, 0.1], [0.1, 0.4]])
    assert EstimateMessage.from_estimate(est) == msg()


@pytest.mark.parametrize(("data", "reason"), [
    (b"x" * 5000, "oversized"),
    (b"\xff\xfe\x00garbage", "encoding"),
    (b"{not json", "json"),
    (b"[1, 2, 3]", "schema"),
    (raw(robot=KeyError), "schema"),
    (raw(version=KeyError), "schema"),
    (raw(robot=7), "schema"),
    (raw(robot="a/b"), "schema"),
    (raw(t="soon"), "schema"),
    (raw(t=True), "schema"),
    (raw(mean=[1.0]), "schema"),
    (raw(cov=[[1.0, 0.0]]), "schema"),
    (raw(cov=[[1.0, 0.0], [0.0, "1"]]), "schema"),
    (raw(extra=1), "schema"),
    (raw(version=3), "version"),
    (raw(mean=KeyError), "schema"),
    (raw(mean=KeyError, cov=KeyError), "schema"),
    (raw(ray={"origin": [0, 0, 0]}), "schema"),
    (raw(ray={"origin": [0, 0, 0], "direction": [0, 0, 0]}), "schema"),
    (raw(ray={"origin": [0, 0, 0], "direction": [1, 0]}), "schema"),
    (raw(pose=[1.0, 2.0]), "schema"),
    (raw(pose=[1.0, 2.0, "x"]), "schema"),
    (raw(version=1, pose=[1.0, 2.0, 0.0]), "schema"),
    (raw(version="1"), "schema"),
    (raw().replace(b"1.5", b"NaN"), "non_finite"),
    (raw().replace(b"1.5", b"Infinity"), "non_finite"),
    (raw().replace(b"1.5", b"1e400"), "non_finite"),
    (raw(cov=[[1.0, 0.2], [0.3, 1.0]]), "covariance"),
    (raw(cov=[[1.0, 2.0], [2.0, 1.0]]), "covariance"),
    (raw(cov=[[-1.0, 0.0], [0.0, -1.0]]), "covariance"),
    (raw(cov=[[0.0, 0.0], [0.0, 0.0]]), "covariance"),
    (raw(mean=[1e300, -1e300]), "out_of_bounds"),
    (raw(pose=[5000.0, 0.0, 0.0]), "out_of_bounds"),
    (raw(ray={"origin": [0, -2e3, 0], "direction": [1, 0, 0]}), "out_of_bounds"),
    (raw(ray={"origin": [0, 0, 0], "direction": [1e300, 0, 0]}), "out_of_bounds"),
    (raw(cov=[[1e-8, 0.0], [0.0, 1e-8]]), "cov_bounds"),
    (raw(cov=[[1e6, 0.0], [0.0, 1.0]]), "cov_bounds"),
    (raw(t=NOW + 5.0), "future"),
    (raw(t=NOW - 60.0), "stale"),
])
def test_decode_rejects_with_reason(data, reason):
    with pytest.raises(MessageError) as info:
        decode(data, now=NOW, max_age_s=2.0, max_future_s=0.5, max_bytes=4096)
    assert info.value.reason == reason in REASONS


def test_version_2_rays_and_poses_round_trip_and_version_1_still_decodes():
    bearing = EstimateMessage(robot="omni", t=NOW, sensor="omni_ir", ray=((1.0, 2.0, 0.75), (0.0, 1.0, -0.1)),
                              pose=(1.0, 2.0, 1.57))
    back = decode(bearing.encode(), now=NOW)
    assert back == bearing and not back.has_estimate and back.ray[1] == (0.0, 1.0, -0.1)
    heartbeat = EstimateMessage(robot="r2", t=NOW, sensor="stereo", pose=(0.0, 0.0, 0.0))
    assert decode(heartbeat.encode(), now=NOW).pose == (0.0, 0.0, 0.0)
    v1 = {"version": 1, "robot": "old", "t": NOW, "sensor": "thermal", "mean": [1.0, 2.0],
          "cov": [[1.0, 0.0], [0.0, 1.0]]}
    assert decode(json.dumps(v1).encode(), now=NOW).mean == (1.0, 2.0)
    with pytest.raises(MessageError, match="at least one"):
        EstimateMessage(robot="r", t=NOW, sensor="s")
    with pytest.raises(ValueError, match="no estimate"):
        bearing.to_estimate()


def test_decode_limits_are_parameters():
    data = msg(t=NOW - 10.0).encode()
    assert decode(data, now=NOW, max_age_s=20.0).t == NOW - 10.0
    with pytest.raises(MessageError, match="oversized"):
        decode(data, now=NOW, max_age_s=20.0, max_bytes=10)


def test_encode_refuses_non_finite():
    with pytest.raises(ValueError):
        msg(mean=[float("nan"), 0.0]).encode()


# ---------------------------------------------------------------- in-process bus


class Clock:
    def __init__(self, t: float = NOW) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def test_two_robots_exchange():
    bus, clock = InProcessBus(), Clock()
    a, b = InProcessTransport("a", bus, clock), InProcessTransport("b", bus, clock)
    assert isinstance(a, Transport)
    a.publish(msg("a"))
    b.publish(msg("b", mean=[3.0, 4.0]))
    assert a.poll() == [msg("b", mean=[3.0, 4.0])]
    assert b.poll() == [msg("a")]
    assert a.poll() == [] and b.poll() == []  # only what arrived since the last poll
    assert a.stats.sent == 1 and a.stats.received == 1 and not a.stats.rejected


def test_three_robots_each_get_the_other_two():
    bus, clock = InProcessBus(), Clock()
    ts = {r: InProcessTransport(r, bus, clock) for r in ("a", "b", "c")}
    for r, t in ts.items():
        t.publish(msg(r))
    for r, t in ts.items():
        assert sorted(m.robot for m in t.poll()) == sorted(set(ts) - {r})
        assert t.peers_alive(clock()) == set(ts) - {r}


def test_injected_bad_bytes_are_counted_not_delivered():
    bus, clock = InProcessBus(), Clock()
    a, b = InProcessTransport("a", bus, clock, max_age_s=2.0, max_future_s=0.5, max_bytes=512), \
        InProcessTransport("b", bus, clock)
    bus.inject("a", msg("b", t=NOW - 30).encode(), "b")
    bus.inject("a", msg("b", t=NOW + 30).encode(), "b")
    bus.inject("a", b"{" + b" " * 600 + b"}", "b")
    bus.inject("a", b"\x00\x01garbage\xff", "b")
    bus.inject("a", b"not json at all", "b")
    bus.inject("a", msg("a").encode(), "b")  # someone using our id
    bus.inject("a", msg("c").encode(), "b")  # body disagrees with the channel's sender
    b.publish(msg("b"))
    assert a.poll() == [msg("b")]
    assert dict(a.stats.rejected) == {"stale": 1, "future": 1, "oversized": 1, "encoding": 1, "json": 1,
                                      "forged_own": 1, "robot_mismatch": 1}
    assert a.stats.received == 1


def test_silent_robot_drops_out_after_lease():
    bus, clock = InProcessBus(), Clock()
    a = InProcessTransport("a", bus, clock, lease_s=1.0)
    b = InProcessTransport("b", bus, clock, lease_s=1.0)
    c = InProcessTransport("c", bus, clock, lease_s=1.0)
    b.publish(msg("b"))
    c.publish(msg("c"))
    assert a.peers_alive(NOW + 0.5) == {"b", "c"}
    clock.t = NOW + 0.8
    c.publish(msg("c", t=clock.t))
    assert a.peers_alive(NOW + 1.5) == {"c"}  # b silent for 1.5 s > lease
    c.close()
    assert a.peers_alive(NOW + 1.5) == set()  # a closed robot leaves at once
    with pytest.raises(TransportError):
        c.publish(msg("c"))


def test_queue_is_bounded():
    bus, clock = InProcessBus(), Clock()
    a, b = InProcessTransport("a", bus, clock, queue_len=3), InProcessTransport("b", bus, clock)
    for i in range(5):
        b.publish(msg("b", mean=[float(i), 0.0]))
    assert [m.mean[0] for m in a.poll()] == [2.0, 3.0, 4.0]
    assert a.stats.rejected["queue_full"] == 2


def test_publish_refuses_foreign_id_and_duplicate_attach():
    bus = InProcessBus()
    a = InProcessTransport("a", bus, Clock())
    with pytest.raises(TransportError, match="signed"):
        a.publish(msg("b"))
    with pytest.raises(TransportError, match="already attached"):
        InProcessTransport("a", bus, Clock())


# ---------------------------------------------------------------- registry


def test_registry_creates_and_refuses():
    assert set(TRANSPORTS) == {"inprocess", "zenoh"}
    t = create_transport("inprocess", robot="a", bus=InProcessBus(), lease_s=2.0)
    assert isinstance(t, InProcessTransport) and t.lease_s == 2.0
    with pytest.raises(TransportError, match="unknown transport 'carrier_pigeon'; known transports: inprocess"):
        create_transport("carrier_pigeon", robot="a")
    with pytest.raises(TransportError, match="unknown config key.*lease"):
        create_transport("inprocess", robot="a", lease=1.0)
    with pytest.raises(TransportError, match="missing required config key.*robot"):
        create_transport("inprocess")


# ---------------------------------------------------------------- zenoh (loopback only)


def poll_until(t, n: int, timeout: float = 3.0) -> list[EstimateMessage]:
    got: list[EstimateMessage] = []
    deadline = time.monotonic() + timeout
    while len(got) < n and time.monotonic() < deadline:
        got += t.poll()
        time.sleep(0.002)
    return got


@pytest.fixture
def zenoh_pair():
    yield from zenoh_pair_of()


def test_zenoh_two_peers_exchange(zenoh_pair):
    a, b, _ = zenoh_pair
    a.publish(msg("a", t=time.time()))
    b.publish(msg("b", t=time.time(), mean=[7.0, 8.0]))
    got_b, got_a = poll_until(b, 1), poll_until(a, 1)
    assert [m.robot for m in got_b] == ["a"] and [m.robot for m in got_a] == ["b"]
    assert got_a[0].mean == (7.0, 8.0)
    time.sleep(0.05)
    assert a.poll() == [] and b.poll() == []  # own messages are ignored
    assert a.stats.sent == 1 and a.stats.received == 1


def test_zenoh_bad_payloads_counted(zenoh_pair):
    a, b, _ = zenoh_pair
    a.publish_raw(b"\xffgarbage")
    a.publish_raw(msg("a", t=time.time() - 60).encode())
    a.publish_raw(msg("zz", t=time.time()).encode())  # body says another robot than the key
    a.publish(msg("a", t=time.time()))
    assert [m.robot for m in poll_until(b, 1)] == ["a"]
    assert wait_for(lambda: (b.poll(), b.stats.rejected_total)[1] == 3)
    assert dict(b.stats.rejected) == {"encoding": 1, "stale": 1, "robot_mismatch": 1}


def test_zenoh_closed_peer_leaves_the_alive_set(zenoh_pair):
    """A closed peer's token goes with it (how soon, against the lease and a round trip: bench.bench_zenoh)."""
    a, b, _ = zenoh_pair
    b.close()
    assert wait_for(lambda: a.peers_alive(0) == set(), timeout=3.0)  # a guard against hanging
    with pytest.raises(TransportError, match="closed"):
        b.publish(msg("b", t=time.time()))
    b.close()  # closing twice is harmless
    a.publish(msg("a", t=time.time()))  # the one left keeps working on its own
    assert a.stats.sent == 1 and b.stats.sent == 0


def test_zenoh_three_peers_through_gossip(zenoh_pair):
    from app.transport.zenoh_transport import ZenohTransport

    a, b, pa = zenoh_pair
    with ZenohTransport("c", listen=[f"tcp/127.0.0.1:{free_port()}"], connect=[f"tcp/127.0.0.1:{pa}"]) as c:
        assert wait_for(lambda: c.peers_alive(0) == {"a", "b"} and b.peers_alive(0) == {"a", "c"})
        c.publish(msg("c", t=time.time()))
        assert [m.robot for m in poll_until(a, 1)] == ["c"]
        assert [m.robot for m in poll_until(b, 1)] == ["c"]


def test_zenoh_single_session_without_endpoints():
    pytest.importorskip("zenoh")
    t = create_transport("zenoh", robot="solo")
    try:
        t.publish(msg("solo", t=time.time()))
        time.sleep(0.05)
        assert t.poll() == [] and t.peers_alive(0) == set() and t.stats.sent == 1
    finally:
        t.close()


def test_zenoh_config_refusals(tmp_path):
    pytest.importorskip("zenoh")
    with pytest.raises(TransportError, match="bad endpoint"):
        create_transport("zenoh", robot="a", listen=["127.0.0.1:7447"])
    with pytest.raises(TransportError, match="TLS needs"):
        create_transport("zenoh", robot="a", listen=[f"tls/127.0.0.1:{free_port()}"])
    with pytest.raises(TransportError, match="no such file"):
        create_transport("zenoh", robot="a", tls_root_ca=str(tmp_path / "ca.pem"), tls_cert="x", tls_key="y")
    with pytest.raises(TransportError, match="unknown config key"):
        create_transport("zenoh", robot="a", endpoints=[])


# ---------------------------------------------------------------- zenoh with mutual TLS


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=20)


def _make_ca(d: Path, name: str) -> None:
    _openssl("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
             "-keyout", f"{name}.key", "-out", f"{name}.pem", "-days", "2", "-subj", f"/CN={name}",
             "-addext", "basicConstraints=critical,CA:TRUE", "-addext", "keyUsage=critical,keyCertSign,cRLSign",
             cwd=d)


def _make_leaf(d: Path, name: str, ca: str) -> None:
    _openssl("req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
             "-keyout", f"{name}.key", "-out", f"{name}.csr", "-subj", f"/CN={name}", cwd=d)
    (d / f"{name}.ext").write_text("subjectAltName=IP:127.0.0.1,DNS:localhost\nbasicConstraints=critical,CA:FALSE\n"
                                   "keyUsage=critical,digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\n")
    _openssl("x509", "-req", "-in", f"{name}.csr", "-CA", f"{ca}.pem", "-CAkey", f"{ca}.key", "-CAcreateserial",
             "-out", f"{name}.pem", "-days", "2", "-extfile", f"{name}.ext", cwd=d)


@pytest.fixture(scope="module")
def pki(tmp_path_factory) -> Path:
    """A fleet CA with certificates for a, b and c, and a rogue CA with a certificate for r.

    Made with ``openssl`` (the ``cryptography`` package is not a dependency of this project)."""
    pytest.importorskip("zenoh")
    if shutil.which("openssl") is None:
        pytest.skip("no openssl binary to make test certificates")
    d = tmp_path_factory.mktemp("pki")
    _make_ca(d, "fleet_ca")
    _make_ca(d, "rogue_ca")
    for name, ca in (("a", "fleet_ca"), ("b", "fleet_ca"), ("c", "fleet_ca"), ("r", "rogue_ca")):
        _make_leaf(d, name, ca)
    return d


def test_zenoh_mtls_peers_exchange_and_rogue_is_shut_out(pki):
    pytest.importorskip("zenoh")
    from app.transport.zenoh_transport import ZenohTransport

    def peer(name: str, ca: str, listen: list[str], connect: list[str]) -> ZenohTransport:
        return ZenohTransport(name, listen=listen, connect=connect, tls_root_ca=str(pki / f"{ca}.pem"),
                              tls_cert=str(pki / f"{name}.pem"), tls_key=str(pki / f"{name}.key"), mtls=True)

    pa = free_port()
    a = peer("a", "fleet_ca", [f"tls/127.0.0.1:{pa}"], [])
    b = peer("b", "fleet_ca", [f"tls/127.0.0.1:{free_port()}"], [f"tls/127.0.0.1:{pa}"])
    # r trusts the fleet CA (so only its own certificate is wrong) and tries to join through a
    r = peer("r", "rogue_ca", [f"tls/127.0.0.1:{free_port()}"], [f"tls/127.0.0.1:{pa}"])
    try:
        assert a.config["transport"]["link"]["tls"]["enable_mtls"] is True
        assert wait_for(lambda: a.peers_alive(0) == {"b"} and b.peers_alive(0) == {"a"})
        a.publish(msg("a", t=time.time()))
        r.publish(msg("r", t=time.time()))
        assert [m.robot for m in poll_until(b, 1)] == ["a"]
        time.sleep(0.3)
        assert a.poll() == [] and b.poll() == [] and r.poll() == []
        assert r.peers_alive(0) == set() and a.peers_alive(0) == {"b"} and b.peers_alive(0) == {"a"}
        assert a.stats.rejected_total == 0 and b.stats.rejected_total == 0  # shut out at the handshake
    finally:
        for t in (r, b, a):
            t.close()


def test_zenoh_mtls_rogue_with_fleet_root_but_foreign_cert(pki):
    """A peer that trusts the fleet CA but holds a certificate from another CA is refused by a (mTLS)."""
    pytest.importorskip("zenoh")
    from app.transport.zenoh_transport import ZenohTransport

    pa = free_port()
    fleet = {"tls_root_ca": str(pki / "fleet_ca.pem"), "mtls": True}
    a = ZenohTransport("a", listen=[f"tls/127.0.0.1:{pa}"], tls_cert=str(pki / "a.pem"),
                       tls_key=str(pki / "a.key"), **fleet)
    r = ZenohTransport("r", connect=[f"tls/127.0.0.1:{pa}"], tls_cert=str(pki / "r.pem"),
                       tls_key=str(pki / "r.key"), **fleet)
    try:
        a.publish(msg("a", t=time.time()))
        r.publish(msg("r", t=time.time()))
        time.sleep(0.3)
        assert a.poll() == [] and r.poll() == [] and a.peers_alive(0) == set() and r.peers_alive(0) == set()
    finally:
        r.close()
        a.close()


@pytest.mark.parametrize("bind", [False, True])
def test_zenoh_peer_names_stop_a_fleet_member_speaking_for_another(pki, bind):
    """c holds a valid fleet certificate and puts a forged estimate, signed "a", on a's key. With mTLS alone b
    takes it for a's (the key and the signature agree); with ``peer_names`` the ACL binds each key to the
    certificate's common name and the forgery never arrives, while everyone's own messages still do."""
    pytest.importorskip("zenoh")
    from app.transport.zenoh_transport import ZenohTransport

    names = ["a", "b", "c"] if bind else []

    def peer(name: str, listen: list[str], connect: list[str]) -> ZenohTransport:
        return ZenohTransport(name, listen=listen, connect=connect, tls_root_ca=str(pki / "fleet_ca.pem"),
                              tls_cert=str(pki / f"{name}.pem"), tls_key=str(pki / f"{name}.key"), mtls=True,
                              peer_names=names)

    pa = free_port()
    a = peer("a", [f"tls/127.0.0.1:{pa}"], [])
    b = peer("b", [f"tls/127.0.0.1:{free_port()}"], [f"tls/127.0.0.1:{pa}"])
    c = peer("c", [f"tls/127.0.0.1:{free_port()}"], [f"tls/127.0.0.1:{pa}"])
    try:
        assert ("access_control" in a.config) is bind
        assert wait_for(lambda: b.peers_alive(0) == {"a", "c"} and a.peers_alive(0) == {"b", "c"})
        a.publish(msg("a", t=time.time(), mean=[1.0, 1.0]))
        c.publish(msg("c", t=time.time(), mean=[2.0, 2.0]))
        c.publish_raw(msg("a", t=time.time(), mean=[9.0, 9.0]).encode(), as_robot="a")
        time.sleep(0.5)
        got = sorted((m.robot, tuple(m.mean)) for m in b.poll())
        genuine = [("a", (1.0, 1.0)), ("c", (2.0, 2.0))]
        assert got == (genuine if bind else sorted([*genuine, ("a", (9.0, 9.0))]))
    finally:
        for t in (c, b, a):
            t.close()


def test_zenoh_peer_names_refusals(pki):
    pytest.importorskip("zenoh")
    from app.transport.zenoh_transport import ZenohTransport, build_zenoh_config

    with pytest.raises(TransportError, match="needs TLS with mtls=True"):
        build_zenoh_config(peer_names=["a"])
    with pytest.raises(TransportError, match="peer name 'a/b'"):
        build_zenoh_config(tls_root_ca=str(pki / "fleet_ca.pem"), tls_cert=str(pki / "a.pem"),
                           tls_key=str(pki / "a.key"), peer_names=["a/b"])
    with pytest.raises(TransportError, match="does not list this robot, 'a'"):
        ZenohTransport("a", tls_root_ca=str(pki / "fleet_ca.pem"), tls_cert=str(pki / "a.pem"),
                       tls_key=str(pki / "a.key"), peer_names=["b", "c"])


# The round trip and message rate between two processes are measured in bench/bench_zenoh.py (make bench).


def test_inprocess_wait():
    bus, clock = InProcessBus(), Clock()
    a, b = InProcessTransport("a", bus, clock), InProcessTransport("b", bus, clock)
    assert a.wait(0.01) is False
    b.publish(msg("b"))
    assert a.wait(0.01) is True and a.poll() == [msg("b")]
