"""CDR bytes of the rig's per-step messages, written straight from their plain data.

:func:`virtual_kc.sinks.ros_messages.step_parts` is the one mapping of a StepRecord to the rig's
messages; :func:`~virtual_kc.sinks.ros_messages.step_messages` turns it into message objects, and
this module into the serialized bytes the live topics and the recording carry, without building
the objects (about 150 KeyValues, 60 Points and 40 Headers a step) or calling rclpy's serializer:
that was most of a step's output cost (docs/live_rig.md, "Per-step output cost").

Encoding: ROS 2's ``CDR_LE`` (XCDR1, little endian, the 4-byte encapsulation header
``00 01 00 00``), every primitive aligned to its size from the end of that header, strings as a
uint32 length (with the terminating NUL) and the bytes, sequences as a uint32 count and the
elements; padding bytes are zero (rclpy leaves them uninitialised) and nothing follows the last
field. tests/test_cdr.py checks every topic of every bundled model against rclpy: the bytes
deserialize to the very messages ``step_messages`` makes, and rosbags reads them.

One reader too: :func:`decode_joint_state`, the live rig's command (``sensor_msgs/JointState``)
read from its bytes, checked against rclpy's reading by the same tests.
"""
from __future__ import annotations

import struct
from typing import Iterable

import numpy as np

__all__ = ["encode_part", "encode_parts", "decode_joint_state", "MSGTYPES"]

MSGTYPES = {"status": "diagnostic_msgs/msg/DiagnosticArray", "pose": "geometry_msgs/msg/PoseStamped",
            "joints": "sensor_msgs/msg/JointState", "wrench": "geometry_msgs/msg/WrenchStamped",
            "markers": "visualization_msgs/msg/MarkerArray"}

_ENCAPSULATION = b"\x00\x01\x00\x00"
_U32 = struct.Struct("<I")
_TIME = struct.Struct("<iI")
_F64x3 = struct.Struct("<3d")
_F64x6 = struct.Struct("<6d")
_F64x7 = struct.Struct("<7d")
_F32x4 = struct.Struct("<4f")
_I32x3 = struct.Struct("<3i")
_ZEROS = bytes(8)
_ADD = 0  # visualization_msgs/Marker ADD


class _Buffer:
    """A CDR stream: ``b`` holds the encapsulation header and what was written after it."""

    __slots__ = ("b",)

    def __init__(self) -> None:
        self.b = bytearray(_ENCAPSULATION)

    def align(self, n: int) -> None:
        pad = -(len(self.b) - 4) % n
        if pad:
            self.b += _ZEROS[:pad]

    def u32(self, v: int) -> None:
        self.align(4)
        self.b += _U32.pack(v)

    def string(self, s: str) -> None:
        self.align(4)
        self.b += _string(s)

    def strings(self, items) -> None:
        """A string[] sequence (the names of a JointState: the same every step, encoded once)."""
        self.align(4)
        key = tuple(items)
        e = _STRINGS.get(key)
        if e is None:
            if len(_STRINGS) > 1000:
                _STRINGS.clear()
            e = _STRINGS[key] = _U32.pack(len(key)) + _padded_strings(key)
        self.b += e

    def f64s(self, values) -> None:
        """A float64[] sequence."""
        n = len(values)
        self.u32(n)
        if n:
            self.align(8)
            self.b += struct.pack(f"<{n}d", *values)

    def header(self, stamp, frame: str) -> None:
        self.align(4)
        self.b += _TIME.pack(stamp[0], stamp[1])
        self.b += _string(frame)  # aligned: the stamp is 8 bytes


_PADS = (b"", b"\x00\x00\x00", b"\x00\x00", b"\x00")  # by (position % 4)
_NUL_PADS = tuple(b"\x00" + p for p in _PADS)  # a string's NUL and the padding after it, by (length % 4)

