#!/usr/bin/env python3
"""Example bench client for ``rig --live --profile plant``: sends commands, measures each answer.

    python examples/plant_client.py [--namespace /virtual_kc] [--rate 1000] [--count 10000]
                                    [--commands FILE.json] [--jsonl OUT] [--timeout 10] [--ros-args ...]

Needs rclpy and common_interfaces only (it imports the command stream, the sender and the run loop of
``live_client.py`` beside it). It publishes the commands of ``live_client.py`` (a static wheel
load, a sinusoidal lateral force and rack travel, or ``--commands FILE.json``) at ``--rate`` Hz
on ``<namespace>/command`` and subscribes to ``<namespace>/plant``: one ``sensor_msgs/JointState``
per command, ``header.stamp`` = the command's, ``name`` / ``position`` = ``status``, then per wheel
its pose and six channels (docs/live_rig.md, "The plant profile"). The latency of a command is
the time from publishing it to receiving its plant answer. It also counts the full answers
(``status``, every ``--full-every``-th command), by their stamps. An answer is counted from the
stamp at the head of its CDR; it is deserialized with rclpy (``deserialize_message``) only for
``--jsonl``. At the end it prints one JSON line: sent, answered, lost, answered twice, out of
order, full answers, the latency percentiles in ms. Exit 0 when every command was answered once
and in order.

Decoding a plant answer with rclpy alone::

    msg = deserialize_message(data, JointState)     # or a plain JointState subscription
    plant = dict(zip(msg.name, msg.position))
    status = int(plant["status"])                   # 0 solved, 1 not converged, 2 rejected
    x, y, z = plant["x_m"], plant["y_m"], plant["z_m"]          # an axle: "front_left.x_m", ...
    toe = plant["dToe_rad"]
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from rclpy.utilities import remove_ros_args  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from live_client import (ANSWER_QOS, COMMAND_QOS, CommandSender, header_stamp_ns, latency_summary, serve,  # noqa: E402
                         sine_commands)

STATUS_TEXT = {0: "solved", 1: "not converged", 2: "rejected"}


class PlantClient(CommandSender):
    def __init__(self, node, namespace: str, jsonl=None):
        ns = "/" + namespace.strip("/")
        self.pub = node.create_publisher(JointState, f"{ns}/command", COMMAND_QOS)
        self.subs = [node.create_subscription(JointState, f"{ns}/plant", self.on_plant, ANSWER_QOS, raw=True),
                     node.create_subscription(DiagnosticArray, f"{ns}/status", self.on_status, ANSWER_QOS,
                                              raw=True)]
        self.jsonl = jsonl
        self.lock = threading.Lock()
        self.sent = {}  # stamp -> perf_counter_ns at publish
        self.order = []
        self.latency_ns = {}
        self.count = {}  # stamp -> plant answers received
        self.full = {}  # stamp -> status messages received (full answers and refusals)
        self.arrival = []
        self.unknown = 0
        self.expected = None
        self.done = threading.Event()
        self._last_stamp = 0

    def ready(self) -> bool:
        return self.pub.get_subscription_count() >= 1 and all(s.get_publisher_count() >= 1 for s in self.subs)

    def on_plant(self, data) -> None:
        now = time.perf_counter_ns()
        stamp = header_stamp_ns(data)
        if stamp is None:  # not little-endian CDR: read it with rclpy
            m = deserialize_message(data, JointState)
            stamp = m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec
        with self.lock:
            if stamp not in self.sent:
                self.unknown += 1
                return
            self.latency_ns.setdefault(stamp, now - self.sent[stamp])
            n = self.count[stamp] = self.count.get(stamp, 0) + 1
            self.arrival.append(stamp)
            if n == 1 and self.expected is not None and len(self.count) >= self.expected:
                self.done.set()
        if self.jsonl is not None:
            m = deserialize_message(data, JointState)
            self._write({"topic": "plant", "stamp_ns": stamp, "name": list(m.name), "position": list(m.position),
                         "velocity": list(m.velocity), "effort": list(m.effort), "frame_id": m.header.frame_id})

    def on_status(self, data) -> None:
        stamp = header_stamp_ns(data)
        with self.lock:
            if stamp in self.sent:
                self.full[stamp] = self.full.get(stamp, 0) + 1
        if self.jsonl is not None:
            m = deserialize_message(data, DiagnosticArray)
            st = m.status[0]
            self._write({"topic": "status", "stamp_ns": stamp, "name": st.name,
                         "level": int.from_bytes(st.level, "little"), "message": st.message})

    def _write(self, d) -> None:
        with self.lock:
            self.jsonl.write(json.dumps(d) + "\n")

    def result(self) -> dict:
        with self.lock:
            lat = [v / 1e6 for v in self.latency_ns.values()]
            rank = {s: i for i, s in enumerate(self.order)}
            out_of_order = sum(1 for a, b in zip(self.arrival, self.arrival[1:]) if rank[b] < rank[a])
            return {"sent": len(self.sent), "answered": len(self.count), "lost": len(self.sent) - len(self.count),
                    "answered_twice": sum(1 for n in self.count.values() if n > 1), "out_of_order": out_of_order,
                    "full_answers": len(self.full), "unknown_answers": self.unknown,
                    "latency_ms": latency_summary(lat)}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    ap = argparse.ArgumentParser(prog="plant_client.py", description=__doc__.splitlines()[0])
    ap.add_argument("--namespace", default="/virtual_kc")
    ap.add_argument("--rate", type=float, default=1000.0, help="commands per second (default 1000)")
    ap.add_argument("--count", type=int, default=1000, help="commands to send (default 1000)")
    ap.add_argument("--commands", metavar="FILE.json", help="send these commands instead")
    ap.add_argument("--jsonl", metavar="OUT", help="write every answer received as JSON lines")
    ap.add_argument("--timeout", type=float, default=10.0, help="wait this long for the rig and the last answers (s)")
    a = ap.parse_args(remove_ros_args(["plant_client.py"] + argv)[1:])

    return serve(PlantClient, "plant_client.py", argv, a,
                 lambda: sine_commands(a.count, a.rate, 4709.0, 4000.0, 0.005, 2.0),
                 what="plant rig", tail_s=0.2)  # tail: the last full answers


if __name__ == "__main__":
    sys.exit(main())
