"""Write and read rosbag2-compatible MCAP files of ROS 2 messages (generic, no K&C physics).

Writing
-------
:class:`Ros2McapWriter` writes what the rosbag2 MCAP storage plugin of ROS 2 Jazzy writes
(``rosbag2_storage_mcap/src/mcap_storage.cpp`` and ``rosbag2_cpp/.../sequential_writer.cpp``):

* header profile ``"ros2"``; library ``"virtual_kc <version>; mcap-python/<version>"``;
* one Schema per message type: name ``pkg/msg/Type``, encoding ``ros2msg``, data = the complete
  ``.msg`` text with every dependency (see :mod:`virtual_kc.sinks.msgdefs`);
* one Channel per topic: message encoding ``cdr``; metadata ``offered_qos_profiles`` (the
  rosbag2 metadata-version-9 YAML list, enums as strings such as ``reliable``) and
  ``topic_type_hash`` (``RIHS01_...``);
* messages serialized with ``rclpy.serialization.serialize_message``; log time and publish
  time are both the ``stamp_ns`` given to :meth:`Ros2McapWriter.write`; the sequence number
  counts the messages of each channel from 0 (rosbag2 writes 0 for all);
* a Metadata record ``rosbag2`` with key ``serialized_metadata`` = the YAML of the rosbag2
  ``BagMetadata`` (version 9, storage identifier ``mcap``), written when the file is closed.
  rosbag2's SequentialWriter also writes a first, empty one at open and its reader keeps the
  last; one record is written here, so that readers such as ``rerun mcap`` that warn about a
  repeated ``serialized_metadata`` key see exactly one;
* chunks (``zstd``, ``lz4`` or no compression), message indexes, and a summary with schemas,
  channels, Statistics, chunk, attachment and metadata indexes.

Crash safety: a chunk is closed and written when its uncompressed size passes ``chunk_size``
bytes, after ``max_chunk_messages`` messages, or on :meth:`Ros2McapWriter.flush`. Every write
goes to the operating system at once (no user-space buffer), so when the process is killed
(SIGKILL, ``os._exit``, a crash) the file keeps the header, every attachment and metadata
record written so far, and every closed chunk with its message indexes (the Schema and Channel
records travel in the chunk of a topic's first message). Lost are the messages of the open
chunk and the end of the file: the ``rosbag2`` metadata record, summary, Statistics, footer.
Such an unfinished file is read with ``iter_messages(path, recover=True)`` (or
``rerun mcap info --recover``); summary-based readers (rosbags, ``iter_messages`` without
``recover``) refuse it. A power loss can lose more unless ``flush(fsync=True)`` was called.

``close()`` is idempotent, runs from ``__exit__`` whatever the exception (``KeyboardInterrupt``
included) and at interpreter exit for a writer left open; while it finishes the file it holds
back SIGINT and SIGTERM (when called from the main thread) and re-delivers them afterwards.

rosbag2 directory
-----------------
With ``bag_dir=True`` the ``path`` is a rosbag2 bag directory, laid out as ``ros2 bag record``
does: ``<path>/<name>_0.mcap`` (``<name>`` = the directory's name) and, written at close,
``<path>/metadata.yaml`` with the same BagMetadata under ``rosbag2_bagfile_information``
(the layout of rosbag2's ``MetadataIo::write_metadata``, read by ``ros2 bag info`` and by
rosbags' ``AnyReader``). With ``bag_dir=False`` (the default) ``path`` is the ``.mcap`` file
itself, which rosbags' ``Reader``/``AnyReader`` open directly (rosbag2 itself was not
available to test here). After a crash a bag directory has no ``metadata.yaml``, as with
rosbag2.

Reading
-------
:func:`iter_messages` yields :class:`RecordedMessage` tuples ``(topic, msgtype, data,
log_time_ns, qos)`` using the ``mcap`` package's summary-based reader, in log-time order;
:func:`deserialize` turns the CDR bytes back into a message object. :func:`read_attachments`,
:func:`read_metadata` and :func:`read_bag_metadata` read the other records. Every reader takes
the ``.mcap`` file or a bag directory.
"""
from __future__ import annotations

import atexit
import contextlib
import functools
import io
import os
import struct
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Iterable, Mapping
from typing import Any

