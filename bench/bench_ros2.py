"""target-tracker on a ROS 2 graph over a zenoh router on loopback: frame-to-command latency and message rates.

Latency. Four parties, each where a deployment would have it, all on the ``rmw_zenoh`` layout (Jazzy):

* a zenoh router in this process (what ``rmw_zenohd`` is to the robot), on a free 127.0.0.1 port;
* a fake camera, a second process (``--camera``): scikit-video's ``bikes.mp4`` (640x272, read with
  cv2.VideoCapture) as ``sensor_msgs/msg/Image`` (bgr8) on ``/camera/image_raw``, each header stamped with
  ``time.time()`` just before it is encoded and put, and its ``CameraInfo``; a monitor node there times each
  frame's own trip through the router (stamp to decoded, ``frame_transit_ms``);
* a fake base driver, threads of this process: ``/odom`` at 50 Hz (the commands integrated), subscribed to
  ``/cmd_vel`` (receipt time by the Twist's attachment sequence number) and ``/target_tracker/status``;
* target-tracker itself as deployed, a third process: ``python -m app run --rig FILE --realtime --quiet``
  on a ``ros2_image`` rig with ``[drive] sink = "ros2"``, paced by its ``RealtimeClock`` at the rig's rate.

Each status line carries the frame's stamp and ``cmd_seq``, the sequence number of the Twist sent for that
frame; per tick, latency = the driver's receipt of that Twist minus the stamp. So it counts the camera's
encode and put, two router hops, the tracker's decode, the wait for the loop's next tick, the tick itself
(detector or tracker, tree, safety layer) and the Twist's hop and decode at the driver. The camera runs a
hair faster than the rig (rate x (1 + 1/ticks)): a camera and a loop on separate clocks meet at an
arbitrary phase, and a fixed one would make the median a matter of luck; the detuned camera sweeps the
phase once across the measured ticks. The first ``--warmup`` ticks are left out (the first frame is read
before the loop starts), and so is a tick whose stamp is not one the camera sent or whose command is not
its own (counted). Separate processes, so no two parties share a GIL.

Rates. A ``Ros2Node`` publisher in a second process (``--publish``) puts one message as fast as it can for
``--seconds``, to a ``Ros2Node`` subscriber in this process through the router: ``geometry_msgs/Twist``,
then a 640x480 bgr8 ``sensor_msgs/Image`` (a bikes frame, resized). Received per second is over the
receiver's first to last sample (a receiver that cannot keep up lags the publisher: the samples queue);
lost = published - received (the publishers' congestion control is DROP).

    python -m bench.bench_ros2 [--ticks 500] [--rate 25] [--seconds 2] [--json runs/bench/ros2.json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from bench.results import write_json

REPO = Path(__file__).resolve().parents[1]
IMAGE_TOPIC = "/camera/image_raw"
STATUS_TOPIC = "/target_tracker/status"
HFOV_DEG = 60.0
RIG = """
name = "ros2bench"
rate_hz = {rate}
[[cameras]]
name = "front"
kind = "ros2_image"
source = "{topic}"
[drive]
sink = "ros2"
max_linear_mps = 0.45
max_angular_rps = 1.2
max_accel_mps2 = 1.0
[ros2]
endpoint = "{endpoint}"
status_topic = "{status}"
[mission.detector]
threads = 1
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _router() -> tuple[Any, str]:
    """A zenoh router in this process on a free loopback port (rmw_zenohd's part); the session and endpoint."""
    import zenoh

    for _ in range(5):
        ep = f"tcp/127.0.0.1:{_free_port()}"
        conf = {"mode": "router", "listen": {"endpoints": [ep]}, "scouting": {"multicast": {"enabled": False}}}
        try:
            return zenoh.open(zenoh.Config.from_json5(json.dumps(conf))), ep
        except zenoh.ZError:
            continue  # the port was taken between the probe and the listen
    raise RuntimeError("no free port for the zenoh router")


def _bikes(n: int | None = None) -> list[np.ndarray]:
    import cv2
    import skvideo.datasets

    cap = cv2.VideoCapture(skvideo.datasets.bikes())
    frames: list[np.ndarray] = []
    while n is None or len(frames) < n:
        ok, img = cap.read()
        if not ok:
            break
        frames.append(img)
    cap.release()
    return frames


def _spawn(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "bench.bench_ros2", *args], cwd=REPO, stdout=subprocess.PIPE,
                            text=True, env={**os.environ, "PYTHONPATH": str(REPO)})


def _expect(proc: subprocess.Popen, text: str) -> None:
    line = proc.stdout.readline() if proc.stdout else ""
    if text not in line:
        raise RuntimeError(f"{proc.args[3:]}: expected {text!r}, got {line!r}")


