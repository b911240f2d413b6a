"""The plant profile's message: one ``sensor_msgs/msg/JointState`` per command on ``plant``.

``header.stamp`` is the command's stamp, ``header.frame_id`` ``vehicle``, ``name`` the names of
:func:`virtual_kc.kc.plant.plant_names` (the same every message), ``position`` the plant vector in
that order (status first), ``velocity`` and ``effort`` empty. docs/live_rig.md, "The plant
profile", documents the names.

:class:`PlantPacker` writes the CDR bytes (ROS 2 ``CDR_LE``, as :mod:`virtual_kc.sinks.cdr`)
without a message object: everything but the stamp and the floats is encoded once, and a
message is one copy of that template with the stamp and the values packed into it (two
``struct``/buffer writes in C). tests/test_plant.py checks the bytes against rclpy's reading.
:func:`decode_plant` reads one back (without rclpy).
"""
from __future__ import annotations

import struct

import numpy as np

from .cdr import decode_joint_state

PLANT_TOPIC = "plant"
PLANT_MSGTYPE = "sensor_msgs/msg/JointState"
FRAME_ID = "vehicle"

_ENCAPSULATION = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_STAMP = struct.Struct("<iI")


def _pad(b: bytearray, n: int) -> None:
    """Align ``b`` to ``n`` bytes counted from the end of the encapsulation header."""
    b += bytes(-(len(b) - 4) % n)


def _string(b: bytearray, s: str) -> None:
    raw = s.encode("utf-8")
    _pad(b, 4)
    b += _U32.pack(len(raw) + 1) + raw + b"\x00"


class PlantPacker:
    """The CDR of plant messages with the names ``names``: :meth:`pack` ``(stamp_ns, values)``."""

    def __init__(self, names, frame_id: str = FRAME_ID):
        self.names = tuple(names)
        n = len(self.names)
        b = bytearray(_ENCAPSULATION)
        b += bytes(8)  # header.stamp: packed per message
        _string(b, frame_id)
        _pad(b, 4)
        b += _U32.pack(n)
        for name in self.names:
            _string(b, name)
        _pad(b, 4)
        b += _U32.pack(n)
        _pad(b, 8)
        self._values_at = len(b)
        b += bytes(8 * n)
        b += _U32.pack(0) + _U32.pack(0)  # velocity[], effort[]: empty
        self._template = bytes(b)
        self._buf = bytearray(b)
        self._n = n
        self._view = np.frombuffer(self._buf, dtype="<f8", count=n, offset=self._values_at)

    def pack(self, stamp_ns: int, values) -> bytes:
        """The message's bytes: ``values`` (``len(names)`` floats, e.g. PlantSolver.values) with
        the stamp ``stamp_ns`` (ns, >= 0)."""
        _STAMP.pack_into(self._buf, 4, stamp_ns // 1_000_000_000, stamp_ns % 1_000_000_000)
        self._view[:] = values
        return bytes(self._buf)


def decode_plant(data) -> tuple:
    """``(stamp_ns, names, values)`` of a plant message's bytes (little-endian CDR)."""
    fields = decode_joint_state(data)
    if fields is None:
        raise ValueError("not a little-endian CDR sensor_msgs/JointState")
    sec, nanosec, names, values = fields
    return sec * 1_000_000_000 + nanosec, tuple(names), np.asarray(values, dtype=float)


__all__ = ["PLANT_TOPIC", "PLANT_MSGTYPE", "PlantPacker", "decode_plant"]