import yaml

from virtual_kc.signals import hold_signals
from mcap.exceptions import McapError
from mcap.records import MessageIndex
from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer
from rclpy.serialization import serialize_message

from virtual_kc import __version__
from virtual_kc.sinks.msgdefs import full_message_definition, msgtype_name, type_description_hash

__all__ = [
    "BAG_METADATA_VERSION",
    "DEFAULT_COMPRESSION",
    "QosSpec",
    "Ros2McapWriter",
    "UnfinishedMcapError",
]

#: rosbag2 BagMetadata version written (ROS 2 Jazzy).
BAG_METADATA_VERSION = 9
#: Name of the rosbag2 metadata record and its key (rosbag2_storage_mcap).
ROSBAG2_METADATA_NAME = "rosbag2"
ROSBAG2_METADATA_KEY = "serialized_metadata"
#: ``std::chrono::nanoseconds::max()``: rosbag2's starting time of a bag without messages.
_NO_MESSAGES_START_NS = 2**63 - 1
#: RMW_DURATION_INFINITE as rosbag2 writes it, in seconds and nanoseconds.
_INFINITE = {"sec": 9223372036, "nsec": 854775807}
MCAP_MAGIC = b"\x89MCAP0\r\n"


def _available_compressions() -> tuple[str, ...]:
    found = ["none"]
    try:
        import lz4.frame  # noqa: F401

        found.insert(0, "lz4")
    except ImportError:
        pass
    try:
        import zstandard  # noqa: F401

        found.insert(0, "zstd")
    except ImportError:
        pass
    return tuple(found)


#: Chunk compressions usable here, best first.
AVAILABLE_COMPRESSIONS = _available_compressions()
#: ``"zstd"`` when the zstandard package is installed, else ``"lz4"``, else ``"none"``.
DEFAULT_COMPRESSION = AVAILABLE_COMPRESSIONS[0]
_COMPRESSION_TYPES = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4,
                      "none": CompressionType.NONE}


class UnfinishedMcapError(McapError):
    """The MCAP file has no footer/summary (its writer was killed); read it with recover=True."""


# --------------------------------------------------------------------------------------------
# QoS
# --------------------------------------------------------------------------------------------

_RELIABILITY = ("reliable", "best_effort")
_DURABILITY = ("volatile", "transient_local")
_HISTORY = ("keep_last", "keep_all")
#: rosbag2's default depth (rmw_qos_profile_default.depth), used when a recorded profile has none.
_DEFAULT_DEPTH = 10
_V8_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_V8_RELIABILITY = {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown",
                   4: "best_available"}
_V8_DURABILITY = {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown",
                  4: "best_available"}


