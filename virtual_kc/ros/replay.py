"""``replay``: republish a recorded run, or render it to a Rerun recording.

    replay RUN.mcap|BAGDIR [--rate X] [--loop] [--topics T [T ...]] [--rerun OUT.rrd [--publish]]
           [--wait-for-subscribers N] [--ros-args ...]

Publishing: every recorded message goes out on its recorded topic, as the recorded CDR bytes
(rclpy's ``Publisher.publish`` takes ``bytes`` as a serialized message), with the recorded QoS
(``offered_qos_profiles``: ``setup`` latched), at the recorded log times scaled by ``--rate``
(2 = twice as fast; the first message goes out at once). An unfinished recording (the writer
was killed) is replayed as far as it goes. ``virtual-kc replay`` is the same command.

``--rerun OUT.rrd`` renders the run into a Rerun recording from the log alone (the model comes
from the ``model.yaml`` attachment) instead of publishing; add ``--publish`` to do both.
rclpy is imported only when publishing.
"""
from __future__ import annotations

import argparse
import signal
import sys
import time
from pathlib import Path
from typing import Any

from virtual_kc.ros import strip_ros_args
from virtual_kc.ros.discovery import configure_discovery

PROG = "replay"


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread so that ``finally`` blocks run."""


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog=prog,
        description="Republish a recorded virtual_kc run (MCAP file or rosbag2 bag directory) on its "
                    "recorded topics, with the recorded QoS and timing, or render it to Rerun.")
    p.add_argument("path", metavar="RUN.mcap|BAGDIR", help="the recording: a .mcap file, a bag "
                   "directory (run_dir/bag) or a run folder that holds bag/")
    p.add_argument("--rate", type=float, default=1.0, metavar="X",
                   help="time scale: 2 plays twice as fast, 0.5 half as fast (default 1)")
    p.add_argument("--loop", action="store_true", help="start again after the last message, until Ctrl-C")
    p.add_argument("--topics", nargs="+", metavar="T", help="only these topics (recorded names)")
    p.add_argument("--rerun", metavar="OUT.rrd", help="render a Rerun recording instead of publishing")
    p.add_argument("--publish", action="store_true", help="with --rerun: publish as well")
    p.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                   help="wait until N subscribers are matched on the first topic with a "
                        "per-step QoS before publishing")
    p.add_argument("--wait-timeout", type=float, default=None, metavar="S",
                   help="give up waiting for subscribers after S seconds (exit 2)")
    return p


def recording_path(path: str | Path) -> Path:
    """A run folder holding ``bag/`` means its bag; anything else is used as given."""
    p = Path(path)
    if p.is_dir() and (p / "bag").is_dir() and not list(p.glob("*.mcap")):
        return p / "bag"
    return p


def load_recording(path: str | Path, topics: list[str] | None = None):
    """All messages (recover=True: an unfinished file as far as it goes), in log-time order."""
    from virtual_kc.sinks.mcap_reader import iter_messages

    msgs = list(iter_messages(recording_path(path), topics, recover=True))
    msgs.sort(key=lambda m: m.log_time_ns)  # stable: file order within one stamp
    return msgs


# ------------------------------------------------------------------------------------------------
# publishing
# ------------------------------------------------------------------------------------------------

def publish_recording(node: Any, msgs: list, *, rate: float = 1.0, loop: bool = False,
                      wait_for_subscribers: int = 0, wait_timeout_s: float | None = None,
                      ack_timeout_s: float = 5.0, log=print) -> int:
    """Publish ``msgs`` (RecordedMessage) with their recorded QoS and scaled timing.

    Returns the number of messages published. Raises TimeoutError if subscribers do not come.
    """
    from rclpy.duration import Duration

    from virtual_kc.sinks.mcap_ros2 import QosSpec
    from virtual_kc.sinks.msgdefs import get_message

    if rate <= 0:
        raise ValueError(f"--rate must be > 0, got {rate}")
    pubs: dict[str, Any] = {}
    for m in msgs:
        if m.topic not in pubs:
            qos = QosSpec.from_rosbag2_dict(m.qos) if m.qos else QosSpec()
            pubs[m.topic] = node.create_publisher(get_message(m.msgtype), m.topic, qos.to_rclpy())
    if wait_for_subscribers > 0 and pubs:
        # the status topic when there is one, else the first topic with a per-step QoS
        target = next((t for t in pubs if t.endswith("/status")), None) or next(
            (t for t in pubs if not t.endswith("/setup")), next(iter(pubs)))
        deadline = None if wait_timeout_s is None else time.monotonic() + wait_timeout_s
        while pubs[target].get_subscription_count() < wait_for_subscribers:
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError(f"{wait_for_subscribers} subscriber(s) on {target} not seen "
                                   f"within {wait_timeout_s:g} s")
            time.sleep(0.02)
        time.sleep(0.3)  # let the other topics of those subscribers match too
    count = 0
    while True:
        if msgs:
            t_rec0 = msgs[0].log_time_ns
            t_wall0 = time.monotonic()
            for m in msgs:
                due = t_wall0 + (m.log_time_ns - t_rec0) / 1e9 / rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                pubs[m.topic].publish(bytes(m.data))
                count += 1
        if not loop:
            break
    end = time.monotonic() + ack_timeout_s
    for pub in pubs.values():
        left = max(0.0, end - time.monotonic())
        pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9)))
    return count


# ------------------------------------------------------------------------------------------------
# rendering to Rerun
# ------------------------------------------------------------------------------------------------

def _from_si(name: str, value: float) -> tuple[str, float]:
    """Inverse of :func:`virtual_kc.sinks.ros_messages.si` for the names it produces."""
    import math

    if name.endswith("_rad"):
        return name[:-4] + "_deg", math.degrees(value)
    if name.endswith("_m"):
        return name[:-2] + "_mm", value * 1e3
    return name, value


def design_geometry(model: Any):
    """A :class:`~virtual_kc.sinks.rerun_sink.DesignGeometry` of the model's design state (the
    run pipeline's, :func:`virtual_kc.analysis.geometry.design_geometry`, when available)."""
    try:
        from virtual_kc.analysis.geometry import design_geometry as pipeline_design
    except ImportError:
        pipeline_design = None
    if pipeline_design is not None:
        return pipeline_design(model)
    import numpy as np

    from virtual_kc.sinks.rerun_sink import DesignGeometry

    hps, links, rods = {}, [], []
    rod_names = {r.name for r in model.spring_rods}
    for ent in model.entities:
        keys = [f"{ent.name}/{p}" for p in ent.points]
        for p, k in zip(ent.points, keys):
            hps[k] = np.asarray(model.hardpoints[p], dtype=float)
        if len(keys) >= 2:
            links.append((ent.name, keys + ([keys[0]] if len(keys) > 2 else [])))
            if ent.name in rod_names:
                rods.append(ent.name)
    return DesignGeometry(hardpoints_mm=hps, links=links,
                          wheel_centre_key=f"{model.wheel.carrier}/{model.wheel.centre}",
                          wheel_radius_mm=float(model.wheel.radius_mm),
                          wheel_width_mm=float(model.wheel.width_mm), spring_rods=rods)


