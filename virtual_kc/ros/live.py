"""``rig --live``: the rig as a plant model. Commands in on ``command``, equilibria out.

The ROS plumbing only: the physics is :class:`virtual_kc.kc.live.LiveSolver` (command names,
validation, warm-started solve, StepRecord) and the outputs are the run pipeline's sinks
(:class:`~virtual_kc.sinks.ros_sink.RosPublisherSink`, :class:`~virtual_kc.sinks.mcap_sink.McapSink`,
:class:`~virtual_kc.sinks.csv_sink.CsvSink`) over the same StepRecord stream. docs/live_rig.md
documents the topics, names, QoS and figures.

Per command (a ``sensor_msgs/JointState`` on ``command``, handled in the executor's thread as it
arrives): parse and check it, solve it, publish the answer on the per-step topics stamped with the
command's ``header.stamp`` (``wheel/pose`` as soon as the equilibrium is found and passes the
global equilibrium check, before the rest of the record is made; then ``wheel/channels``; then the
rest, ``geometry`` at most ``geometry_rate`` times a second of command stamps), then record the
command and the answer in the run folder's MCAP and the answer's row in ``results.csv``. A command that is not valid, or that
raises in the solver, gets a ``status`` of level ERROR (``virtual_kc/command``, the reason) and
changes nothing; one that does not converge gets the usual ERROR ``virtual_kc/step`` status and
the next command starts again from the last converged state.

Ctrl-C (SIGINT) and SIGTERM end the session in the main thread: the command being handled is
finished, no further command is taken, and every output is closed (MCAP finished with its
summary and ``metadata.yaml``, ``results.csv`` renamed from ``.partial``); exit 130 / 143.
"""
from __future__ import annotations

import collections
import sys
import threading
import time
from pathlib import Path

PROG = "rig"
#: The MCAP chunk is closed (handed to the OS) when it is this old: at most this much of a
#: session is lost on SIGKILL, and the per-command path does not compress a chunk every command.
MCAP_FLUSH_S = 0.1
DEFAULT_GEOMETRY_RATE_HZ = 20.0


def _stamp_ns(sec: int, nanosec: int) -> int | None:
    """A command's ``header.stamp`` in ns; None for a negative one (not a time)."""
    if sec < 0:
        return None
    return int(sec) * 1_000_000_000 + int(nanosec)


