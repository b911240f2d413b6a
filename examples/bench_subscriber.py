#!/usr/bin/env python3
"""Example test-bench subscriber for the virtual_kc rig: needs only rclpy and common_interfaces.

    python examples/bench_subscriber.py [--namespace /virtual_kc] [--timeout 30] [--jsonl]
                                        [--raw] [--count N] [--volatile] [--ros-args ...]

Subscribes to every topic under the rig's namespace as it appears (``status``, ``wheel/pose``,
``wheel/channels``, ``load``, ``bushings/*``, ``spring_rods/*``, ``geometry``, ``setup``; on an
axle each wheel's ``<wheel>/wheel/pose``, ``<wheel>/wheel/channels``, ``<wheel>/bushings/*`` and
the ``axle/channels``) with
reliable + transient local + keep all: the rig offers transient local with a depth of the whole
run, so this subscriber misses nothing even if it matches after the rig started publishing.
By default it prints two lines per step, the status and the wheel channels (SI):

    step 3 lateral/003 OK converged
       dX_m=-0.000429 dY_m=-0.000639 dZ_m=0.00221 dCamber_rad=0.00874 dSWA_rad=-0.01 dToe_rad=-0.00576

(on an axle one such line per wheel, ``front_left: dX_m=...``).

With ``--jsonl`` every message is one JSON line ``{"topic", "type", "stamp_ns", "received_ns",
"msg"}`` (the message as nested dicts, SI units; ``received_ns`` the wall-clock arrival time;
``--raw`` adds ``"cdr"``, the received bytes in hex). It exits 0 once the last step (``progress`` n/n on ``status``) has arrived together with as many messages
on every per-step topic as steps were published (or after ``--count N`` status messages), 1 on
timeout.
"""
from __future__ import annotations

import argparse
import importlib
import json
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rclpy.utilities import remove_ros_args

QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_ALL,
                 depth=1)
WHEEL = ("dX_m", "dY_m", "dZ_m", "dCamber_rad", "dSWA_rad", "dToe_rad")


def message_class(type_name: str):
    """``geometry_msgs/msg/PoseStamped`` -> the generated class."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


def to_dict(msg):
    """A ROS message as plain nested dicts/lists (what ``ros2 topic echo`` shows)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return {f: to_dict(getattr(msg, f)) for f in msg.get_fields_and_field_types()}
    if isinstance(msg, (list, tuple)) or type(msg).__name__ in ("array", "ndarray"):
        return [to_dict(v) for v in msg]
    if isinstance(msg, bytes):
        return msg.hex()
    return msg