def steps_from_recording(msgs: list, model: Any):
    """Rebuild StepRecord-like objects (config units) from the recorded messages of each step.

    Steps that were published on ``status`` only (failed) are skipped. Bushing frames are the
    model's design orientations (the messages carry the local reaction, not the frame).
    """
    import numpy as np

    from virtual_kc.kc.stream import StepRecord
    from virtual_kc.analysis.validity import STATUS_MARK, warnings_from_text
    from virtual_kc.sinks.mcap_reader import deserialize
    from virtual_kc.sinks.ros_topics import ROW_STATUS, STEP_STATUS, safe_name
    from virtual_kc.solver.result import BushingState, SpringRodState

    by_stamp: dict[int, dict[str, Any]] = {}
    for m in msgs:
        if m.topic.endswith("/setup"):
            continue
        by_stamp.setdefault(m.log_time_ns, {})[m.topic] = m

    def find(group: dict, suffix: str):
        for topic, m in group.items():
            if topic.endswith("/" + suffix):
                return deserialize(m.msgtype, m.data)
        return None

    hp_keys = [f"{e.name}/{p}" for e in model.entities for p in e.points]
    out = []
    for stamp in sorted(by_stamp):
        g = by_stamp[stamp]
        status = find(g, "status")
        pose = find(g, "wheel/pose")
        if status is None or pose is None:
            continue
        st = {s.name: s for s in status.status}
        if STEP_STATUS not in st:
            continue
        kv = {v.key: v.value for v in st[STEP_STATUS].values}
        ch = find(g, "wheel/channels")
        channels, inputs = {}, {}
        if ch is not None:
            for n, v in zip(ch.name, ch.position):
                if n.startswith("input/"):
                    k, x = _from_si(n[len("input/"):], v)
                    inputs[k] = x
                else:
                    k, x = _from_si(n, v)
                    channels[k] = x
        geo = find(g, "geometry")
        markers = {mk.ns: mk for mk in geo.markers} if geo is not None else {}

        def pts(ns):
            mk = markers.get(ns)
            return [np.array([p.x, p.y, p.z]) * 1e3 for p in mk.points] if mk else []

        hp_pts = pts("hardpoints")
        hardpoints = dict(zip(hp_keys, hp_pts)) if len(hp_pts) == len(hp_keys) else {}
        bush_pts = pts("bushings")
        bushings = {}
        for j, b in enumerate(model.bushings):
            w = find(g, f"bushings/{safe_name(b.name)}")
            if w is None:
                continue
            f = np.array([w.wrench.force.x, w.wrench.force.y, w.wrench.force.z])
            t = np.array([w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z]) * 1e3
            pos = bush_pts[j] if j < len(bush_pts) else np.asarray(b.position_mm, dtype=float)
            bushings[b.name] = BushingState(b.name, pos, np.asarray(b.orientation, dtype=float),
                                            np.zeros(6), f, t, np.asarray(b.orientation) @ f,
                                            np.asarray(b.orientation) @ t)
        rod_pts = pts("spring_rods")
        rods = {}
        for j, r in enumerate(model.spring_rods):
            js = find(g, f"spring_rods/{safe_name(r.name)}")
            if js is None:
                continue
            e1 = rod_pts[2 * j] if 2 * j + 1 < len(rod_pts) else np.zeros(3)
            e2 = rod_pts[2 * j + 1] if 2 * j + 1 < len(rod_pts) else np.zeros(3)
            rods[r.name] = SpringRodState(r.name, float(js.effort[0]), float(js.position[0]) * 1e3,
                                          e1, e2)
        load = find(g, "load")
        load_pts = pts("load")
        from scipy.spatial.transform import Rotation

        q = pose.pose.orientation
        rot = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
        p = pose.pose.position
        lf = np.zeros(3) if load is None else np.array(
            [load.wrench.force.x, load.wrench.force.y, load.wrench.force.z])
        lm = np.zeros(3) if load is None else np.array(
            [load.wrench.torque.x, load.wrench.torque.y, load.wrench.torque.z]) * 1e3
        message = st[STEP_STATUS].message.split(STATUS_MARK)[0]  # without the validity warnings
        out.append(StepRecord(
            index=int(kv.get("index", len(out))), label=kv.get("label", ""),
            phase=kv.get("phase", ""), inputs=inputs, channels=channels,
            converged=kv.get("converged") == "true", iterations=int(kv.get("iterations", 0)),
            substeps=int(kv.get("substeps", 0)), residual_N=float(kv.get("residual_N", "nan")),
            residual_Nmm=float(kv.get("residual_Nmm", "nan")),
            solve_ms=float(kv.get("solve_ms", "nan")),
            message="" if message == "converged" else message,
            wheel_centre_mm=np.array([p.x, p.y, p.z]) * 1e3, wheel_rotation=rot,
            load_point_mm=load_pts[0] if load_pts else np.zeros(3), load_force_N=lf,
            load_moment_Nmm=lm, bushings=bushings, spring_rods=rods, hardpoints_mm=hardpoints,
            chassis_load=np.zeros(6), equilibrium_error=float(kv.get("equilibrium_error", "nan")),
            load_fraction=float(kv.get("load_fraction", "1")),
            warnings=warnings_from_text(kv.get("warnings", "")),
            extra={"row": {v.key: v.value for v in st[ROW_STATUS].values}} if ROW_STATUS in st
            else {}))
    return out


