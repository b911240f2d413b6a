"""How long a newly joined participant takes to discover a subscriber that was already running.

Usage: python discovery_probe.py TOPIC N [--fastdds-defaults] [--timeout-s S]

Joins the ROS graph N times in turn, as the rig does once: a new context (one DDS participant,
set up by virtual_kc.ros.discovery.configure_discovery unless --fastdds-defaults), a node and a
reliable transient-local publisher on TOPIC; then waits until the publisher has matched a
subscription (``get_subscription_count() > 0``), the rig's own view of a test bench that was
started before it. Prints one JSON line: {"profile_applied": bool, "match_s": [seconds, ...]}
(-1 when nothing matched within --timeout-s).
"""
import argparse
import json
import os
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("topic")
    ap.add_argument("n", type=int)
    ap.add_argument("--fastdds-defaults", action="store_true")
    ap.add_argument("--timeout-s", type=float, default=5.0)
    args = ap.parse_args(argv)

    from virtual_kc.ros.discovery import configure_discovery, plan_discovery

    setup = plan_discovery(os.environ) if args.fastdds_defaults else configure_discovery()
    applied = setup.profile_applied and not args.fastdds_defaults

    import rclpy
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String

    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    out = []
    for i in range(args.n):
        ctx = rclpy.Context()
        rclpy.init(context=ctx)
        node = rclpy.create_node(f"vkc_discovery_probe_{i}", context=ctx, enable_rosout=False,
                                 start_parameter_services=False)
        t0 = time.monotonic()
        pub = node.create_publisher(String, args.topic, qos)
        while pub.get_subscription_count() == 0 and time.monotonic() - t0 < args.timeout_s:
            time.sleep(0.002)
        out.append(time.monotonic() - t0 if pub.get_subscription_count() else -1.0)
        node.destroy_node()
        ctx.shutdown()
    print(json.dumps({"profile_applied": applied, "match_s": out}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