# Strings that are the same every step (frames, marker namespaces, the CSV columns, the channel
# names), encoded once: a CDR string is its uint32 length (with the NUL), its bytes and the NUL.
# Started at a multiple of 4, a string followed by the padding to the next multiple of 4 is a
# function of the string alone, so a run of strings (a string[], KeyValue[]) is the join of
# those, without the last one's padding.
_STRING: dict = {}
_PADDED: dict = {}  # text -> its CDR string and the padding after it
_STRINGS: dict = {}  # tuple of texts -> a string[] (count and elements)


def _encoded(cache: dict, s: str, padded: bool) -> bytes:
    e = cache.get(s)
    if e is None:
        if len(cache) > 10_000:
            cache.clear()
        d = s.encode("utf-8")
        n = len(d) + 1
        e = cache[s] = _U32.pack(n) + d + (_NUL_PADS[n & 3] if padded else b"\x00")
    return e


def _string(s: str) -> bytes:
    return _STRING.get(s) or _encoded(_STRING, s, False)


def _padded(s: str) -> bytes:
    return _PADDED.get(s) or _encoded(_PADDED, s, True)


def _padded_strings(items) -> bytes:
    """Strings one after another from a multiple of 4 (no padding after the last)."""
    if not items:
        return b""
    return b"".join([_padded(t) for t in items[:-1]]) + _string(items[-1])


#: From this many KeyValues on (the ``virtual_kc/row`` status: one per CSV column, about 140), a
#: run of ASCII values is encoded by the compiled :mod:`.cdr_kernel` (the same bytes).
COMPILED_MIN_KEY_VALUES = 32
_KEY_BLOCKS: dict = {}  # keys (tuple) -> (their CDR strings with padding, one uint8 block; offsets)
_KV_KERNEL = []  # [the compiled encoder, or None without numba], imported at the first long run


def _compiled_key_values(b: bytearray, values) -> bool:
    """:func:`_key_values` by the compiled encoder; False (nothing written) if it cannot: no
    numba, or a value that is not ASCII (its UTF-8 length is not its length)."""
    if not _KV_KERNEL:
        from . import cdr_kernel

        _KV_KERNEL.append(cdr_kernel.key_values_kernel if cdr_kernel.AVAILABLE else None)
    kernel = _KV_KERNEL[0]
    if kernel is None:
        return False
    keys = tuple([k for k, _ in values])
    text = "\x00".join([v for _, v in values]) + "\x00"  # each value ended by its NUL
    if not text.isascii() or text.count("\x00") != len(keys):  # a NUL inside a value: as Python does
        return False
    plan = _KEY_BLOCKS.get(keys)
    if plan is None:
        if len(_KEY_BLOCKS) > 100:
            _KEY_BLOCKS.clear()
        blocks = [_padded(k) for k in keys]
        plan = _KEY_BLOCKS[keys] = (np.frombuffer(b"".join(blocks), np.uint8),
                                    np.cumsum([0] + [len(x) for x in blocks], dtype=np.int64))
    # a memoryview: ``bytearray += ndarray`` would be numpy's elementwise add
    b += memoryview(kernel(plan[0], plan[1], np.frombuffer(text.encode("ascii"), np.uint8)))
    return True


def _key_values(b: bytearray, values) -> None:
    """KeyValue[] elements (two strings each) from a multiple of 4, the hot loop of ``status``:
    one join; the keys encoded once. A long run of ASCII values: :func:`_compiled_key_values`."""
    if len(values) >= COMPILED_MIN_KEY_VALUES and _compiled_key_values(b, values):
        return
    out = []
    add = out.append
    pack = _U32.pack
    nul_pads = _NUL_PADS
    padded = _PADDED
    for k, v in values:
        e = padded.get(k)
        add(e if e is not None else _padded(k))
        d = v.encode("utf-8")
        n = len(d) + 1
        add(pack(n))
        add(d)
        add(nul_pads[n & 3])
    if out:
        out[-1] = b"\x00"  # nothing is aligned after the last value
        b += b"".join(out)


def _status(w: _Buffer, data) -> None:
    stamp, statuses = data
    w.header(stamp, "")
    w.u32(len(statuses))
    for level, name, message, hw, values in statuses:
        w.b.append(level)  # octet: no alignment
        w.string(name)
        w.string(message)
        w.string(hw)
        w.u32(len(values))  # KeyValue[]: from a multiple of 4 on
        _key_values(w.b, values)


