#!/usr/bin/env python3
"""Example bench client for ``rig --live``: sends commands, measures each answer's latency.

    python examples/live_client.py [--namespace /virtual_kc] [--rate 100] [--count 1000]
                                   [--fy-amplitude 4000] [--fz 4709] [--rack-amplitude 0.005]
                                   [--period 2.0] [--commands FILE.json] [--jsonl OUT]
                                   [--timeout 10] [--ros-args ...]

Needs rclpy and common_interfaces only. It publishes ``sensor_msgs/JointState`` commands on
``<namespace>/command`` at ``--rate`` Hz: by default a static wheel load ``input/Fz_N``, a
sinusoidal lateral force ``input/Fy_N`` and a sinusoidal rack travel ``input/rack_m`` (period
``--period`` s); or the commands of ``--commands FILE.json`` (a list of ``{"name": [...],
"position": [...]}``). Each command's ``header.stamp`` is the wall-clock time it is sent (unique
and increasing), so an answer is matched to its command by its stamp.

It subscribes to ``wheel/pose``, ``wheel/channels`` and ``status``, and measures, per command,
the latency from publishing the command to receiving its ``wheel/pose``. To count the answers it
needs only their stamps: ``wheel/channels`` and ``status`` are taken as serialized bytes, and the
stamp (and a status's level) read from the head of the CDR (:func:`header_stamp_ns`,
:func:`first_status_level`); a message is deserialized only when it is needed (``--jsonl``, or a
status of level ERROR, for its message). A ``status`` with ~140 KeyValues (the results row) costs
a few tenths of a millisecond to deserialize in Python: at 1 kHz that, and the SingleThreadedExecutor,
made the client, not the rig, the bottleneck of a bench on a two-core host. The node is spun by
rclpy's EventsExecutor where rclpy has it (``rclpy.experimental``), else the SingleThreadedExecutor. At the end it prints one
JSON line: commands sent, answered (a ``status`` with the command's stamp: every command gets one,
OK with its pose and channels, or ERROR alone), lost, answered twice, out of order, errors, and the
latency percentiles in ms. ``--jsonl OUT`` writes
every answer received (pose, channels, status) as a JSON line. Exit 0 when every command was
answered once and in order, 1 otherwise.

The core of a bench loop::

    cmd = JointState(name=["input/Fz_N", "input/Fy_N", "input/rack_m"], position=[4709.0, fy, rack])
    cmd.header.stamp = stamp                      # the answer comes back with this stamp
    pub.publish(cmd)                              # reliable publisher on /virtual_kc/command
    # ... on /virtual_kc/wheel/channels: dict(zip(msg.name, msg.position))["dToe_rad"]
"""
from __future__ import annotations

import argparse
import json
import math
import struct
import sys
import threading
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import deserialize_message
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import JointState

#: Commands: reliable (the rig's subscription is reliable: a best-effort publisher does not match).
COMMAND_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                         history=HistoryPolicy.KEEP_LAST, depth=1000)
#: Answers: reliable, transient local (an answer published before this reader matched still arrives;
#: answers of an earlier session, in the rig's history, have stamps no command of this one has).
ANSWER_QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                        history=HistoryPolicy.KEEP_LAST, depth=10000)
ERROR = b"\x02"


def percentile(values, q: float) -> float:
    """The q-th percentile (0..100) by linear interpolation, as numpy's default."""
    v = sorted(values)
    if not v:
        return math.nan
    k = (len(v) - 1) * q / 100.0
    lo, hi = math.floor(k), math.ceil(k)
    return v[lo] + (v[hi] - v[lo]) * (k - lo)


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


_STAMP = struct.Struct("<iI")
_U32 = struct.Struct("<I")


def _little_endian(data) -> bool:
    """A CDR stream in little endian (encapsulation ``00 01``, as ROS 2 writes on x86 and ARM)."""
    return len(data) >= 12 and data[0] == 0 and data[1] == 1