def _last_json(proc: subprocess.Popen, timeout_s: float) -> dict[str, Any]:
    out, _ = proc.communicate(timeout=timeout_s)
    return json.loads(out.strip().splitlines()[-1])


# -- the second processes


def _camera(endpoint: str, rate_hz: float) -> int:
    """The fake camera: bikes.mp4 over and over at ``rate_hz`` on an absolute schedule until SIGTERM; then the
    stamps it sent (the parent checks each status's stamp is one of them) and each frame's stamp-to-receipt at
    a monitor node of its own (a second session, so through the router; here, not in the driver, so that its
    decoding does not delay the driver's callbacks), as one JSON line."""
    from app.ros2 import types as rt
    from app.ros2.node import Ros2Node
    from app.sources.ros2_image import camera_info_topic_for

    frames = _bikes()
    h, w = frames[0].shape[:2]
    fx = (w / 2) / math.tan(math.radians(HFOV_DEG) / 2)
    info = rt.make_camera_info(w, h, [fx, 0.0, w / 2, 0.0, fx, h / 2, 0.0, 0.0, 1.0], [0.0] * 5)
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    stamps: list[float] = []
    transit_ms: list[float] = []
    with Ros2Node(endpoint, "fake_camera") as node, Ros2Node(endpoint, "camera_monitor") as monitor:
        pub = node.publisher(IMAGE_TOPIC, rt.IMAGE)
        info_pub = node.publisher(camera_info_topic_for(IMAGE_TOPIC), rt.CAMERA_INFO)
        seen = monitor.subscribe(IMAGE_TOPIC, rt.IMAGE,
                                 lambda r: transit_ms.append(r.received_ns / 1e6 - 1000.0 * r.value.stamp))
        up = False
        period, nxt = 1.0 / rate_hz, time.perf_counter()
        while not stop.is_set():
            stamp = time.time()
            pub.publish(rt.make_image(frames[len(stamps) % len(frames)], "bgr8", stamp))
            info_pub.publish(info)
            stamps.append(stamp)
            if not up and seen.received:
                print("camera up", flush=True)  # its frames come back through the router
                up = True
            nxt += period
            stop.wait(max(0.0, nxt - time.perf_counter()))
    print(json.dumps({"stamps": stamps, "transit_ms": transit_ms}), flush=True)
    return 0


def _publish(endpoint: str, kind: str, seconds: float) -> int:
    """One message put as fast as this process can for ``seconds``; the count as one JSON line."""
    import cv2

    from app.ros2 import types as rt
    from app.ros2.node import Ros2Node

    if kind == "image":
        msg_type, msg = rt.IMAGE, rt.make_image(cv2.resize(_bikes(1)[0], (640, 480)), "bgr8", time.time())
    else:
        msg_type, msg = rt.TWIST, rt.make_twist(0.2, 0.1)
    with Ros2Node(endpoint, "bench_publisher") as node:
        pub = node.publisher(f"/bench/{kind}", msg_type)
        time.sleep(0.5)  # the subscriber's declaration reaches this session before the first put
        n, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            pub.publish(msg)
            n += 1
        elapsed = time.perf_counter() - t0
        time.sleep(0.3)  # let the last puts leave before the session closes
    print(json.dumps({"published": n, "seconds": elapsed}), flush=True)
    return 0


# -- the driver and the latency run


class _Driver:
    """The fake base driver: ``/odom`` at 50 Hz (the last command integrated), every Twist's receipt time by
    its attachment's sequence number, and every status line."""

    def __init__(self, endpoint: str) -> None:
        from app.ros2 import types as rt
        from app.ros2.node import Ros2Node

        self.rt = rt
        self.node = Ros2Node(endpoint, "fake_base")
        self.cmd_rx: dict[int, int] = {}  # seq -> time.time_ns() at receipt (after decoding)
        self.status: list[dict[str, Any]] = []
        self.cmd = (0.0, 0.0, 0.0)
        self.odom = self.node.publisher("/odom", rt.ODOMETRY)
        self.node.subscribe("/cmd_vel", rt.TWIST, self._on_cmd)
        self.node.subscribe(STATUS_TOPIC, rt.STRING, lambda r: self.status.append(json.loads(r.value)))
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._odom_loop, name="fake-base-odom", daemon=True)
        self.thread.start()

    def _on_cmd(self, r: Any) -> None:
        self.cmd = (r.value.vx, r.value.vy, r.value.wz)
        self.cmd_rx[r.attachment.seq] = r.received_ns

    def _odom_loop(self) -> None:
        x = y = yaw = 0.0
        period, nxt = 0.02, time.perf_counter()
        while not self.stop.is_set():
            vx, vy, wz = self.cmd
            x += (vx * math.cos(yaw) - vy * math.sin(yaw)) * period
            y += (vx * math.sin(yaw) + vy * math.cos(yaw)) * period
            yaw = math.remainder(yaw + wz * period, 2 * math.pi)
            self.odom.publish(self.rt.make_odometry(x, y, yaw, vx, wz, time.time(), vy=vy))
            nxt += period
            self.stop.wait(max(0.0, nxt - time.perf_counter()))

    def close(self) -> None:
        self.stop.set()
        self.thread.join(2)
        self.node.close()


