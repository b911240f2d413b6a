"""Subscribe to one topic of the rig (reliable, volatile) and count the messages received.

Usage: python one_topic_subscriber.py TOPIC TYPE N [--timeout-s SECONDS]
(TYPE as ``geometry_msgs/msg/PoseStamped``)

Prints READY once the subscription exists, then DONE <count>. Exits 0 after N messages, 1 on
timeout. Like ``ros2 topic echo TOPIC``: one node, one subscription, nothing on other topics.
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
    ap.add_argument("type")
    ap.add_argument("n", type=int)
    ap.add_argument("--timeout-s", type=float, default=20.0)
    args = ap.parse_args(argv)

    pkg, kind, name = args.type.split("/")
    cls = getattr(importlib.import_module(f"{pkg}.{kind}"), name)
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL,
                     depth=max(args.n, 1), durability=DurabilityPolicy.VOLATILE)
    received = []
    rclpy.init()
    node = rclpy.create_node("vkc_one_topic_subscriber")
    node.create_subscription(cls, args.topic, received.append, qos)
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
