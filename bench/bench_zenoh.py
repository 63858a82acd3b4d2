"""Fleet transport between two processes on loopback: zenoh round trip (median, 99th percentile) and message
rate, against the in-process bus measured in the same run.

    python -m bench.bench_zenoh [--pings 500] [--burst 20000] [--departures 3] [--json FILE]

The echo peer is a second Python process (``python -m bench.bench_zenoh --echo PORT``) that answers every
estimate with one of its own, so a round trip is two encodes, two validated decodes and two hops.
Messages are the fleet's real ones (``EstimateMessage`` with mean, covariance, ray and pose).

Peer departure: how long a peer that closes takes to leave the other's alive set (against the zenoh round
trip: its token should go at once), and one frozen with SIGSTOP (no goodbye; against the lease, 1 s, after
which zenoh declares the link dead), each the median of ``--departures`` tries.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from app.transport.inprocess import InProcessBus, InProcessTransport
from app.transport.messages import EstimateMessage, Limits
from bench.results import write_json

# the benchmark's messages number their x (pings count up, bursts count down past -20000) and one sender sends
# them all: wider than a fleet's plausibility bound and per-sender queue, which the benchmark is not measuring
BULK = {"queue_len": 200_000, "peer_queue_len": 200_000, "limits": Limits(max_position_m=1e6)}


def _msg(robot: str, i: int) -> EstimateMessage:
    return EstimateMessage(robot=robot, t=time.time(), sensor="thermal_stereo", mean=(float(i), 2.0),
                           cov=((0.01, 0.0), (0.0, 0.02)), ray=((1.0, 2.0, 0.5), (0.6, 0.8, 0.0)),
                           pose=(1.0, 2.0, 0.3))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _echo(port: int) -> int:
    """The second process: answer every message until told to stop (mean x = -1), then report the count."""
    from app.transport.zenoh_transport import ZenohTransport

    with ZenohTransport("echo", listen=[f"tcp/127.0.0.1:{port}"], **BULK) as t:
        print("ready", flush=True)
        n = 0
        while True:
            t.wait(1.0)
            for m in t.poll():
                if m.mean[0] == -1.0:
                    print(json.dumps({"received": n}), flush=True)
                    return 0
                n += 1
                if m.mean[0] >= 0:  # negative x: a burst message, not a ping
                    t.publish(_msg("echo", int(m.mean[0])))


def _round_trips(a, b_reply, pings: int) -> list[float]:
    """``a`` publishes, ``b_reply()`` must make the answer arrive at ``a``; returns round trips in seconds."""
    out = []
    for i in range(pings):
        t0 = time.perf_counter()
        a.publish(_msg(a.robot, i))
        b_reply()
        deadline = t0 + 1.0
        got = []
        while not got and time.perf_counter() < deadline:
            a.wait(0.1)
            got = a.poll()
        if got:
            out.append(time.perf_counter() - t0)
    return out


def _inprocess(pings: int) -> list[float]:
    bus = InProcessBus()
    a, b = InProcessTransport("a", bus, **BULK), InProcessTransport("b", bus, **BULK)

    def reply() -> None:
        for m in b.poll():
            b.publish(_msg("b", int(m.mean[0])))

    return _round_trips(a, reply, pings)


def _zenoh(pings: int, burst: int) -> dict:
    from app.transport.zenoh_transport import ZenohTransport

    port = _free_port()
    echo = subprocess.Popen([sys.executable, "-m", "bench.bench_zenoh", "--echo", str(port)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert echo.stdout.readline().strip() == "ready"
        with ZenohTransport("bench", connect=[f"tcp/127.0.0.1:{port}"], **BULK) as a:
            deadline = time.time() + 10
            while a.peers_alive() != {"echo"} and time.time() < deadline:
                time.sleep(0.05)
            rtts = _round_trips(a, lambda: None, pings)
            t0 = time.perf_counter()
            for i in range(burst):
                a.publish(_msg("bench", -2 - i))
            t_pub = time.perf_counter() - t0
            time.sleep(0.5)
            a.publish(_msg("bench", -1))
            received = json.loads(echo.stdout.readline())["received"] - len(rtts)
            t_all = time.perf_counter() - t0 - 0.5
        echo.wait(timeout=10)
    finally:
        if echo.poll() is None:
            echo.kill()
    return {"rtts": rtts, "publish_rate": burst / t_pub, "received": received, "burst": burst,
            "receive_rate": received / t_all}


def _wait(cond, timeout: float) -> bool:
    deadline = time.perf_counter() + timeout
    while not cond() and time.perf_counter() < deadline:
        time.sleep(0.001)
    return cond()


def _departures(tries: int, lease_s: float = 1.0) -> dict:
    """Seconds from a peer's close (two sessions in this process) and from its SIGSTOP (a second process) until
    the watcher's alive set is empty; a try that never empties (10 leases) is left out and counted."""
    from app.transport.zenoh_transport import ZenohTransport

    closed, frozen, missed = [], [], 0
    for _ in range(tries):
        port = _free_port()
        with ZenohTransport("watcher", listen=[f"tcp/127.0.0.1:{port}"], lease_s=lease_s) as w:
            peer = ZenohTransport("leaving", connect=[f"tcp/127.0.0.1:{port}"], lease_s=lease_s)
            if not _wait(lambda w=w: w.peers_alive() == {"leaving"}, 10.0):
                peer.close()
                raise RuntimeError("the closing peer never joined")
            t0 = time.perf_counter()
            peer.close()
            if _wait(lambda w=w: not w.peers_alive(), 10 * lease_s):
                closed.append(time.perf_counter() - t0)
            else:
                missed += 1
    port = _free_port()
    code = ("import time; from app.transport.zenoh_transport import ZenohTransport as Z; "
            f"t = Z('frozen', listen=['tcp/127.0.0.1:{port}'], lease_s={lease_s}); print('ready', flush=True); "
            "time.sleep(600)")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        with ZenohTransport("watcher", connect=[f"tcp/127.0.0.1:{port}"], lease_s=lease_s) as w:
            for _ in range(tries):
                if not _wait(lambda w=w: w.peers_alive() == {"frozen"}, 10.0):
                    raise RuntimeError("the frozen peer never (re)joined")
                os.kill(proc.pid, signal.SIGSTOP)
                t0 = time.perf_counter()
                if _wait(lambda w=w: not w.peers_alive(), 10 * lease_s):
                    frozen.append(time.perf_counter() - t0)
                else:
                    missed += 1
                os.kill(proc.pid, signal.SIGCONT)
    finally:
        proc.kill()
        proc.wait(timeout=10)
    return {"closed_s": closed, "frozen_s": frozen, "missed": missed, "lease_s": lease_s}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--pings", type=int, default=500)
    p.add_argument("--burst", type=int, default=20_000)
    p.add_argument("--departures", type=int, default=3, help="tries per departure kind (closed, frozen)")
    p.add_argument("--json", type=Path, metavar="FILE")
    p.add_argument("--echo", type=int, metavar="PORT", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.echo:
        return _echo(args.echo)
    base = np.array(_inprocess(args.pings)) * 1e3
    z = _zenoh(args.pings, args.burst)
    rt = np.array(z["rtts"]) * 1e3
    dep = _departures(args.departures)
    closed_ms = float(np.median(dep["closed_s"])) * 1e3 if dep["closed_s"] else float("nan")
    frozen_ms = float(np.median(dep["frozen_s"])) * 1e3 if dep["frozen_s"] else float("nan")
    out = {
        "zenoh_rtt_ms_median": float(np.median(rt)), "zenoh_rtt_ms_p99": float(np.percentile(rt, 99)),
        "zenoh_pings_answered": len(rt), "pings": args.pings,
        "inprocess_rtt_ms_median": float(np.median(base)), "inprocess_rtt_ms_p99": float(np.percentile(base, 99)),
        "ratio_median": float(np.median(rt) / np.median(base)),
        "publish_msgs_per_s": z["publish_rate"], "received_msgs_per_s": z["receive_rate"],
        "burst_received": z["received"], "burst": z["burst"],
        "closed_peer_gone_ms_median": closed_ms, "closed_gone_vs_rtt": closed_ms / float(np.median(rt)),
        "frozen_peer_gone_ms_median": frozen_ms, "frozen_gone_vs_lease": frozen_ms / (1e3 * dep["lease_s"]),
        "lease_s": dep["lease_s"], "departure_tries": args.departures, "departures_missed": dep["missed"],
    }
    print(f"fleet transport, two processes on loopback, {len(rt)}/{args.pings} pings answered:\n"
          f"  zenoh round trip  median {out['zenoh_rtt_ms_median']:.3f} ms, p99 {out['zenoh_rtt_ms_p99']:.3f} ms\n"
          f"  in-process bus    median {out['inprocess_rtt_ms_median']:.3f} ms, p99 "
          f"{out['inprocess_rtt_ms_p99']:.3f} ms (baseline, same run; zenoh {out['ratio_median']:.1f}x)\n"
          f"  rate: published {out['publish_msgs_per_s']:,.0f} msg/s; the other process validated "
          f"{out['burst_received']}/{args.burst} = {out['received_msgs_per_s']:,.0f} msg/s\n"
          f"  peer departure, median of {args.departures} tries each ({dep['missed']} never left):\n"
          f"    closed peer gone after {closed_ms:.1f} ms ({out['closed_gone_vs_rtt']:.1f}x the zenoh round trip)\n"
          f"    frozen peer gone after {frozen_ms:.0f} ms ({out['frozen_gone_vs_lease']:.2f}x its "
          f"{dep['lease_s']:g} s lease)")
    write_json(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