@dataclass(frozen=True)
class QosSpec:
    """The QoS a topic is offered with: what rosbag2 stores as ``offered_qos_profiles``.

    Attributes:
        reliability: ``"reliable"`` or ``"best_effort"``.
        durability: ``"volatile"`` or ``"transient_local"`` (latched).
        history: ``"keep_last"`` or ``"keep_all"``.
        depth: queue depth in messages (used with ``keep_last``), >= 1.

    Deadline, lifespan and liveliness lease duration are infinite and liveliness is
    ``automatic``: the values a default rclpy publisher ends up with.
    """

    reliability: str = "reliable"
    durability: str = "volatile"
    history: str = "keep_last"
    depth: int = _DEFAULT_DEPTH

    def __post_init__(self) -> None:
        if self.reliability not in _RELIABILITY:
            raise ValueError(f"reliability must be one of {_RELIABILITY}, got {self.reliability!r}")
        if self.durability not in _DURABILITY:
            raise ValueError(f"durability must be one of {_DURABILITY}, got {self.durability!r}")
        if self.history not in _HISTORY:
            raise ValueError(f"history must be one of {_HISTORY}, got {self.history!r}")
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 1:
            raise ValueError(f"depth must be an int >= 1, got {self.depth!r}")

    def to_rclpy(self) -> Any:
        """Return the equivalent ``rclpy.qos.QoSProfile``."""
        from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

        return QoSProfile(
            history=HistoryPolicy.get_from_short_key(self.history),
            depth=self.depth,
            reliability=ReliabilityPolicy.get_from_short_key(self.reliability),
            durability=DurabilityPolicy.get_from_short_key(self.durability),
        )

    def to_rosbag2_dict(self) -> dict[str, Any]:
        """Return one rosbag2 (metadata version 9) QoS profile, keys in rosbag2's order."""
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": dict(_INFINITE),
            "lifespan": dict(_INFINITE),
            "liveliness": "automatic",
            "liveliness_lease_duration": dict(_INFINITE),
            "avoid_ros_namespace_conventions": False,
        }

    def offered_qos_profiles_yaml(self) -> str:
        """Return the channel metadata ``offered_qos_profiles``: a YAML list of one profile."""
        return _offered_qos_profiles_yaml(self)

    @classmethod
    def from_rosbag2_dict(cls, profile: Mapping[str, Any]) -> "QosSpec":
        """Build a QosSpec from one recorded rosbag2 profile (version 9 strings or version 8 ints).

        Policies that a recording cannot know (``unknown``, ``system_default``,
        ``best_available``) fall back as rosbag2's player does: history keep_last with depth 10
        (when the recorded depth is 0), reliability reliable, durability volatile.
        """
        def norm(value: Any, v8: Mapping[int, str]) -> str:
            if isinstance(value, int) and not isinstance(value, bool):
                return v8.get(value, "unknown")
            return str(value).lower()

        history = norm(profile.get("history", "keep_last"), _V8_HISTORY)
        reliability = norm(profile.get("reliability", "reliable"), _V8_RELIABILITY)
        durability = norm(profile.get("durability", "volatile"), _V8_DURABILITY)
        depth = int(profile.get("depth", 0) or 0)
        if history not in _HISTORY:
            history = "keep_last"
        return cls(
            reliability=reliability if reliability in _RELIABILITY else "reliable",
            durability=durability if durability in _DURABILITY else "volatile",
            history=history,
            depth=depth if depth >= 1 else _DEFAULT_DEPTH,
        )


#: libyaml's emitter when PyYAML has it (about 5x faster; the same text as yaml.SafeDumper for
#: these documents, see tests/test_mcap_ros2.py), else the pure-Python one.
_SAFE_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def _dump_yaml(data: Any) -> str:
    # Block style, keys in insertion order, like yaml-cpp's YAML::Dump (no final newline).
    return yaml.dump(data, Dumper=_SAFE_DUMPER, sort_keys=False,
                     default_flow_style=False).rstrip("\n")


@functools.lru_cache(maxsize=64)
def _offered_qos_profiles_yaml(qos: QosSpec) -> str:
    """``offered_qos_profiles`` of one QosSpec (a frozen value: one YAML text per profile)."""
    return _dump_yaml([qos.to_rosbag2_dict()])


# --------------------------------------------------------------------------------------------
# Writer
# --------------------------------------------------------------------------------------------

class _WriteThroughFile:
    """A binary output file without a user-space buffer: each write() reaches the OS at once."""

    def __init__(self, path: Path, overwrite: bool) -> None:
        self._raw = io.FileIO(path, "wb" if overwrite else "xb")

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        done = 0
        while done < len(view):
            written = self._raw.write(view[done:])
            if not written:
                raise OSError(f"write to {self._raw.name} made no progress")
            done += written
        return done

    def tell(self) -> int:
        return self._raw.tell()

    def flush(self) -> None:
        """Nothing is buffered in user space; see fsync() for durability against power loss."""

    def fsync(self) -> None:
        os.fsync(self._raw.fileno())

    def close(self) -> None:
        self._raw.close()


@dataclass
class _Topic:
    name: str
    msgtype: str
    qos: QosSpec
    type_hash: str
    channel_id: int
    message_count: int = 0


_MESSAGE_HEAD = struct.Struct("<BQHIQQ")  # opcode, record length; channel id, sequence, log and publish time
_MESSAGE_OPCODE = 0x05
_FAST_MCAP = ("1.6.0",)  # the mcap versions whose Writer internals _add_messages knows
try:
    from mcap import __version__ as _MCAP_VERSION
except ImportError:  # pragma: no cover - a version without it: the library's add_message
    _MCAP_VERSION = None