def header_stamp_ns(data) -> int | None:
    """The ``header.stamp`` (ns) of a serialized message that starts with a ``std_msgs/Header``
    (PoseStamped, JointState, DiagnosticArray, ...): the two 32-bit fields right after the 4-byte
    CDR encapsulation. None for a stream that is not little-endian CDR."""
    if not _little_endian(data):
        return None
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def first_status_level(data) -> bytes | None:
    """The ``level`` (one byte, as rclpy gives it) of the first status of a serialized
    ``diagnostic_msgs/DiagnosticArray``: after the header's stamp, its ``frame_id`` string
    (uint32 length with the NUL, the bytes), the padding to 4 (alignment counts from after the
    encapsulation), the statuses' count, then the level octet. None if it cannot be read so
    (another encoding, no status, truncated): the caller deserializes the message then."""
    if not _little_endian(data):
        return None
    (n,) = _U32.unpack_from(data, 12)
    o = 16 + n
    o += -(o - 4) % 4
    if o + 5 > len(data):
        return None
    (count,) = _U32.unpack_from(data, o)
    return bytes(data[o + 4:o + 5]) if count else None


class CommandSender:
    """What both bench clients (this one and plant_client.py's) send with: ``self.pub`` (the
    command publisher), ``self.lock``, ``self.sent`` (stamp -> perf_counter_ns at publish),
    ``self.order`` (stamps in sending order) and ``self._last_stamp``."""

    def send(self, names, values) -> int:
        stamp = max(time.time_ns(), self._last_stamp + 1)  # unique and increasing
        self._last_stamp = stamp
        msg = JointState(name=list(names), position=[float(v) for v in values])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        with self.lock:
            self.sent[stamp] = time.perf_counter_ns()
            self.order.append(stamp)
        self.pub.publish(msg)
        return stamp


def latency_summary(lat_ms) -> dict:
    """The latency percentiles of a client's result (ms)."""
    return {"n": len(lat_ms), "median": percentile(lat_ms, 50), "p90": percentile(lat_ms, 90),
            "p99": percentile(lat_ms, 99), "max": max(lat_ms) if lat_ms else math.nan,
            "mean": sum(lat_ms) / len(lat_ms) if lat_ms else math.nan}