def render_rerun(path: str | Path, out: str | Path, *, exaggerate: float = 20.0) -> int:
    """Write a Rerun recording ``out`` from the recording at ``path``; returns steps drawn."""
    from virtual_kc.model.loading import model_from_text
    from virtual_kc.model.sources import corner_texts
    from virtual_kc.sinks.mcap_reader import read_attachments
    from virtual_kc.sinks.rerun_sink import RerunSink

    rec = recording_path(path)
    att = {a.name: a for a in read_attachments(rec, recover=True)}
    if "model.yaml" not in att:
        raise ValueError(f"{path}: no model.yaml attachment: not a virtual_kc recording")
    model = model_from_text(att["model.yaml"].data.decode("utf-8"), file="model.yaml",
                            corner_texts=corner_texts({n: a.data.decode("utf-8") for n, a in att.items()}))
    steps = steps_from_recording(load_recording(rec), model)
    with RerunSink(mode="file", path=Path(out), design=design_geometry(model),
                   exaggerate=exaggerate, recording_name=f"replay of {Path(path).name}") as sink:
        for s in steps:
            sink.write(s)
    return len(steps)


# ------------------------------------------------------------------------------------------------
# main
# ------------------------------------------------------------------------------------------------

def main(argv: list[str] | None = None, prog: str = PROG) -> int:
    if argv is None:
        argv = sys.argv[1:]
    argv = list(argv)
    args = build_parser(prog).parse_args(strip_ros_args(argv))

    def on_term(signum, frame):
        raise _Terminated()

    previous = signal.signal(signal.SIGTERM, on_term)
    try:
        rec = recording_path(args.path)
        if not rec.exists():
            print(f"{prog}: error: {args.path}: no such file or directory", file=sys.stderr)
            return 2
        if args.rerun:
            n = render_rerun(rec, args.rerun)
            print(f"{prog}: wrote {args.rerun} ({n} steps)", flush=True)
            if not args.publish:
                return 0
        msgs = load_recording(rec, args.topics)
        if not msgs:
            print(f"{prog}: error: {args.path}: no messages"
                  + (f" on {' '.join(args.topics)}" if args.topics else ""), file=sys.stderr)
            return 2
        return _publish_main(prog, argv, args, msgs)
    except _Terminated:
        return 143
    except KeyboardInterrupt:
        return 130
    except (ValueError, OSError, LookupError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)


def _publish_main(prog: str, argv: list[str], args: argparse.Namespace, msgs: list) -> int:
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    configure_discovery()  # before rclpy.init(): subscribers already running match at once
    rclpy.init(args=[prog] + argv, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node("replay")
        try:
            n = publish_recording(node, msgs, rate=args.rate, loop=args.loop,
                                  wait_for_subscribers=args.wait_for_subscribers,
                                  wait_timeout_s=args.wait_timeout)
            print(f"{prog}: published {n} messages", flush=True)
            return 0
        except TimeoutError as e:
            print(f"{prog}: error: {e}", file=sys.stderr)
            return 2
        except ExternalShutdownException:
            return 130
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