class LiveRig:
    """The live session of one node: the solver, the sinks and the command subscription.

    ``handle(data)`` takes one serialized command (the subscription's callback); ``close()`` stops
    taking commands and closes every output. Thread-safe: a command is handled completely, or not
    at all, before ``close()`` goes on."""

    def __init__(self, node, *, model, run_dir: Path, wheel_pad: bool = False,
                 geometry_rate_hz: float = DEFAULT_GEOMETRY_RATE_HZ, mcap: bool = True,
                 metadata: dict | None = None, depth: int | None = None):
        from rclpy.serialization import deserialize_message  # noqa: F401 - fail early without ROS
        from sensor_msgs.msg import JointState

        from virtual_kc.kc.live import LiveSolver
        from virtual_kc.sinks.csv_sink import CsvSink
        from virtual_kc.sinks.mcap_sink import forwarding_mcap_sink, make_mcap_sink
        from virtual_kc.sinks.ros_messages import PublishContext, layout_of_model
        from virtual_kc.sinks.ros_setup import setup_text
        from virtual_kc.sinks.ros_topics import COMMAND_TOPIC, CommandClock, command_qos, live_qos, topic_specs
        from virtual_kc.sinks.ros_sink import RosPublisherSink

        self.node = node
        self.solver = LiveSolver(model, wheel_pad=wheel_pad)
        self.run_dir = Path(run_dir)
        self._JointState = JointState
        self.clock = CommandClock()
        period = int(round(1e9 / geometry_rate_hz)) if geometry_rate_hz and geometry_rate_hz > 0 else 0
        self.context = ctx = PublishContext(namespace=node.get_namespace(), clock=self.clock,
                                            geometry_period_ns=period)
        for spec in topic_specs([b.name for b in model.bushings], [r.name for r in model.spring_rods]):
            ctx.topic_names[spec.name] = node.resolve_topic_name(spec.name)
        ctx.topic_names[COMMAND_TOPIC] = node.resolve_topic_name(COMMAND_TOPIC)
        setup = setup_text(model, self.solver.sequence)
        qos = live_qos() if depth is None else live_qos(depth)  # depth: the answers' history (LIVE_DEPTH)
        self.command_qos = command_qos()
        # n_steps=0: a session of unknown length (status progress "k", not "k/n"); the same value
        # for both sinks, so that they share each step's serialized messages
        self._layout = layout_of_model(model)
        self.ros = RosPublisherSink(node, model=model, n_steps=0, setup=setup, context=ctx,
                                    qos=qos, first=("wheel/pose", "wheel/channels"),
                                    ack_timeout_s=2.0)
        self.sinks = [self.ros]
        self.mcap = None
        self.recorder = None  # the side process that writes the MCAP
        if mcap:
            kw = dict(setup=setup, qos=qos, n_steps=0, flush_every=1 << 62, flush_interval_s=MCAP_FLUSH_S,
                      extra_metadata={"live": "true", "n_steps": "",
                                      "stamp": "the header.stamp of the command answered",
                                      **(metadata or {})})
            self.recorder = _start_recorder()
            if self.recorder is not None:
                # the answers' bytes, serialized here for the topics, are written and compressed
                # into chunks there: off the command path (docs/live_rig.md "The run folder")
                self.mcap = forwarding_mcap_sink(self.recorder, self.run_dir, model=model,
                                                 sequence=self.solver.sequence, context=ctx, **kw)
            else:
                self.mcap = make_mcap_sink(self.run_dir, model, self.solver.sequence, context=ctx, **kw)
            self.sinks.append(self.mcap)
        self.csv = CsvSink(self.run_dir / "results.csv")
        self.sinks.append(self.csv)
        self._lock = threading.Lock()
        self._open = False
        self.received = self.answered = self.rejected = self.failed = 0
        # how long each command took in handle() (solve, publish, record), the last 10,000
        self.handle_ms = collections.deque(maxlen=10_000)
        self.subscription = None

    @staticmethod
    def options_of(s: dict) -> dict:
        """The keyword arguments of this profile's rig from the rig's settings (none here)."""
        return {}

    # -- lifecycle ------------------------------------------------------------------------------
    def warm_up(self) -> None:
        """Solve and serialize one command of the design load on a throwaway solver: loads the
        compiled kernels and the message classes before the first real command (its solve would
        otherwise take about a second)."""
        from virtual_kc.kc.live import LiveSolver
        from virtual_kc.sinks.ros_messages import PublishContext, layout_of_model

        step = LiveSolver(self.solver.model, wheel_pad=self.solver.wheel_pad).step([], [])
        PublishContext().serialized_for(step, n_steps=0, **layout_of_model(self.solver.model))

    def open(self) -> None:
        from virtual_kc.sinks.ros_topics import COMMAND_TOPIC

        opened = []
        try:
            for s in self.sinks:
                s.open()
                opened.append(s)
        except BaseException:
            for s in reversed(opened):
                s.close()
            self._close_recorder()
            raise
        if self.mcap is not None:
            self.mcap.register_topics([(COMMAND_TOPIC, "sensor_msgs/msg/JointState", self.command_qos)])
        self._open = True
        # the subscription last: a command never finds the outputs closed
        self.subscription = self.node.create_subscription(
            self._JointState, COMMAND_TOPIC, self.handle, self.command_qos.to_rclpy(), raw=True)

    def close(self) -> None:
        """Take no more commands; close every output (the MCAP last but one: it records the
        outcome; the CSV is renamed from ``.partial``). Idempotent."""
        from virtual_kc.signals import hold_signals

        with hold_signals():  # a second Ctrl-C does not cut the closing short
            with self._lock:
                if not self._open:
                    return
                self._open = False
            if self.subscription is not None:
                try:
                    self.node.destroy_subscription(self.subscription)
                except Exception:  # noqa: BLE001 - the context is already gone
                    pass
            exc = sys.exc_info()
            for s in self.sinks:
                try:
                    if hasattr(s, "__exit__"):
                        s.__exit__(*exc)
                    else:
                        s.close()
                except Exception as e:  # noqa: BLE001 - close the others; say it
                    print(f"{PROG}: live: closing {type(s).__name__} failed: {e}", file=sys.stderr)
            self._close_recorder()

    def _close_recorder(self) -> None:
        if self.recorder is not None:
            self.recorder.close()  # after its sink: the MCAP is finished by then

    # -- one command ----------------------------------------------------------------------------
    def handle(self, data: bytes) -> None:
        """The subscription callback: one serialized ``sensor_msgs/JointState``. Never raises (an
        exception here would end the executor's thread, and with it the serving): an unexpected
        error is logged and the rig goes on with the next command."""
        t0 = time.perf_counter()
        try:
            self._handle(data)
            self.handle_ms.append(1e3 * (time.perf_counter() - t0))
        except Exception as e:  # noqa: BLE001 - see above
            import traceback

            self.node.get_logger().error(f"live: command {self.received} failed: {type(e).__name__}: "
                                         f"{e}\n{traceback.format_exc()}")

    def _handle(self, data: bytes) -> None:
        from virtual_kc.kc.live import CommandError

        with self._lock:
            command = self.take_command(data)
            if command is None:
                return
            count, stamp, names, positions = command
            try:
                inputs = self.solver.parse(names, positions)
            except CommandError as e:
                self._reject(stamp, data, str(e), count)
                return
            self.clock.set(self.solver.index, stamp)
            early = []  # the wheel poses published as soon as the equilibrium was checked
            try:
                step = self.solver.solve(inputs, defer_compliance=True,
                                         on_equilibrium=lambda index, res: early.extend(self._publish_poses(index, res)))
                self.ros.write_first(step)  # the channels (the poses went out already)
                step = self.solver.with_compliance(step)
            except Exception as e:  # noqa: BLE001 - a solver exception: report it, keep serving
                self._reject(stamp, data, f"command: the solver raised {type(e).__name__}: {e}",
                             count)
                return
            self.ros.write(step)  # the rest of the answer; then the records, off its latency
            self._record_command(stamp, data)
            if self.mcap is not None:
                self.mcap.write(step)
                if early and not step.ok:
                    # published, but the record is not (a non-finite channel): the recording
                    # still holds every message that went out
                    for rel, msgtype, cdr in early:
                        self.mcap.write_serialized(rel, msgtype, cdr, stamp)
            self.csv.write(step)
            if step.ok:
                self.answered += 1
            else:
                self.failed += 1

    def take_command(self, data: bytes):
        """With the lock held: ``(count, stamp_ns, names, positions)`` of a command to answer
        (``count``: the commands received, this one included), or None when the rig is closed or
        the command was refused (:meth:`read_command`)."""
        if not self._open:
            return None
        self.received += 1
        count = self.received
        command = self.read_command(data, count)
        return None if command is None else (count, *command)

    def read_command(self, data: bytes, count: int):
        """``(stamp_ns, names, positions)`` of a serialized command, or None after refusing it
        (not a JointState, a negative stamp). Read straight from the CDR (the same values as
        rclpy's message); anything that reader does not take (big endian, malformed, ...) goes
        through rclpy as before."""
        from rclpy.serialization import deserialize_message

        from virtual_kc.sinks.cdr import decode_joint_state

        fields = decode_joint_state(data)
        if fields is None:
            try:
                msg = deserialize_message(data, self._JointState)
            except Exception as e:  # noqa: BLE001 - a malformed message must not end the rig
                self._reject(None, data, f"command: not a sensor_msgs/JointState ({e})", count)
                return None
            fields = (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.name, msg.position)
        sec, nanosec, names, positions = fields
        stamp = _stamp_ns(sec, nanosec)
        if stamp is None:
            self._reject(None, data, "command: found a negative header.stamp; expected the "
                                     "command's time (UNIX epoch, sec >= 0)", count)
            return None
        return stamp, names, positions

    def _publish_poses(self, index: int, res) -> list:
        """Publish the wheel poses of an equilibrium found and checked (LiveSolver's
        ``on_equilibrium``), before its record is made: the answer a bench waits for."""
        poses = self.context.serialized_poses(index, res.wheel_centre_mm, res.wheel_rotation, res.wheel_states,
                                              **self._layout)
        self.ros.publish_early(index, poses)
        return poses

    def _record_command(self, stamp: int, data: bytes) -> None:
        from virtual_kc.sinks.ros_topics import COMMAND_TOPIC

        if self.mcap is not None:
            self.mcap.write_serialized(COMMAND_TOPIC, "sensor_msgs/msg/JointState", data, stamp,
                                       self.command_qos)

    def _reject(self, stamp: int | None, data: bytes, message: str, count: int) -> None:
        from rclpy.serialization import serialize_message

        from virtual_kc.sinks.ros_messages import command_status_message
        from virtual_kc.sinks.ros_topics import STATUS_TOPIC

        self.rejected += 1
        t = time.time_ns() if stamp is None else stamp
        status = command_status_message(stamp=t, message=message,
                                        values=[("command", count), ("stamp_ns", t),
                                                ("answers", self.solver.index)])
        cdr = serialize_message(status)
        self.ros.publish_serialized(STATUS_TOPIC, cdr)
        self._record_command(t, data)
        if self.mcap is not None:
            self.mcap.write_serialized(STATUS_TOPIC, "diagnostic_msgs/msg/DiagnosticArray", cdr, t)
        self.node.get_logger().warn(message)


