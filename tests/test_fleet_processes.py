"""Two robots as two processes, one tree each, sharing over zenoh on loopback: both reach the same fused
estimate and the same assignment (`target-tracker run tmf_two_robots --robot NAME --transport zenoh`).

Marked ``realtime``: each process renders its own world at 15 Hz on the wall clock, and when other work takes
the cores the two fall behind by different amounts and fuse each other's older views (seen: 0.2 m apart). So
``make test`` runs these after the parallel part, on an otherwise idle machine."""

from __future__ import annotations

import json
import socket
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("zenoh")
pytestmark = pytest.mark.realtime


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_two_processes_converge_on_the_same_fused_estimate_and_assignment(tmp_path):
    ports = {"stereo_ir": _free_port(), "omni_ir": _free_port()}
    # Each process simulates its own robot's view of the same scenario, paced on the wall clock: the two
    # simulations stay in step only while both keep the pace. At 15 Hz the thermal stereo robot's process does not
    # on this 2-core machine (a tick and its rendering take about 130 ms), so its person walks later than the
    # other's; at 7.5 Hz both keep up and fuse the same moments.
    pace = tmp_path / "pace.toml"
    pace.write_text("rate_hz = 7.5\n")
    procs = {}
    for robot, port in ports.items():
        (other,) = [p for r, p in ports.items() if r != robot]
        cmd = [sys.executable, "-m", "app", "run", "tmf_two_robots", "--robot", robot, "--transport", "zenoh",
               "--config", str(pace),
               "--listen", f"tcp/127.0.0.1:{port}", "--peer", f"tcp/127.0.0.1:{other}", "--max-ticks", "90",
               "--trace", str(tmp_path / f"{robot}.jsonl"), "--report", str(tmp_path / f"{robot}.json"), "--quiet"]
        procs[robot] = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for robot, p in procs.items():
        out, _ = p.communicate(timeout=120)
        assert p.returncode == 0, f"{robot}: {out}"
    lines = {r: [json.loads(x) for x in (tmp_path / f"{r}.jsonl").read_text().splitlines()] for r in ports}
    stereo = [ln for ln in lines["stereo_ir"] if ln["fleet_peers"] and ln["fleet_est"]]
    omni = [ln for ln in lines["omni_ir"] if ln["fleet_peers"] and ln["fleet_est"]]
    assert stereo and omni, "the robots never heard each other"
    t_omni = np.array([ln["fleet_t"] for ln in omni])
    pairs = []
    for ln in stereo:  # the two processes tick on their own clocks: match ticks by the fleet's wall time
        j = int(np.argmin(abs(t_omni - ln["fleet_t"])))
        if abs(t_omni[j] - ln["fleet_t"]) < 0.05:
            pairs.append((ln, omni[j]))
    assert len(pairs) >= 20
    # The same up to the processes' timing: each fuses its own newest observation with the other's last one
    # (up to a tick older), and learns its sensor variances from those slightly different sets (seen: up to
    # 0.065 m apart while the person walks, under 0.01 m while the person stands).
    gap = np.array([np.hypot(*np.subtract(a["fleet_est"], b["fleet_est"])) for a, b in pairs])
    same_assignment = [a["fleet_assignment"] == b["fleet_assignment"] for a, b in pairs]
    assert np.mean(gap < 0.1) > 0.95 and np.median(gap) < 0.02 and np.mean(same_assignment) > 0.95
    reports = {r: json.loads((tmp_path / f"{r}.json").read_text())["robots"][r] for r in ports}
    assert reports["stereo_ir"]["fleet"]["final_assignment"] == reports["omni_ir"]["fleet"]["final_assignment"]
    for r in reports.values():
        # only a message that waited past fleet.max_age_s for a tick the machine slowed down may be refused (stale:
        # it would not have been fused either); anything else refused between two honest robots is a bug
        rejected = r["counters"]["transport"]["rejected"]
        assert r["counters"]["transport"]["received"] > 20 and set(rejected) <= {"stale"}, rejected
        assert rejected.get("stale", 0) <= 3, rejected
    # the O-D robot has no range of its own: everything it knows of the person's position is the fleet's
    assert reports["omni_ir"]["estimate_coverage"] == 0.0 and reports["omni_ir"]["fleet"]["coverage"] > 0.5


def test_a_frozen_zenoh_peer_drops_out_and_rejoins_when_it_resumes():
    """A peer process that freezes (SIGSTOP: no goodbye, its socket stays open) leaves the alive set once its
    lease runs out (the fleet behaviours then drop it from the fusion, see tests/test_fleet.py), and is back in
    it once it runs again. How soon it leaves, against the lease: ``python -m bench.bench_zenoh``."""
    import os
    import signal
    import time

    from app.transport.zenoh_transport import ZenohTransport

    def wait_until(cond, timeout: float) -> bool:  # a guard against hanging, not a timing figure
        deadline = time.monotonic() + timeout
        while not cond() and time.monotonic() < deadline:
            time.sleep(0.05)
        return cond()

    port, lease = _free_port(), 1.0
    code = ("import time; from app.transport.zenoh_transport import ZenohTransport as Z; "
            f"t = Z('frozen', listen=['tcp/127.0.0.1:{port}'], lease_s={lease}); print('ready', flush=True); "
            "time.sleep(60)")
    peer = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert peer.stdout.readline().strip() == "ready"
        with ZenohTransport("watcher", connect=[f"tcp/127.0.0.1:{port}"], lease_s=lease) as w:
            assert wait_until(lambda: w.peers_alive() == {"frozen"}, 10.0)
            os.kill(peer.pid, signal.SIGSTOP)
            assert wait_until(lambda: w.peers_alive() == set(), 10 * lease), "a frozen peer stayed alive"
            assert peer.poll() is None  # frozen, not gone: only its lease ran out
            os.kill(peer.pid, signal.SIGCONT)
            assert wait_until(lambda: w.peers_alive() == {"frozen"}, 10.0), "the resumed peer did not rejoin"
    finally:
        os.kill(peer.pid, signal.SIGKILL)
        peer.wait(timeout=10)
