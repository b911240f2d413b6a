"""Publish N numbered std_msgs/String messages once a subscriber is matched, then exit.

Usage: python ros_publisher.py TOPIC N [--wait-s SECONDS]

Prints one status line per event on stdout (MATCHED, SENT <n>, ACKED, ...). Exit codes:
0 all sent and acknowledged, 2 no subscriber within --wait-s, 3 not acknowledged in time.
"""
import argparse
import sys
import time

import rclpy
from rclpy.duration import Duration
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("topic")
    ap.add_argument("n", type=int)
    ap.add_argument("--wait-s", type=float, default=15.0)
    args = ap.parse_args(argv)

    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL,
                     depth=max(args.n, 1), durability=DurabilityPolicy.VOLATILE)
    rclpy.init()
    node = rclpy.create_node("vkc_test_publisher")
    pub = node.create_publisher(String, args.topic, qos)
    rc = 0
    try:
        deadline = time.monotonic() + args.wait_s
        while pub.get_subscription_count() < 1:
            if time.monotonic() > deadline:
                print("NO_SUBSCRIBER", flush=True)
                return 2
            rclpy.spin_once(node, timeout_sec=0.05)
        print("MATCHED", flush=True)
        for i in range(args.n):
            pub.publish(String(data=f"msg {i}"))
        print(f"SENT {args.n}", flush=True)
        if pub.wait_for_all_acked(Duration(seconds=10.0)):
            print("ACKED", flush=True)
        else:
            print("NOT_ACKED", flush=True)
            rc = 3
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return rc


if __name__ == "__main__":
    sys.exit(main())
