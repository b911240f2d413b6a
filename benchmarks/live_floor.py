"""A reduced live rig, for the live benchmark only: how fast can an answer path on this host be
when the rig does part of the work of ``rig --live``?

It serves ``command`` as the live rig does (the same topics, QoS, executor and command reader)
and answers every command with a ``wheel/pose``, ``wheel/channels`` and ``status`` stamped with
the command's stamp, so that ``examples/live_client.py`` measures it exactly as it measures the
rig. What it computes depends on ``--level``:

``echo``
    no solve: the answers are fixed bytes (those of the design load) with the command's stamp.
    The transport's floor: two processes, rclpy, Fast DDS.
``pose``
    the warm-started solve of each command (``virtual_kc.solver.solve`` of the command's load
    case, from the last equilibrium, as the rig does), its global equilibrium check and its true
    ``wheel/pose``; ``wheel/channels`` and ``status`` are the fixed bytes.
``channels``
    ``pose``, and the command's true ``wheel/channels`` (its StepRecord, without compliance, as
    the rig makes it before publishing them); ``status`` the fixed bytes.

Nothing is recorded (no MCAP, no CSV). The published channels and status of ``echo`` and
``pose`` are NOT the command's answer: this is a measuring instrument (benchmarks/live.py,
docs/live_rig.md "What 1 kHz needs"), never a rig to use.

Run: ``python -m benchmarks.live_floor --level pose``; it prints ``ready`` once it serves, and a
summary of its per-command time on SIGINT / SIGTERM.
"""
from __future__ import annotations

import argparse
import signal
import struct
import sys
import threading
import time

LEVELS = ("echo", "pose", "channels")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.live_floor", description=__doc__.splitlines()[0])
    ap.add_argument("--level", choices=LEVELS, required=True)
    ap.add_argument("--model", default="double_wishbone.yaml")
    a = ap.parse_args(argv)

    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    from virtual_kc.kc.live import LOAD_AT, LiveSolver
    from virtual_kc.kc.runner import LoadPlan
    from virtual_kc.kc.stream import EQUILIBRIUM_TOLERANCE, step_record
    from virtual_kc.model.loading import load_model
    from virtual_kc.ros.rig import _spin, make_executor
    from virtual_kc.sinks import ros_messages as rm
    from virtual_kc.sinks.cdr import decode_joint_state
    from virtual_kc import SolverOptions, solve

    model = load_model(a.model)
    live = LiveSolver(model)  # the command names and their parsing, and the design-load answer
    plan = LoadPlan(model, live.sequence)
    options = SolverOptions()
    layout = rm.layout_of_model(model)
    clock = rm.CommandClock()
    ctx = rm.PublishContext(namespace="/virtual_kc", clock=clock, geometry_period_ns=0)
    first = live.step([], [])  # the design load: the fixed bytes, and the kernels loaded
    clock.set(first.index, 0)
    fixed = {t: bytearray(b) for t, _, b in ctx.serialized_for(first, n_steps=0, **layout)}
    stamp_at = struct.Struct("<iI")  # header.stamp, right after the CDR encapsulation

    from rclpy.signals import SignalHandlerOptions

    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)  # Ctrl-C: KeyboardInterrupt, as in the rig
    signal.signal(signal.SIGINT, signal.default_int_handler)  # even if started with SIGINT ignored
    node = rclpy.create_node("virtual_kc_rig", namespace="/virtual_kc")
    qos = rm.live_qos().to_rclpy()
    pubs = {"wheel/pose": node.create_publisher(PoseStamped, "wheel/pose", qos),
            "wheel/channels": node.create_publisher(JointState, "wheel/channels", qos),
            "status": node.create_publisher(DiagnosticArray, "status", qos)}
    state = {"last": live.last, "index": first.index + 1}
    handle_s: list = []

    def fixed_bytes(topic, sec, nanosec):
        b = fixed[topic]
        stamp_at.pack_into(b, 4, sec, nanosec)
        return bytes(b)

    def handle(data):
        t0 = time.perf_counter()
        sec, nanosec, names, values = decode_joint_state(data)  # the bench client's commands
        if a.level == "echo":
            for topic in pubs:
                pubs[topic].publish(fixed_bytes(topic, sec, nanosec))
        else:
            inputs = live.parse(names, values)
            index = state["index"]
            clock.set(index, sec * 1_000_000_000 + nanosec)
            res = solve(model, plan.load_case(inputs, LOAD_AT), start=state["last"], options=options)
            good = res.converged and res.equilibrium_error() <= EQUILIBRIUM_TOLERANCE
            for topic, _, b in ctx.serialized_poses(index, res.wheel_centre_mm, res.wheel_rotation,
                                                    res.wheel_states, **layout):
                pubs[topic].publish(b)
            if a.level == "channels":
                rec = step_record(index, f"command/{index}", "live", {n: float(inputs[n]) for n in live.inputs},
                                  res, compliance=None)
                for topic, _, b in ctx.serialized_for(rec, only=frozenset({"wheel/channels"}), n_steps=0,
                                                      **layout):
                    pubs[topic].publish(b)
            else:
                pubs["wheel/channels"].publish(fixed_bytes("wheel/channels", sec, nanosec))
            pubs["status"].publish(fixed_bytes("status", sec, nanosec))
            state["index"] = index + 1
            if good:
                state["last"] = res
        handle_s.append(time.perf_counter() - t0)

    node.create_subscription(JointState, "command", handle, rm.command_qos().to_rclpy(), raw=True)
    ex = make_executor()
    ex.add_node(node)
    stop = threading.Event()

    spinner = threading.Thread(target=_spin, args=(ex, stop), daemon=True)  # as the rig spins
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    spinner.start()
    print(f"live_floor {a.level}: ready", flush=True)
    try:
        while not stop.is_set():
            time.sleep(0.1)
    except KeyboardInterrupt:
        pass
    finally:
        signal.signal(signal.SIGINT, signal.SIG_IGN)  # a second Ctrl-C does not cut the closing short
        stop.set()
        ex.wake()
        spinner.join(timeout=5)
        ex.shutdown(timeout_sec=2.0)
        node.destroy_node()
        rclpy.try_shutdown()
    ms = sorted(1e3 * s for s in handle_s)
    if ms:
        print(f"live_floor {a.level}: {len(ms)} commands, per command median {ms[len(ms) // 2]:.3f} ms, "
              f"p99 {ms[min(len(ms) - 1, int(0.99 * len(ms)))]:.3f} ms", flush=True)
    return 0


if __name__ == "__main__":
    from virtual_kc.ros.rig import _exit_now

    _exit_now(main())  # as the rig ends: no interpreter teardown after everything is closed
