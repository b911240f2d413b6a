"""``rig --live --profile plant``: one compact answer per command, the full answer every N-th.

The ROS plumbing of the plant profile (docs/live_rig.md, "The plant profile"): the physics is
:class:`virtual_kc.kc.plant.PlantSolver`, the message :class:`virtual_kc.sinks.plant.PlantPacker`.

Per command (``sensor_msgs/JointState`` on ``command``, read as :class:`~virtual_kc.ros.live.LiveRig`
reads it): parse and check it, solve it warm-started, publish ONE ``sensor_msgs/JointState`` on
``plant`` stamped with the command's stamp (status, every wheel's pose, the six wheel channels),
then record the command and that answer in the run's MCAP (batched to the recorder process). Every
``full_every``-th answer (index 0, N, 2N, ...) also gets the full answer of the full profile (every
per-step topic, ``status`` with its row, the CSV row and the recording), made from that command's
own solve. A refused command gets a plant answer of status ``rejected`` and the full profile's
ERROR ``status`` with the reason; one without equilibrium a plant answer ``not converged`` (and,
when it falls on a full answer, the usual ERROR ``virtual_kc/step`` status).
"""
from __future__ import annotations

import os
import queue
import sys
import threading

from virtual_kc.ros.live import DEFAULT_GEOMETRY_RATE_HZ, LiveRig
from virtual_kc.sinks.ros_topics import LIVE_DEPTH, live_qos
from virtual_kc.sinks.plant import PLANT_MSGTYPE, PLANT_TOPIC, PlantPacker

DEFAULT_FULL_EVERY = 10
#: sys.setswitchinterval of a threaded plant rig: how long the full answers' thread may keep the
#: interpreter from a command that arrived
SWITCH_INTERVAL_S = 0.0002