def _pct(a: np.ndarray) -> dict[str, float]:
    return {"median": float(np.median(a)), "p95": float(np.percentile(a, 95)), "p99": float(np.percentile(a, 99))}


def latency(endpoint: str, ticks: int, rate_hz: float, warmup: int, tmp: Path) -> dict[str, Any]:
    """The tracker process on the camera's frames, the driver here; per-tick latency and the loop's rate."""
    camera_hz = rate_hz * (1.0 + 1.0 / ticks)
    driver = _Driver(endpoint)
    camera = _spawn("--camera", endpoint, "--camera-hz", repr(camera_hz))
    try:
        _expect(camera, "camera up")
        rig, report = tmp / "rig.toml", tmp / "report.json"
        rig.write_text(RIG.format(rate=rate_hz, topic=IMAGE_TOPIC, endpoint=endpoint, status=STATUS_TOPIC))
        tracker = subprocess.run([sys.executable, "-m", "app", "run", "--rig", str(rig), "--realtime", "--quiet",
                                  "--max-ticks", str(ticks + warmup), "--report", str(report)], cwd=REPO,
                                 capture_output=True, text=True, timeout=(ticks + warmup) / rate_hz + 90)
        if tracker.returncode != 0:
            raise RuntimeError(f"target-tracker exited {tracker.returncode}:\n{tracker.stdout}{tracker.stderr}")
        time.sleep(0.3)  # the last status lines and commands arrive
    finally:
        camera.send_signal(signal.SIGTERM)
        camera_out, _ = camera.communicate(timeout=20)
        driver.close()
    cam = json.loads(camera_out.strip().splitlines()[-1])
    r = json.loads(report.read_text())
    sent = cam["stamps"]
    sent_ns = np.array([round(s * 1e9) for s in sent], dtype=np.int64)
    lat, rx_s = [], []
    foreign_stamp = not_own_command = lost_command = 0
    prev_seq: int | None = None
    for s in sorted(driver.status, key=lambda s: s["tick"]):
        seq, repeated, prev_seq = s["cmd_seq"], s["cmd_seq"] == prev_seq, s["cmd_seq"]
        if s["tick"] < warmup:
            continue
        stamp_ns = round(s["stamp"] * 1e9)
        i = int(np.searchsorted(sent_ns, stamp_ns))
        if not any(0 <= j < len(sent_ns) and abs(int(sent_ns[j]) - stamp_ns) < 10_000 for j in (i - 1, i)):
            foreign_stamp += 1  # a tick without a new frame gets a made-up time: not a frame's latency
        elif seq is None or repeated:
            not_own_command += 1  # no Twist went out on this tick: the last one is an earlier frame's
        elif seq not in driver.cmd_rx:
            lost_command += 1
        else:
            lat.append(driver.cmd_rx[seq] / 1e6 - 1000.0 * s["stamp"])
            rx_s.append(driver.cmd_rx[seq] / 1e9)
    if len(lat) < 2:
        raise RuntimeError(f"only {len(lat)} ticks could be matched to their commands")
    lat_ms, rx = np.asarray(lat), np.sort(np.asarray(rx_s))
    transit = np.asarray(cam["transit_ms"][warmup:])
    return {"ticks": len(lat), "ticks_run": r["ticks"], "warmup_ticks": warmup, "rate_hz": rate_hz,
            "camera_hz": camera_hz, "latency_ms": _pct(lat_ms), "latency_ms_min": float(lat_ms.min()),
            "latency_ms_max": float(lat_ms.max()),
            "loop_rate_hz": float((len(rx) - 1) / (rx[-1] - rx[0])),  # commands as the driver got them
            "loop_ms_median": r["loop_ms_median"], "loop_ms_p95": r["loop_ms_p95"], "loop_capacity_hz": r["loop_hz"],
            "overruns": r["overruns"], "frame_transit_ms": _pct(transit),
            "excluded": {"stamp_not_a_frame": foreign_stamp, "command_not_its_own": not_own_command,
                         "command_not_received": lost_command},
            "frames_sent": len(sent), "status_received": len(driver.status), "commands_received": len(driver.cmd_rx),
            "ros2_dropped": r.get("ros2", {}).get("dropped"),
            "detector_runs": r["counters"]["detector_runs"]}