def _add_messages(writer: Writer, batch: list, stamp_ns: int) -> bool:
    """Append Message records ``(channel_id, sequence, data)`` of one stamp to ``writer``'s open
    chunk as ``Writer.add_message`` does (the same records, message indexes and statistics), in
    one write, then close the chunk if it is full; False (nothing done) when this mcap version's
    internals are not the known ones. ``add_message`` builds a record object and makes five
    small writes per message: about half of a step's recording cost."""
    if _MCAP_VERSION not in _FAST_MCAP:
        return False
    st = getattr(writer, "_Writer__statistics", None)
    cb = getattr(writer, "_Writer__chunk_builder", None)
    if st is None or cb is None:
        return False
    buf = cb.record_writer._buffer
    pos = buf.tell()
    st.message_start_time = stamp_ns if st.message_count == 0 else min(stamp_ns, st.message_start_time)
    st.message_end_time = max(stamp_ns, st.message_end_time)
    cb.message_start_time = stamp_ns if cb.num_messages == 0 else min(cb.message_start_time, stamp_ns)
    cb.message_end_time = max(cb.message_end_time, stamp_ns)
    indices, counts = cb.message_indices, st.channel_message_counts
    head = _MESSAGE_HEAD.pack
    parts = []
    for channel_id, sequence, data in batch:
        index = indices.get(channel_id)
        if index is None:
            index = indices[channel_id] = MessageIndex(channel_id=channel_id, records=[])
        index.records.append((stamp_ns, pos))
        parts.append(head(_MESSAGE_OPCODE, 22 + len(data), channel_id, sequence, stamp_ns, stamp_ns))
        parts.append(data)
        pos += 31 + len(data)
        counts[channel_id] += 1
    buf.write(b"".join(parts))
    st.message_count += len(batch)
    cb.num_messages += len(batch)
    writer._Writer__maybe_finalize_chunk()
    return True