class PlantRig(LiveRig):
    """The live session of the plant profile (see the module docstring); ``full_every``: the
    full answer of every N-th answered command."""

    def __init__(self, node, *, model, run_dir, wheel_pad: bool = False,
                 geometry_rate_hz: float = DEFAULT_GEOMETRY_RATE_HZ, mcap: bool = True,
                 full_every: int = DEFAULT_FULL_EVERY, threaded: bool = True):
        from virtual_kc.kc.plant import PlantSolver

        if int(full_every) < 1:
            raise ValueError(f"full_every must be >= 1, got {full_every}")
        self.full_every = int(full_every)
        # the full answers' topics keep 1 s of them at the command rate LIVE_DEPTH is sized for (the
        # plant topic keeps LIVE_DEPTH answers): LIVE_DEPTH full answers of ~15 kB each would hold
        # 15 MB more, filling over LIVE_DEPTH x full_every commands (10 s at 1 kHz)
        super().__init__(node, model=model, run_dir=run_dir, wheel_pad=wheel_pad,
                         geometry_rate_hz=geometry_rate_hz, mcap=mcap,
                         metadata={"profile": "plant", "full_every": str(self.full_every)},
                         depth=max(1, LIVE_DEPTH // self.full_every))
        self.plant_qos = live_qos()
        self.plant = PlantSolver(model, wheel_pad=wheel_pad)
        self.packer = PlantPacker(self.plant.names)
        self.plant_publisher = None
        self.full_answers = 0
        # the full answers are made and written by a thread of their own (``threaded``), so that
        # a command arriving meanwhile is answered at once; the MCAP sink is shared: one lock
        self.threaded = bool(threaded)
        self._mcap_lock = threading.Lock()
        self._full = queue.SimpleQueue()
        self._worker = None
        self._closing = False
        # set while no command is being handled: the full answers' thread waits for it between
        # the parts of a full answer, so a command has the interpreter to itself
        self._idle = threading.Event()
        self._idle.set()

    @staticmethod
    def options_of(s: dict) -> dict:
        # VIRTUAL_KC_PLANT_THREAD=0: the full answers on the command thread (for measuring)
        return {"full_every": s.get("full_every", DEFAULT_FULL_EVERY),
                "threaded": os.environ.get("VIRTUAL_KC_PLANT_THREAD", "1") != "0"}

    def open(self) -> None:
        from virtual_kc.sinks.msgdefs import get_message

        # the publisher and its recording first: the subscription (LiveRig.open, last) may
        # deliver a command at once
        self.context.topic_names[PLANT_TOPIC] = self.node.resolve_topic_name(PLANT_TOPIC)
        self.plant_publisher = self.node.create_publisher(get_message(PLANT_MSGTYPE), PLANT_TOPIC,
                                                          self.plant_qos.to_rclpy())
        if self.threaded:
            self._worker = threading.Thread(target=self._full_worker, name="plant-full", daemon=True)
            self._worker.start()
            # a command waiting for the interpreter gets it within this, not the default 5 ms
            sys.setswitchinterval(SWITCH_INTERVAL_S)
        super().open()

    def close(self) -> None:
        """Take no more commands, write every full answer still queued, close every output."""
        from virtual_kc.signals import hold_signals

        with hold_signals():  # a second Ctrl-C does not cut the closing short
            with self._lock:  # no command in flight after this
                self._closing = True
            if self._worker is not None:
                self._full.put(None)
                self._worker.join()
                self._worker = None
            super().close()
            if self.plant_publisher is not None:
                try:
                    self.plant_publisher.wait_for_all_acked(_duration(2.0))
                    self.node.destroy_publisher(self.plant_publisher)
                except Exception:  # noqa: BLE001 - the context is already gone
                    pass
                self.plant_publisher = None

    # -- one command ----------------------------------------------------------------------------
    def _handle(self, data: bytes) -> None:
        self._idle.clear()
        try:
            self._handle_command(data)
        finally:
            self._idle.set()

    def _handle_command(self, data: bytes) -> None:
        from virtual_kc.kc.live import CommandError
        from virtual_kc.kc.plant import SOLVED

        with self._lock:
            command = None if self._closing else self.take_command(data)
            if command is None:
                return
            count, stamp, names, positions = command
            plant = self.plant
            try:
                inputs = plant.parse(names, positions)
            except CommandError as e:
                self._reject(stamp, data, str(e), count)
                return
            index = plant.index
            try:
                status, res = plant.solve(inputs)
            except Exception as e:  # noqa: BLE001 - a solver exception: report it, keep serving
                self._reject(stamp, data, f"command: the solver raised {type(e).__name__}: {e}", count)
                return
            self._publish_plant(stamp)  # the answer a simulator waits for
            if self.mcap is not None:
                with self._mcap_lock:
                    self._record_command(stamp, data)
                    self.mcap.write_serialized(PLANT_TOPIC, PLANT_MSGTYPE, self._last_cdr, stamp,
                                               self.plant_qos)
            if status == SOLVED:
                self.answered += 1
            else:
                self.failed += 1
            if index % self.full_every == 0:  # the full answer, from this very solve
                if self._worker is not None:
                    self._full.put((index, stamp, inputs, res))
                else:
                    self._write_full(index, stamp, inputs, res)

    def _write_full(self, index: int, stamp: int, inputs, res) -> None:
        """The full answer of answer ``index`` (its own solve ``res``): every per-step topic, the
        recording and the CSV row, as the full profile gives it."""
        wait = self._idle.wait if self._worker is not None else _no_wait
        self.clock.set(index, stamp)
        step = self.plant.record(index, inputs, res)
        wait()
        self.ros.write(step)
        if self.mcap is not None:
            wait()
            with self._mcap_lock:
                self.mcap.write(step)
        wait()
        self.csv.write(step)
        self.full_answers += 1

    def _full_worker(self) -> None:
        while True:
            item = self._full.get()
            if item is None:
                return
            try:
                self._write_full(*item)
            except Exception as e:  # noqa: BLE001 - log it, keep serving (as LiveRig.handle)
                import traceback

                self.node.get_logger().error(f"plant: the full answer {item[0]} failed: {type(e).__name__}: "
                                             f"{e}\n{traceback.format_exc()}")

    _last_cdr = b""

    def _publish_plant(self, stamp: int) -> None:
        cdr = self._last_cdr = self.packer.pack(stamp, self.plant.values)
        self.plant_publisher.publish(cdr)

    def _reject(self, stamp, data: bytes, message: str, count: int) -> None:
        """A refused command: its plant answer (status rejected), then the full profile's ERROR
        status with the reason."""
        import time

        self.plant.reject()
        t = time.time_ns() if stamp is None else stamp
        self._publish_plant(t)
        with self._mcap_lock:
            if self.mcap is not None:
                self.mcap.write_serialized(PLANT_TOPIC, PLANT_MSGTYPE, self._last_cdr, t, self.plant_qos)
            super()._reject(t, data, message, count)


def _no_wait() -> bool:
    return True


def _duration(seconds: float):
    from rclpy.duration import Duration

    return Duration(nanoseconds=int(seconds * 1e9))


__all__ = ["PlantRig", "DEFAULT_FULL_EVERY"]