def _pose(w: _Buffer, data) -> None:
    stamp, frame, p, q = data
    w.header(stamp, frame)
    w.align(8)
    w.b += _F64x7.pack(p[0], p[1], p[2], q[0], q[1], q[2], q[3])


def _joints(w: _Buffer, data) -> None:
    stamp, frame, names, position, velocity, effort = data
    w.header(stamp, frame)
    w.strings(names)
    w.f64s(position)
    w.f64s(velocity)
    w.f64s(effort)


def _wrench(w: _Buffer, data) -> None:
    stamp, frame, f, t = data
    w.header(stamp, frame)
    w.align(8)
    w.b += _F64x6.pack(f[0], f[1], f[2], t[0], t[1], t[2])


_IDENTITY_POSE = _F64x7.pack(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)


def _markers(w: _Buffer, data) -> None:
    """A MarkerArray. Between a marker's stamp and its points, everything but the pose is the
    same every step: the bytes after the stamp up to the pose (frame, namespace, id, type,
    action; their padding depends only on where the stamp ends, modulo 8) and those after the
    pose up to the points' count (scale, color, lifetime, frame_locked and the padding to the
    count: the pose ends 8-aligned, so that padding is always 3) are encoded once."""
    stamp, frame, markers = data
    w.u32(len(markers))
    b = w.b
    t = _TIME.pack(stamp[0], stamp[1])
    mids, ends = _MARKER_MIDS, _MARKER_ENDS
    for ns, mtype, pose, scale, rgba, points in markers:
        pad = -(len(b) - 4) % 4  # the header: 4-aligned
        if pad:
            b += _ZEROS[:pad]
        b += t
        key = ((len(b) - 4) & 7, frame, ns, mtype)
        mid = mids.get(key)
        b += mid if mid is not None else _marker_mid(*key)
        if pose is None:
            b += _IDENTITY_POSE
        else:
            p, q = pose
            b += _F64x7.pack(float(p[0]), float(p[1]), float(p[2]), q[0], q[1], q[2], q[3])
        end = ends.get((scale, rgba))
        b += end if end is not None else _marker_end(scale, rgba)
        pts = np.ascontiguousarray(points, dtype="<f8").reshape(-1, 3) if pose is None else ()
        b += _U32.pack(len(pts))
        if len(pts):  # 8-aligned here: no padding
            b += pts.tobytes()
        b += _MARKER_TAIL  # 4-aligned after the float64 points


_MARKER_MIDS: dict = {}  # (position after the stamp % 8, frame, ns, type) -> bytes up to the pose
_MARKER_ENDS: dict = {}  # (scale, rgba) -> bytes from the pose's end to the points' count


def _marker_mid(q8: int, frame: str, ns: str, mtype: int) -> bytes:
    w = _Buffer()
    w.b += bytes(q8)  # where the stamp ended
    w.b += _string(frame)  # 4-aligned after the stamp
    w.string(ns)
    w.align(4)
    w.b += _I32x3.pack(0, mtype, _ADD)  # id, type, action
    w.align(8)  # the pose
    if len(_MARKER_MIDS) > 1000:
        _MARKER_MIDS.clear()
    e = _MARKER_MIDS[(q8, frame, ns, mtype)] = bytes(w.b[len(_ENCAPSULATION) + q8:])
    return e


def _marker_end(scale, rgba) -> bytes:
    e = (_F64x3.pack(*scale)
         + _F32x4.pack(*rgba)  # color: aligned (4) after the float64s
         + _TIME.pack(0, 0)  # lifetime
         + b"\x00"  # frame_locked
         + b"\x00\x00\x00")  # to the points' count: the pose ended 8-aligned, 49 bytes before
    if len(_MARKER_ENDS) > 1000:
        _MARKER_ENDS.clear()
    _MARKER_ENDS[(tuple(scale), tuple(rgba))] = e
    return e