class LiveClient(CommandSender):
    def __init__(self, node, namespace: str, jsonl=None):
        ns = "/" + namespace.strip("/")
        self.node = node
        self.pub = node.create_publisher(JointState, f"{ns}/command", COMMAND_QOS)
        # channels and status as bytes: counting them needs only the stamp (see the module's doc)
        self.subs = [node.create_subscription(PoseStamped, f"{ns}/wheel/pose", self.on_pose, ANSWER_QOS),
                     node.create_subscription(JointState, f"{ns}/wheel/channels", self.on_channels_data,
                                              ANSWER_QOS, raw=True),
                     node.create_subscription(DiagnosticArray, f"{ns}/status", self.on_status_data,
                                              ANSWER_QOS, raw=True)]
        self.jsonl = jsonl
        self.lock = threading.Lock()
        self.sent = {}  # stamp_ns -> perf_counter_ns at publish
        self.order = []  # stamps in sending order
        self.latency_ns = {}  # stamp -> latency to wheel/pose
        self.count = {"wheel/pose": {}, "wheel/channels": {}, "status": {}}  # topic -> stamp -> n
        self.errors = {}  # stamp -> message of an ERROR status
        self.arrival = {"wheel/pose": [], "status": []}  # stamps in arrival order
        self.unknown = 0  # answers to no command of this session (an earlier session's history)
        self.done = threading.Event()
        self.expected = None  # commands to be sent: done when that many are answered completely
        self._complete = 0
        self._last_stamp = 0

    def ready(self) -> bool:
        """The rig's command subscription and its answer publishers are matched."""
        return (self.pub.get_subscription_count() >= 1
                and all(s.get_publisher_count() >= 1 for s in self.subs))

    def _got(self, topic: str, stamp: int) -> bool:
        """Count an answer message (under the lock); False if it answers no command of ours.
        A command is answered completely by its status, plus its pose and channels unless the
        status is an ERROR (then nothing else is published)."""
        if stamp not in self.sent:
            self.unknown += 1
            return False
        seen = self.count[topic]
        seen[stamp] = seen.get(stamp, 0) + 1
        if topic in self.arrival:
            self.arrival[topic].append(stamp)
        st = self.count["status"]
        if stamp in st and (stamp in self.errors or (stamp in self.count["wheel/pose"]
                                                     and stamp in self.count["wheel/channels"])):
            if seen[stamp] == 1:
                self._complete += 1
            if self.expected is not None and self._complete >= self.expected:
                self.done.set()
        return True

    def on_pose(self, msg) -> None:
        now = time.perf_counter_ns()
        stamp = _ns(msg.header.stamp)
        with self.lock:
            if not self._got("wheel/pose", stamp):
                return
            self.latency_ns.setdefault(stamp, now - self.sent[stamp])
        self._write({"topic": "wheel/pose", "stamp_ns": stamp, "position": [
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z],
            "orientation": [msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
                            msg.pose.orientation.w]})

    def on_channels_data(self, data) -> None:
        stamp = header_stamp_ns(data)
        if stamp is None or self.jsonl is not None:  # the values are written: decode them
            return self.on_channels(deserialize_message(data, JointState))
        with self.lock:
            self._got("wheel/channels", stamp)

    def on_status_data(self, data) -> None:
        stamp = header_stamp_ns(data)
        level = first_status_level(data)
        if stamp is None or level is None or level == ERROR or self.jsonl is not None:
            return self.on_status(deserialize_message(data, DiagnosticArray))
        with self.lock:
            self._got("status", stamp)

    def on_channels(self, msg) -> None:
        stamp = _ns(msg.header.stamp)
        with self.lock:
            if not self._got("wheel/channels", stamp):
                return
        self._write({"topic": "wheel/channels", "stamp_ns": stamp,
                     "name": list(msg.name), "position": list(msg.position)})

    def on_status(self, msg) -> None:
        stamp = _ns(msg.header.stamp)
        st = msg.status[0]
        with self.lock:
            if st.level == ERROR and stamp in self.sent:
                self.errors[stamp] = st.message
            if not self._got("status", stamp):
                return
        self._write({"topic": "status", "stamp_ns": stamp, "name": st.name,
                     "level": int.from_bytes(st.level, "little"), "message": st.message,
                     "values": {kv.key: kv.value for kv in st.values}})

    def _write(self, d) -> None:
        if self.jsonl is not None:
            with self.lock:
                self.jsonl.write(json.dumps(d) + "\n")

    def result(self) -> dict:
        with self.lock:
            lat = [v / 1e6 for v in self.latency_ns.values()]
            answered = set(self.count["status"])
            rank = {s: i for i, s in enumerate(self.order)}
            out_of_order = 0
            for arrived in self.arrival.values():
                out_of_order += sum(1 for a, b in zip(arrived, arrived[1:]) if rank[b] < rank[a])
            twice = {s for c in self.count.values() for s, n in c.items() if n > 1}
            return {"sent": len(self.sent), "answered": len(answered),
                    "lost": len(self.sent) - len(answered), "answered_twice": len(twice),
                    "out_of_order": out_of_order, "errors": len(self.errors),
                    "unknown_answers": self.unknown,
                    "latency_ms": latency_summary(lat)}


def make_executor():
    """rclpy's EventsExecutor (it dispatches in C++) where this rclpy has it, else the
    SingleThreadedExecutor."""
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:
        return SingleThreadedExecutor()
    return EventsExecutor()


def sine_commands(count: int, rate: float, fz: float, fy_amp: float, rack_amp: float, period: float):
    names = ["input/Fz_N", "input/Fy_N", "input/rack_m"]
    for k in range(count):
        t = k / rate
        w = 2 * math.pi * t / period
        yield names, [fz, fy_amp * math.sin(w), rack_amp * math.sin(0.5 * w)]