class BenchSubscriber:
    def __init__(self, node, namespace: str, jsonl: bool, raw: bool, qos=QOS):
        self.node, self.ns, self.qos = node, "/" + namespace.strip("/"), qos
        self.jsonl, self.raw = jsonl, raw
        self.subs, self.counts = {}, {}
        self.published_steps, self.total_steps, self.last_index = 0, None, None
        self.last_new_topic = time.monotonic()
        self.statuses = 0

    def discover(self):
        for topic, types in self.node.get_topic_names_and_types():
            if topic.startswith(self.ns + "/") and topic not in self.subs:
                cls = message_class(types[0])
                self.counts[topic] = 0
                self.last_new_topic = time.monotonic()
                # raw=True: the callback gets the serialized bytes, deserialized here
                self.subs[topic] = self.node.create_subscription(
                    cls, topic, lambda data, t=topic, c=cls, n=types[0]: self.on_message(t, c, n, data),
                    self.qos, raw=True)

    def on_message(self, topic, cls, type_name, data):
        msg = deserialize_message(data, cls)
        self.counts[topic] += 1
        header = getattr(msg, "header", None)
        if header is None and getattr(msg, "markers", None):  # MarkerArray: the markers' stamp
            header = msg.markers[0].header
        stamp_ns = header.stamp.sec * 1_000_000_000 + header.stamp.nanosec if header else None
        if self.jsonl:
            line = {"topic": topic, "type": type_name, "stamp_ns": stamp_ns,
                    "received_ns": time.time_ns(), "msg": to_dict(msg)}
            if self.raw:
                line["cdr"] = bytes(data).hex()
            print(json.dumps(line), flush=True)
        if topic.endswith("/status"):
            self.on_status(msg)
        elif topic.endswith("/wheel/channels") and not self.jsonl:
            # an axle publishes one wheel/channels per wheel, under the wheel's name
            wheel = topic[len(self.ns) + 1:-len("/wheel/channels")]
            values = dict(zip(msg.name, msg.position))
            print("   " + (f"{wheel}: " if wheel else "") + " ".join(f"{k}={values[k]:.6g}" for k in WHEEL
                                                                    if k in values), flush=True)

    def on_status(self, msg):
        self.statuses += 1
        for st in msg.status:
            if st.name != "virtual_kc/step":
                continue
            kv = {v.key: v.value for v in st.values}
            self.last_index = int(kv["index"])
            if kv.get("published") == "true":
                self.published_steps += 1
            done, _, total = kv.get("progress", "").partition("/")
            if total:
                self.total_steps = int(total)
            if not self.jsonl:
                # OK; WARN: converged but outside the model's validity (the reasons in the message)
                level = {b"\x00": "OK", b"\x01": "WARN"}.get(bytes(st.level), "FAILED")
                print(f"step {kv['index']} {kv['label']} {level} {st.message}", flush=True)

    def complete(self) -> bool:
        if self.total_steps is None or self.last_index != self.total_steps - 1:
            return False
        if time.monotonic() - self.last_new_topic < 0.5:  # the rig's topics appear together
            return False
        per_step = [c for t, c in self.counts.items()
                    if not t.endswith("/setup") and not t.endswith("/status")]
        return all(c >= self.published_steps for c in per_step)


def main(argv=None) -> int:
    argv = sys.argv if argv is None else argv
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--namespace", default="/virtual_kc")
    ap.add_argument("--timeout", type=float, default=30.0, help="give up after this many seconds")
    ap.add_argument("--jsonl", action="store_true", help="one JSON line per message")
    ap.add_argument("--raw", action="store_true", help="with --jsonl: include the CDR bytes")
    ap.add_argument("--volatile", action="store_true",
                    help="volatile durability: only what is published after matching (start the "
                         "rig with --wait-for-subscribers 1)")
    ap.add_argument("--count", type=int, default=None, metavar="N",
                    help="exit after N status messages instead of at the end of the run")
    args = ap.parse_args(remove_ros_args(argv)[1:])

    rclpy.init(args=argv)
    node = rclpy.create_node("bench_subscriber")
    qos = QOS
    if args.volatile:
        qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE, history=HistoryPolicy.KEEP_ALL,
                         depth=1)
    bench = BenchSubscriber(node, args.namespace, args.jsonl, args.raw, qos)
    print("READY", file=sys.stderr, flush=True)
    deadline = time.monotonic() + args.timeout
    next_discovery = 0.0
    try:
        while time.monotonic() < deadline:
            if time.monotonic() >= next_discovery:
                bench.discover()
                next_discovery = time.monotonic() + 0.1
            rclpy.spin_once(node, timeout_sec=0.05)
            if args.count is not None:
                if bench.statuses >= args.count:
                    print(f"DONE {bench.statuses} status messages", file=sys.stderr, flush=True)
                    return 0
            elif bench.complete():
                # a last look: messages that arrived meanwhile
                for _ in range(5):
                    rclpy.spin_once(node, timeout_sec=0.02)
                print(f"DONE {bench.published_steps} steps", file=sys.stderr, flush=True)
                return 0
        seen = sorted(t for t, _ in node.get_topic_names_and_types())
        print(f"TIMEOUT after {args.timeout:g} s: received {bench.counts}; topics in the graph: "
              f"{seen}", file=sys.stderr, flush=True)
        return 1
    except KeyboardInterrupt:
        return 130
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
