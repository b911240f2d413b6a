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

from virtual_kc.ros.live import DEFAULT_GEOMETRY_RATE_HZ, LiveRig

DEFAULT_FULL_EVERY = 10


class PlantRig(LiveRig):
    """The live session of the plant profile (see the module docstring); ``full_every``: the
    full answer of every N-th answered command."""

    def __init__(self, node, *, model, run_dir, wheel_pad: bool = False,
                 geometry_rate_hz: float = DEFAULT_GEOMETRY_RATE_HZ, mcap: bool = True,
                 full_every: int = DEFAULT_FULL_EVERY):
        from virtual_kc.kc.plant import PlantSolver
        from virtual_kc.sinks.plant import PlantPacker

        if int(full_every) < 1:
            raise ValueError(f"full_every must be >= 1, got {full_every}")
        self.full_every = int(full_every)
        super().__init__(node, model=model, run_dir=run_dir, wheel_pad=wheel_pad,
                         geometry_rate_hz=geometry_rate_hz, mcap=mcap,
                         metadata={"profile": "plant", "full_every": str(self.full_every)})
        self.plant = PlantSolver(model, wheel_pad=wheel_pad)
        self.packer = PlantPacker(self.plant.names)
        self.plant_publisher = None
        self.full_answers = 0

    @staticmethod
    def options_of(s: dict) -> dict:
        return {"full_every": s.get("full_every", DEFAULT_FULL_EVERY)}

    def open(self) -> None:
        from virtual_kc.sinks.plant import PLANT_MSGTYPE, PLANT_TOPIC
        from virtual_kc.sinks.msgdefs import get_message

        # the publisher and its recording first: the subscription (LiveRig.open, last) may
        # deliver a command at once
        self.context.topic_names[PLANT_TOPIC] = self.node.resolve_topic_name(PLANT_TOPIC)
        self.plant_publisher = self.node.create_publisher(get_message(PLANT_MSGTYPE), PLANT_TOPIC,
                                                          self.ros.qos.to_rclpy())
        super().open()

    def close(self) -> None:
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
        from rclpy.serialization import deserialize_message

        from virtual_kc.kc.live import CommandError
        from virtual_kc.kc.plant import SOLVED
        from virtual_kc.sinks.cdr import decode_joint_state

        with self._lock:
            if not self._open:
                return
            self.received += 1
            count = self.received
            fields = decode_joint_state(data)
            if fields is None:
                try:
                    msg = deserialize_message(data, self._JointState)
                except Exception as e:  # noqa: BLE001 - a malformed message must not end the rig
                    self._reject(None, data, f"command: not a sensor_msgs/JointState ({e})", count)
                    return
                fields = (msg.header.stamp.sec, msg.header.stamp.nanosec, msg.name, msg.position)
            sec, nanosec, names, positions = fields
            stamp = None if sec < 0 else int(sec) * 1_000_000_000 + int(nanosec)
            if stamp is None:
                self._reject(None, data, "command: found a negative header.stamp; expected the "
                                         "command's time (UNIX epoch, sec >= 0)", count)
                return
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
            self._record_command(stamp, data)
            if self.mcap is not None:
                self.mcap.write_serialized(self._plant_topic, self._plant_type, self._last_cdr, stamp, self.ros.qos)
            if status == SOLVED:
                self.answered += 1
            else:
                self.failed += 1
            if index % self.full_every == 0:  # the full answer, from this very solve
                self.clock.set(index, stamp)
                step = plant.record(index, inputs, res)
                self.ros.write(step)
                if self.mcap is not None:
                    self.mcap.write(step)
                self.csv.write(step)
                self.full_answers += 1

    _plant_topic = "plant"
    _plant_type = "sensor_msgs/msg/JointState"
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
        if self.mcap is not None:
            self.mcap.write_serialized(self._plant_topic, self._plant_type, self._last_cdr, t, self.ros.qos)
        super()._reject(stamp, data, message, count)


def _duration(seconds: float):
    from rclpy.duration import Duration

    return Duration(nanoseconds=int(seconds * 1e9))


__all__ = ["PlantRig", "DEFAULT_FULL_EVERY"]