def send_paced(client, commands, rate: float) -> float:
    """``client.send`` every command at ``rate`` Hz (examples/plant_client.py too); the seconds it took."""
    period_ns = int(1e9 / rate)
    t0 = time.perf_counter_ns()
    for k, (names, values) in enumerate(commands):
        due = t0 + k * period_ns
        while True:  # sleep to within 0.2 ms of the due time, then spin: 1 kHz stays on time
            left = due - time.perf_counter_ns()
            if left <= 0:
                break
            if left > 200_000:
                time.sleep((left - 150_000) / 1e9)
        client.send(names, values)
    return (time.perf_counter_ns() - t0) / 1e9


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(prog="live_client.py", description=__doc__.splitlines()[0])
    ap.add_argument("--namespace", default="/virtual_kc")
    ap.add_argument("--rate", type=float, default=100.0, help="commands per second (default 100)")
    ap.add_argument("--count", type=int, default=1000, help="commands to send (default 1000)")
    ap.add_argument("--fz", type=float, default=4709.0, help="static wheel load, N (default 4709)")
    ap.add_argument("--fy-amplitude", type=float, default=4000.0, help="lateral force amplitude, N")
    ap.add_argument("--rack-amplitude", type=float, default=0.005, help="rack travel amplitude, m")
    ap.add_argument("--period", type=float, default=2.0, help="period of the lateral force, s")
    ap.add_argument("--commands", metavar="FILE.json", help="send these commands instead")
    ap.add_argument("--jsonl", metavar="OUT", help="write every answer received as JSON lines")
    ap.add_argument("--timeout", type=float, default=10.0,
                    help="wait this long for the rig, and for the last answers (s)")
    a = ap.parse_args(remove_ros_args(["live_client.py"] + argv)[1:])

    return serve(LiveClient, "live_client.py", argv, a, lambda: sine_commands(
        a.count, a.rate, a.fz, a.fy_amplitude, a.rack_amplitude, a.period), what="live rig")


def serve(client_class, prog: str, argv, a, default_commands, *, what: str, tail_s: float = 0.0) -> int:
    """Run a bench client (this one, or plant_client.py's): ``client_class(node, a.namespace,
    jsonl)`` on its own executor thread; wait for ``what`` on the command topic, send
    ``a.commands``' file or ``default_commands()`` at ``a.rate`` Hz, wait ``a.timeout`` for the
    answers (and ``tail_s`` more), print the client's result as one JSON line. Exit 0 when every
    command was answered once and in order."""
    rclpy.init(args=[prog] + argv)
    jsonl = open(a.jsonl, "w", encoding="utf-8") if a.jsonl else None
    node = rclpy.create_node(prog.removesuffix(".py"))
    client = client_class(node, a.namespace, jsonl)
    ex = make_executor()
    ex.add_node(node)
    stop = threading.Event()

    def spin():
        while not stop.is_set():
            ex.spin_once(timeout_sec=0.05)

    spinner = threading.Thread(target=spin, daemon=True)
    spinner.start()
    try:
        deadline = time.monotonic() + a.timeout
        while not client.ready():
            if time.monotonic() > deadline:
                print(json.dumps({"error": f"no {what} on {a.namespace}/command within {a.timeout:g} s"}))
                return 1
            time.sleep(0.02)
        time.sleep(0.3)  # let the other end's matches settle too
        if a.commands:
            with open(a.commands, encoding="utf-8") as f:
                commands = [(c["name"], c["position"]) for c in json.load(f)]
        else:
            commands = list(default_commands())
        with client.lock:
            client.expected = len(commands)
        send_s = send_paced(client, commands, a.rate)
        client.done.wait(a.timeout)
        if tail_s:
            time.sleep(tail_s)
        res = client.result()
        res.update(rate_hz=a.rate, send_s=send_s)
        print(json.dumps(res), flush=True)
        ok = res["lost"] == 0 and res["answered_twice"] == 0 and res["out_of_order"] == 0
        return 0 if ok else 1
    finally:
        stop.set()
        spinner.join(timeout=2.0)
        ex.shutdown(timeout_sec=1.0)
        node.destroy_node()
        rclpy.try_shutdown()
        if jsonl is not None:
            jsonl.close()


if __name__ == "__main__":
    sys.exit(main())
