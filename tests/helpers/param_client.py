"""Query and set a node's parameters with rclpy's AsyncParameterClient, from its own process
(the services ``ros2 param`` uses: rcl_interfaces GetParameters, SetParameters, ...).

Usage: python param_client.py NODE OPS_JSON [--timeout-s SECONDS]

OPS_JSON is a list of operations, done in order:
``["list"]``, ``["get", [names]]``, ``["set", [[name, value], ...]]`` (each set alone, as
``ros2 param set`` does), ``["describe", [names]]``. Prints one JSON line per operation:
``{"op": ..., "result": ...}``. Exit 0, or 1 if the node's services did not appear in time.
"""
import argparse
import json
import sys

import rclpy
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("node")
    ap.add_argument("ops")
    ap.add_argument("--timeout-s", type=float, default=15.0)
    args = ap.parse_args(argv)
    rclpy.init()
    node = rclpy.create_node("vkc_test_param_client")
    client = AsyncParameterClient(node, args.node)

    def call(future):
        rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout_s)
        if not future.done():
            raise TimeoutError(f"no answer from {args.node} within {args.timeout_s} s")
        return future.result()

    try:
        if not client.wait_for_services(timeout_sec=args.timeout_s):
            print(json.dumps({"op": "wait", "result": "no parameter services"}), flush=True)
            return 1
        for op in json.loads(args.ops):
            if op[0] == "list":
                result = sorted(call(client.list_parameters()).result.names)
            elif op[0] == "get":
                values = call(client.get_parameters(op[1])).values
                result = {n: parameter_value_to_python(v) for n, v in zip(op[1], values)}
            elif op[0] == "set":
                result = []
                for name, value in op[1]:
                    r = call(client.set_parameters([Parameter(name, value=value)])).results[0]
                    result.append({"name": name, "successful": r.successful, "reason": r.reason})
            elif op[0] == "describe":
                result = {d.name: {"read_only": d.read_only, "type": d.type,
                                   "description": d.description,
                                   "additional_constraints": d.additional_constraints}
                          for d in call(client.describe_parameters(op[1])).descriptors}
            else:
                raise ValueError(f"unknown operation {op[0]!r}")
            print(json.dumps({"op": op[0], "result": result}), flush=True)
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