def _marker_tail() -> bytes:
    """The fields after a Marker's points, always empty (from a multiple of 4 on, which is all
    their alignment asks: no float64 among them)."""
    w = _Buffer()
    w.u32(0)  # colors
    w.string("")  # texture_resource
    w.header((0, 0), "")  # texture: sensor_msgs/CompressedImage
    w.string("")  # texture.format
    w.u32(0)  # texture.data
    w.u32(0)  # uv_coordinates
    w.string("")  # text
    w.string("")  # mesh_resource
    w.string("")  # mesh_file.filename
    w.u32(0)  # mesh_file.data
    w.b.append(0)  # mesh_use_embedded_materials
    return bytes(w.b[len(_ENCAPSULATION):])


_MARKER_TAIL = _marker_tail()


_ENCODERS = {"status": _status, "pose": _pose, "joints": _joints, "wrench": _wrench, "markers": _markers}


def encode_part(kind: str, data) -> bytes:
    """The CDR bytes of one ``step_parts`` entry (``kind``, ``data``)."""
    w = _Buffer()
    _ENCODERS[kind](w, data)
    return bytes(w.b)


def encode_parts(parts: Iterable) -> list:
    """``[(relative_topic, msgtype, cdr_bytes), ...]`` of ``step_parts(...)``, in order."""
    return [(topic, MSGTYPES[kind], encode_part(kind, data)) for topic, kind, data in parts]


# ------------------------------------------------------------------------------------------------
# reading: the live rig's commands (sensor_msgs/JointState)
# ------------------------------------------------------------------------------------------------
def decode_joint_state(data) -> tuple | None:
    """``(stamp_sec, stamp_nanosec, names, positions)`` of a serialized ``sensor_msgs/JointState``
    in little-endian CDR, every field checked: the header, ``name`` (strings NUL-terminated,
    UTF-8), ``position``, ``velocity`` and ``effort`` (float64 sequences, aligned to 8 from the end
    of the encapsulation), nothing cut short. None for anything else (big endian, truncated, a
    string without its NUL or not UTF-8, ...): the caller deserializes the message with rclpy
    then, which accepts or rejects it as before. Where this reads a message, rclpy reads the same
    values (tests/test_cdr.py): it is the live rig's command path without rclpy's message object
    (about 50 us a command)."""
    try:
        if len(data) < 16 or data[0] != 0 or data[1] != 1:
            return None
        mv = memoryview(data)
        end = len(mv)
        sec, nanosec = _TIME.unpack_from(mv, 4)  # header.stamp
        (n,) = _U32.unpack_from(mv, 12)
        o = 16 + n
        if _text(mv, 16, n, end) is None:  # frame_id: read only to check it
            return None
        # name: count, then each string (aligned to 4)
        o += -(o - 4) & 3
        if o + 4 > end:
            return None
        (count,) = _U32.unpack_from(mv, o)
        o += 4
        names = []
        for _ in range(count):
            o += -(o - 4) & 3
            if o + 4 > end:
                return None
            (n,) = _U32.unpack_from(mv, o)
            o += 4
            name = _text(mv, o, n, end)
            if name is None:
                return None
            names.append(name)
            o += n
        arrays = []
        for _ in range(3):  # position, velocity, effort
            o += -(o - 4) & 3
            if o + 4 > end:
                return None
            (count,) = _U32.unpack_from(mv, o)
            o += 4
            if count:
                o += -(o - 4) & 7
                if o + 8 * count > end:
                    return None
                arrays.append(struct.unpack_from(f"<{count}d", mv, o))
                o += 8 * count
            else:
                arrays.append(())
        return sec, nanosec, names, list(arrays[0])
    except (struct.error, UnicodeDecodeError, ValueError, TypeError, IndexError):
        return None


def _text(mv, o: int, n: int, end: int) -> str | None:
    """The CDR string of ``n`` bytes (with its NUL) at ``o``; None unless it ends in its one NUL
    and is UTF-8 (rclpy's handling of anything else is left to rclpy)."""
    if n == 0 or o + n > end:
        return None
    raw = mv[o:o + n].tobytes()
    if raw.find(b"\x00") != n - 1:
        return None
    return raw[:-1].decode("utf-8")