class Ros2McapWriter:
    """Writes ROS 2 messages to a rosbag2-compatible MCAP file (see the module docstring).

    Args:
        path: the ``.mcap`` file to create, or with ``bag_dir=True`` the bag directory.
        bag_dir: write a rosbag2 bag directory (``<name>_0.mcap`` + ``metadata.yaml``).
        compression: chunk compression, ``"zstd"``, ``"lz4"`` or ``"none"``
            (default: :data:`DEFAULT_COMPRESSION`).
        chunk_size: a chunk is closed when its uncompressed size passes this many bytes.
        max_chunk_messages: a chunk is closed after this many messages (None: no limit).
        overwrite: replace an existing file (and, for a bag directory, its metadata.yaml);
            otherwise an existing file or non-empty directory raises FileExistsError.
        custom_data: rosbag2 ``custom_data`` (string keys and values) stored in the BagMetadata.
        ros_distro: the ``ros_distro`` stored in the BagMetadata (default: $ROS_DISTRO or
            ``"jazzy"``, the distribution of the pinned ros-jazzy-* packages).

    Use as a context manager, or call :meth:`open` and :meth:`close`. Thread-safe.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        bag_dir: bool = False,
        compression: str = DEFAULT_COMPRESSION,
        chunk_size: int = 64 * 1024,
        max_chunk_messages: int | None = 1000,
        overwrite: bool = False,
        custom_data: Mapping[str, str] | None = None,
        ros_distro: str | None = None,
    ) -> None:
        if compression not in _COMPRESSION_TYPES:
            raise ValueError(f"compression must be one of {tuple(_COMPRESSION_TYPES)}, "
                             f"got {compression!r}")
        if compression not in AVAILABLE_COMPRESSIONS:
            raise ValueError(f"compression {compression!r} needs a package that is not installed; "
                             f"available: {AVAILABLE_COMPRESSIONS}")
        if chunk_size < 1:
            raise ValueError(f"chunk_size must be >= 1 byte, got {chunk_size}")
        if max_chunk_messages is not None and max_chunk_messages < 1:
            raise ValueError(f"max_chunk_messages must be >= 1 or None, got {max_chunk_messages}")
        path = Path(path)
        self._bag_path: Path | None = path if bag_dir else None
        self._mcap_path = path / f"{path.name}_0.mcap" if bag_dir else path
        self._compression = compression
        self._chunk_size = chunk_size
        self._max_chunk_messages = max_chunk_messages
        self._overwrite = overwrite
        self._custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self._ros_distro = ros_distro or os.environ.get("ROS_DISTRO") or "jazzy"
        self._lock = threading.RLock()
        self._state = "new"  # new -> open -> closed
        self._stream: _WriteThroughFile | None = None
        self._writer: Writer | None = None
        self._topics: dict[str, _Topic] = {}
        self._schema_ids: dict[str, int] = {}
        self._reserved_metadata_names = {ROSBAG2_METADATA_NAME}
        self._message_count = 0
        self._messages_in_chunk = 0
        self._start_ns = _NO_MESSAGES_START_NS
        self._end_ns = 0

    # -- properties -------------------------------------------------------------------------
    @property
    def mcap_path(self) -> Path:
        """The ``.mcap`` file being written."""
        return self._mcap_path

    @property
    def bag_path(self) -> Path | None:
        """The bag directory (``bag_dir=True``), else None."""
        return self._bag_path

    @property
    def message_count(self) -> int:
        """Messages written so far."""
        return self._message_count

    @property
    def is_open(self) -> bool:
        return self._state == "open"

    # -- lifecycle --------------------------------------------------------------------------
    def __enter__(self) -> "Ros2McapWriter":
        return self.open()

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def open(self) -> "Ros2McapWriter":
        """Create the file (and bag directory) and write the MCAP header."""
        with self._lock:
            if self._state == "open":
                return self
            if self._state == "closed":
                raise RuntimeError(f"{self._mcap_path} was already written and closed")
            if self._bag_path is not None:
                self._prepare_bag_dir(self._bag_path)
            else:
                self._mcap_path.parent.mkdir(parents=True, exist_ok=True)
            self._stream = _WriteThroughFile(self._mcap_path, self._overwrite)
            try:
                self._writer = Writer(
                    self._stream,  # type: ignore[arg-type]  # duck-typed stream
                    chunk_size=self._chunk_size,
                    compression=_COMPRESSION_TYPES[self._compression],
                )
                self._writer.start(profile="ros2",
                                   library=f"virtual_kc {__version__}; {LIBRARY_IDENTIFIER}")
            except BaseException:
                self._stream.close()
                self._stream = None
                self._writer = None
                raise
            self._state = "open"
            atexit.register(self.close)
            return self

    def _prepare_bag_dir(self, bag: Path) -> None:
        if bag.exists():
            if not bag.is_dir():
                raise FileExistsError(f"bag directory path exists and is not a directory: {bag}")
            ours = {self._mcap_path.name, "metadata.yaml"}
            others = [p.name for p in bag.iterdir() if p.name not in ours]
            clashes = [p.name for p in bag.iterdir() if p.name in ours]
            if others or (clashes and not self._overwrite):
                raise FileExistsError(f"bag directory already exists and is not empty: {bag}")
            if clashes:
                (bag / "metadata.yaml").unlink(missing_ok=True)
        bag.mkdir(parents=True, exist_ok=True)

    def close(self) -> None:
        """Finish the file (last chunk, rosbag2 metadata, summary, footer) and close it.

        Idempotent. For a bag directory, metadata.yaml is written after the ``.mcap`` is
        finished. SIGINT/SIGTERM arriving meanwhile are delivered when the file is complete.
        """
        with self._lock:
            if self._state != "open":
                self._state = "closed"
                return
            self._state = "closed"
            with contextlib.suppress(Exception):
                atexit.unregister(self.close)
            with hold_signals():
                assert self._writer is not None and self._stream is not None
                try:
                    metadata = self._bag_metadata()
                    self._writer.add_metadata(ROSBAG2_METADATA_NAME,
                                              {ROSBAG2_METADATA_KEY: _dump_yaml(metadata)})
                    self._writer.finish()
                finally:
                    self._stream.close()
                    self._writer = None
                    self._stream = None
                if self._bag_path is not None:
                    target = self._bag_path / "metadata.yaml"
                    tmp = target.with_name(".metadata.yaml.tmp")
                    tmp.write_text(_dump_yaml({"rosbag2_bagfile_information": metadata}) + "\n",
                                   encoding="utf-8")
                    os.replace(tmp, target)

    def _require_open(self) -> Writer:
        if self._state != "open" or self._writer is None:
            raise RuntimeError(
                f"writer for {self._mcap_path} is not open (call open() or use 'with')")
        return self._writer

    # -- content ----------------------------------------------------------------------------
    def add_topic(self, topic: str, msgtype: str, qos: QosSpec | None = None) -> None:
        """Register a topic (Schema + Channel) before its first message, or with none at all.

        Args:
            topic: ROS topic name, e.g. ``"/kc/wheel_pose"``.
            msgtype: message type ``pkg/msg/Type``.
            qos: the QoS the topic is offered with (default ``QosSpec()``).

        Raises:
            ValueError: the topic is already registered with another type or QoS.
        """
        with self._lock:
            self._topic(topic, msgtype, qos)

    def _topic(self, topic: str, msgtype: str, qos: QosSpec | None) -> _Topic:
        writer = self._require_open()
        known = self._topics.get(topic)
        if known is not None:
            if known.msgtype != msgtype:
                raise ValueError(f"topic {topic!r} has type {known.msgtype}, not {msgtype}")
            if qos is not None and qos != known.qos:
                raise ValueError(f"topic {topic!r} was registered with {known.qos}, not {qos}")
            return known
        if not topic:
            raise ValueError("topic name must not be empty")
        qos = qos if qos is not None else QosSpec()
        schema_id = self._schema_ids.get(msgtype)
        if schema_id is None:
            definition = full_message_definition(msgtype)
            schema_id = writer.register_schema(name=msgtype, encoding=definition.encoding,
                                               data=definition.text.encode("utf-8"))
            self._schema_ids[msgtype] = schema_id
        type_hash = type_description_hash(msgtype)
        channel_id = writer.register_channel(
            topic=topic, message_encoding="cdr", schema_id=schema_id,
            metadata={"offered_qos_profiles": qos.offered_qos_profiles_yaml(),
                      "topic_type_hash": type_hash})
        known = _Topic(topic, msgtype, qos, type_hash, channel_id)
        self._topics[topic] = known
        return known

    def write(self, topic: str, msg: Any, stamp_ns: int, qos: QosSpec | None = None) -> None:
        """Serialize ``msg`` to CDR and write it on ``topic``.

        Args:
            topic: ROS topic name.
            msg: a generated ROS 2 message object.
            stamp_ns: log and publish time, integer nanoseconds since the UNIX epoch (or another
                epoch the reader understands), 0 <= stamp_ns < 2**63.
            qos: the topic's QoS; needed (or defaulted to ``QosSpec()``) on first use only.
        """
        msgtype = msgtype_name(msg)
        self.write_serialized(topic, msgtype, serialize_message(msg), stamp_ns, qos)

    def write_serialized(self, topic: str, msgtype: str, data: bytes, stamp_ns: int,
                         qos: QosSpec | None = None) -> None:
        """Write an already CDR-serialized message (bytes as ``serialize_message`` makes them).

        Args as :meth:`write`; ``msgtype`` is ``pkg/msg/Type`` and ``data`` the CDR bytes.
        """
        if isinstance(stamp_ns, bool) or not isinstance(stamp_ns, int):
            raise TypeError(f"stamp_ns must be an int (nanoseconds), got {type(stamp_ns).__name__}")
        if not 0 <= stamp_ns < 2**63:
            raise ValueError(f"stamp_ns must be in [0, 2**63) nanoseconds, got {stamp_ns}")
        with self._lock:
            info = self._topic(topic, msgtype, qos)
            writer = self._require_open()
            writer.add_message(channel_id=info.channel_id, log_time=stamp_ns, data=bytes(data),
                               publish_time=stamp_ns, sequence=info.message_count)
            info.message_count += 1
            self._message_count += 1
            self._start_ns = min(self._start_ns, stamp_ns)
            self._end_ns = max(self._end_ns, stamp_ns)
            self._messages_in_chunk += 1
            if (self._max_chunk_messages is not None
                    and self._messages_in_chunk >= self._max_chunk_messages):
                self._flush_locked(fsync=False)

    def write_serialized_many(self, items: Iterable[tuple], stamp_ns: int) -> None:
        """Write several CDR messages of one stamp: ``items`` are ``(topic, msgtype, data, qos)``
        (as :meth:`write_serialized`, in order), under one lock and one check of the stamp."""
        if isinstance(stamp_ns, bool) or not isinstance(stamp_ns, int):
            raise TypeError(f"stamp_ns must be an int (nanoseconds), got {type(stamp_ns).__name__}")
        if not 0 <= stamp_ns < 2**63:
            raise ValueError(f"stamp_ns must be in [0, 2**63) nanoseconds, got {stamp_ns}")
        with self._lock:
            writer = self._require_open()
            topics = self._topics
            batch = []
            for topic, msgtype, data, qos in items:
                info = topics.get(topic)
                if info is None or info.msgtype != msgtype or (qos is not None and qos is not info.qos
                                                                and qos != info.qos):
                    info = self._topic(topic, msgtype, qos)  # registers it, or raises as write does
                batch.append((info.channel_id, info.message_count, bytes(data)))
                info.message_count += 1
            n = len(batch)
            if not n:
                return
            if not _add_messages(writer, batch, stamp_ns):
                for channel_id, sequence, data in batch:
                    writer.add_message(channel_id=channel_id, log_time=stamp_ns, data=data,
                                       publish_time=stamp_ns, sequence=sequence)
            self._message_count += n
            self._start_ns = min(self._start_ns, stamp_ns)
            self._end_ns = max(self._end_ns, stamp_ns)
            self._messages_in_chunk += n
            if (self._max_chunk_messages is not None
                    and self._messages_in_chunk >= self._max_chunk_messages):
                self._flush_locked(fsync=False)

    def attach(self, name: str, data: bytes, media_type: str, *,
               log_time_ns: int | None = None, create_time_ns: int | None = None) -> None:
        """Store a file in the MCAP (e.g. the run configuration), written to disk at once.

        Args:
            name: attachment name, e.g. ``"config.yaml"``.
            data: the file's bytes.
            media_type: MIME type, e.g. ``"application/yaml"``.
            log_time_ns: nanosecond timestamp of recording (default: now, UNIX epoch).
            create_time_ns: nanosecond timestamp of creation (default: ``log_time_ns``).
        """
        with self._lock:
            writer = self._require_open()
            log_time = time.time_ns() if log_time_ns is None else int(log_time_ns)
            create_time = log_time if create_time_ns is None else int(create_time_ns)
            writer.add_attachment(create_time=create_time, log_time=log_time, name=name,
                                  media_type=media_type, data=bytes(data))

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write a Metadata record (string keys and values), written to disk at once.

        The name ``rosbag2`` is reserved for the BagMetadata this writer maintains.
        """
        if name in self._reserved_metadata_names:
            raise ValueError(f"metadata name {name!r} is reserved")
        items = dict(data)
        bad = [k for k, v in items.items() if not isinstance(k, str) or not isinstance(v, str)]
        if bad:
            raise TypeError(f"metadata keys and values must be str; offending keys: {bad!r}")
        with self._lock:
            self._require_open().add_metadata(name, items)

    def flush(self, fsync: bool = False) -> None:
        """Close the open chunk and hand everything written so far to the OS.

        Args:
            fsync: also ``os.fsync`` the file, so it survives a power loss, not only a crash.
        """
        with self._lock:
            self._require_open()
            self._flush_locked(fsync)

    def _flush_locked(self, fsync: bool) -> None:
        assert self._writer is not None and self._stream is not None
        self._writer.flush()
        self._messages_in_chunk = 0
        if fsync:
            self._stream.fsync()

    # -- rosbag2 metadata -------------------------------------------------------------------
    def _bag_metadata(self) -> dict[str, Any]:
        """The rosbag2 BagMetadata (version 9) as rosbag2's YAML encoder lays it out."""
        count = self._message_count
        start = self._start_ns if count else _NO_MESSAGES_START_NS
        duration = self._end_ns - self._start_ns if count else 0
        return {
            "version": BAG_METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.msgtype,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": [t.qos.to_rosbag2_dict()],
                        "type_description_hash": t.type_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in self._topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self._mcap_path.name],
            "files": [{
                "path": self._mcap_path.name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": count,
            }],
            "custom_data": dict(self._custom_data) or None,
            "ros_distro": self._ros_distro,
        }


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------