def _start_recorder():
    """The side process that records the live session's MCAP, or None if it cannot start (the
    rig then records in its own process, as before)."""
    from virtual_kc.sinks.side_process import SideProcess, SideProcessError

    try:
        return SideProcess(("virtual_kc.sinks.mcap_sink",), name="live recorder")
    except (OSError, SideProcessError):
        return None


def run_live(node, s: dict, rig_class=LiveRig) -> int:
    """Serve commands until SIGINT/SIGTERM (KeyboardInterrupt / RunTerminated propagate to the
    rig's ``main``, which exits 130 / 143 once everything here is closed)."""
    from virtual_kc.apps.run import copy_text, prepare_run_dir, default_run_dir, write_model_files
    from virtual_kc.model.loading import load_model
    from virtual_kc.kc.sequence import DEFAULT_MODEL

    log = node.get_logger()
    model = load_model(s["model"] or DEFAULT_MODEL)
    run_dir = Path(s["out"]) if s["out"] else default_run_dir("live")
    prepare_run_dir(run_dir, s["force"])
    rig = rig_class(node, model=model, run_dir=run_dir, wheel_pad=s.get("wheel_pad", False),
                    geometry_rate_hz=s.get("geometry_rate", DEFAULT_GEOMETRY_RATE_HZ),
                    mcap=not s["no_mcap"], **rig_class.options_of(s))
    write_model_files(run_dir, model)
    copy_text(run_dir / "sequence.yaml", rig.solver.sequence.text, "the live session's inputs")
    rig.warm_up()
    rig.open()
    topic = rig.context.topic("command")
    log.info(f"live: {model.name}, commands on {topic} ({', '.join(rig.solver.names)})")
    print(f"{PROG}: live: ready, commands on {topic}; run folder {run_dir}", flush=True)
    try:
        while True:
            time.sleep(0.2)
    finally:
        rig.close()
        print(f"{PROG}: live: {rig.received} commands, {rig.answered} answered, {rig.failed} not "
              f"converged, {rig.rejected} rejected; run folder {run_dir}", flush=True)
        if rig.handle_ms:
            ms = sorted(rig.handle_ms)
            print(f"{PROG}: live: per command in the rig (solve, publish, record): median "
                  f"{ms[len(ms) // 2]:.2f} ms, p99 {ms[min(len(ms) - 1, int(0.99 * len(ms)))]:.2f} ms, "
                  f"max {ms[-1]:.2f} ms", flush=True)


__all__ = ["LiveRig", "run_live", "MCAP_FLUSH_S", "DEFAULT_GEOMETRY_RATE_HZ"]
