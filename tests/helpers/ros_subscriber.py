"""Subscribe to one topic (reliable, volatile) and print every message received, in arrival order.

Usage: python ros_subscriber.py TOPIC N [--type PKG/msg/TYPE] [--timeout-s SECONDS]

The type defaults to std_msgs/msg/String. Prints READY once the subscription exists, then
"RECV <data>" per message (a String's data; for other types the message's header stamp), then
DONE <count>. Exits 0 after N messages, 1 on timeout (having printed what it got). Like
``ros2 topic echo TOPIC``: one node, one subscription.
"""
import argparse
import importlib
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("topic")
    ap.add_argument("n", type=int)
    ap.add_argument("--type", default="std_msgs/msg/String")
    ap.add_argument("--timeout-s", type=float, default=20.0)
    args = ap.parse_args(argv)

    pkg, kind, name = args.type.split("/")
    cls = getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL,
                     depth=max(args.n, 1), durability=DurabilityPolicy.VOLATILE)
    received = []
    rclpy.init()
    node = rclpy.create_node("vkc_test_subscriber")

    def on_msg(msg):
        text = msg.data if hasattr(msg, "data") else msg.header.stamp
        received.append(text)
        print(f"RECV {text}", flush=True)

    node.create_subscription(cls, args.topic, on_msg, qos)
    print("READY", flush=True)
    try:
        deadline = time.monotonic() + args.timeout_s
        while len(received) < args.n and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
    finally:
        print(f"DONE {len(received)}", flush=True)
        node.destroy_node()
        rclpy.try_shutdown()
    return 0 if len(received) >= args.n else 1


if __name__ == "__main__":
    sys.exit(main())