def rate(endpoint: str, kind: str, seconds: float) -> dict[str, Any]:
    """Messages per second from a publisher process to a subscriber here, through the router."""
    from app.ros2 import types as rt
    from app.ros2.node import Ros2Node

    times: list[int] = []
    sizes: list[int] = []
    msg_type = rt.IMAGE if kind == "image" else rt.TWIST

    def on_sample(r: Any) -> None:
        times.append(r.received_ns)
        if kind == "image" and not sizes:
            sizes.append(int(r.value.image.nbytes))

    with Ros2Node(endpoint, "bench_subscriber") as node:
        node.subscribe(f"/bench/{kind}", msg_type, on_sample)
        pub = _spawn("--publish", endpoint, "--kind", kind, "--seconds", repr(seconds))
        sent = _last_json(pub, seconds + 60)
        time.sleep(0.5)  # drain
        received = len(times)
        drops = node.drops()
    span = (times[-1] - times[0]) / 1e9 if received > 1 else float("nan")
    out = {"published": sent["published"], "received": received, "lost": sent["published"] - received,
           "published_per_s": sent["published"] / sent["seconds"], "received_per_s": (received - 1) / span,
           "dropped": drops}
    if kind == "image":
        out.update(width=640, height=480, encoding="bgr8", image_bytes=sizes[0] if sizes else None,
                   mb_per_s=(received - 1) * (sizes[0] if sizes else 0) / span / 1e6)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ticks", type=int, default=500, help="measured ticks of the latency run (after the warm-up)")
    p.add_argument("--warmup", type=int, default=25, help="first ticks left out of the latency figures")
    p.add_argument("--rate", type=float, default=25.0, help="the rig's rate_hz")
    p.add_argument("--seconds", type=float, default=2.0, help="length of each message-rate run")
    p.add_argument("--json", type=Path)
    p.add_argument("--camera", metavar="ENDPOINT", help=argparse.SUPPRESS)  # the fake camera's process
    p.add_argument("--camera-hz", type=float, default=25.0, help=argparse.SUPPRESS)
    p.add_argument("--publish", metavar="ENDPOINT", help=argparse.SUPPRESS)  # the rate runs' publisher
    p.add_argument("--kind", choices=("twist", "image"), default="twist", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.camera:
        return _camera(args.camera, args.camera_hz)
    if args.publish:
        return _publish(args.publish, args.kind, args.seconds)
    try:
        import rosbags  # noqa: F401
        import skvideo.datasets  # noqa: F401
        import zenoh  # noqa: F401
    except ImportError:
        print("bench_ros2 needs the ros2 and test extras (rosbags, eclipse-zenoh, scikit-video): "
              "pip install -e '.[test,ros2]'")
        return 2
    router, endpoint = _router()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            lat = latency(endpoint, args.ticks, args.rate, args.warmup, Path(tmp))
        twist = rate(endpoint, "twist", args.seconds)
        image = rate(endpoint, "image", args.seconds)
    finally:
        with contextlib.suppress(Exception):
            router.close()
    ms = lat["latency_ms"]
    print(f"frame stamp -> driver's receipt of its Twist: {ms['median']:.1f} ms median, {ms['p95']:.1f} ms p95, "
          f"{ms['p99']:.1f} ms p99 over {lat['ticks']} ticks (min {lat['latency_ms_min']:.1f}, max "
          f"{lat['latency_ms_max']:.1f}; excluded {lat['excluded']}); loop {lat['loop_rate_hz']:.2f} Hz at the "
          f"driver (rig {args.rate:g} Hz, camera {lat['camera_hz']:.3f} Hz), tick {lat['loop_ms_median']:.1f} ms "
          f"median, {lat['loop_ms_p95']:.1f} ms p95, {lat['overruns']} overruns; frame transit alone "
          f"{lat['frame_transit_ms']['median']:.2f} ms median, {lat['frame_transit_ms']['p99']:.2f} ms p99")
    for name, r in (("Twist", twist), ("Image 640x480 bgr8", image)):
        mb = f", {r['mb_per_s']:.0f} MB/s" if "mb_per_s" in r else ""
        print(f"{name}: {r['received_per_s']:.0f} received/s{mb} ({r['published']} published at "
              f"{r['published_per_s']:.0f}/s, {r['received']} received, {r['lost']} lost)")
    write_json(args.json, {"latency": lat, "twist": twist, "image": image, "endpoint_kind": "tcp loopback",
                           "layout": "rmw_zenoh", "distro": "jazzy"})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
