"""Reading a run's MCAP recording back: its messages (indexed or streamed, an unfinished file too), attachments, metadata and the rosbag2 metadata, decoded with the ROS 2 message types; what export, replay and the tests read recordings with."""
from __future__ import annotations

import io
import os
from pathlib import Path
from collections.abc import Iterable, Iterator
from typing import Any, NamedTuple
import yaml
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from rclpy.serialization import deserialize_message
from virtual_kc.sinks.msgdefs import get_message
from .mcap_ros2 import MCAP_MAGIC, ROSBAG2_METADATA_KEY, ROSBAG2_METADATA_NAME, UnfinishedMcapError


class RecordedMessage(NamedTuple):
    """One message read back from an MCAP file.

    Attributes:
        topic: topic name.
        msgtype: ``pkg/msg/Type``.
        data: CDR bytes (see :func:`deserialize`).
        log_time_ns: log time, integer nanoseconds.
        qos: the first ``offered_qos_profiles`` entry of the channel as a dict (rosbag2 YAML
            keys; ``{}`` when the channel has none). ``QosSpec.from_rosbag2_dict(qos)`` makes a
            QosSpec of it.
    """

    topic: str
    msgtype: str
    data: bytes
    log_time_ns: int
    qos: dict


class AttachmentRecord(NamedTuple):
    """An attachment read back: name, media type, bytes, and nanosecond log/create times."""

    name: str
    media_type: str
    data: bytes
    log_time_ns: int
    create_time_ns: int


def resolve_mcap_paths(path: str | os.PathLike[str]) -> list[Path]:
    """Return the ``.mcap`` files of ``path``: the file itself, or those of a bag directory.

    For a directory, the files listed in ``metadata.yaml`` (``relative_file_paths``) are used
    when it exists, else every ``*.mcap`` in it, sorted by name.
    """
    path = Path(path)
    if not path.is_dir():
        if not path.exists():
            raise FileNotFoundError(path)
        return [path]
    meta_file = path / "metadata.yaml"
    if meta_file.exists():
        info = yaml.safe_load(meta_file.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
        files = [path / Path(p).name for p in info.get("relative_file_paths", [])]
        files = [f for f in files if f.suffix == ".mcap"]
    else:
        files = sorted(path.glob("*.mcap"))
    if not files:
        raise FileNotFoundError(f"no .mcap file in bag directory {path}")
    return files


def is_finished(path: str | os.PathLike[str]) -> bool:
    """True when the ``.mcap`` file ends with the MCAP magic (its writer finished it)."""
    with open(path, "rb") as handle:
        handle.seek(0, io.SEEK_END)
        if handle.tell() < 2 * len(MCAP_MAGIC):
            return False
        handle.seek(-len(MCAP_MAGIC), io.SEEK_END)
        return handle.read() == MCAP_MAGIC


def _first_qos(channel: Channel) -> dict:
    text = channel.metadata.get("offered_qos_profiles", "")
    if not text:
        return {}
    profiles = yaml.safe_load(text)
    return dict(profiles[0]) if isinstance(profiles, list) and profiles else {}


def _require_finished(path: Path) -> None:
    if not is_finished(path):
        raise UnfinishedMcapError(
            f"{path} is not finished (no footer: its writer was killed); "
            "pass recover=True to read what it holds")


def _stream_records(path: Path) -> Iterator[Any]:
    """All records of the file in file order; stops quietly where an unfinished file ends."""
    with open(path, "rb") as handle:
        try:
            yield from StreamReader(handle, validate_crcs=True).records
        except EndOfFile:
            return


def iter_messages(
    path: str | os.PathLike[str],
    topics: Iterable[str] | None = None,
    *,
    recover: bool = False,
) -> Iterator[RecordedMessage]:
    """Yield the messages of an MCAP file or bag directory.

    Args:
        path: a ``.mcap`` file or a bag directory.
        topics: only these topics (None: all).
        recover: allow an unfinished file (writer killed). Such a file is read record by record
            and its messages come in file order; a finished file is always read through its
            summary and chunk indexes, in log-time order.

    Raises:
        UnfinishedMcapError: the file is unfinished and ``recover`` is False.
    """
    wanted = None if topics is None else set(topics)
    for mcap_file in resolve_mcap_paths(path):
        if is_finished(mcap_file):
            yield from _iter_indexed(mcap_file, wanted)
        elif recover:
            yield from _iter_streaming(mcap_file, wanted)
        else:
            _require_finished(mcap_file)


def _iter_indexed(path: Path, wanted: set[str] | None) -> Iterator[RecordedMessage]:
    qos_cache: dict[int, dict] = {}
    with open(path, "rb") as handle:
        reader = make_reader(handle)
        for schema, channel, message in reader.iter_messages(topics=wanted, log_time_order=True):
            qos = qos_cache.get(channel.id)
            if qos is None:
                qos = qos_cache[channel.id] = _first_qos(channel)
            yield RecordedMessage(channel.topic, schema.name if schema else "", message.data,
                                  message.log_time, dict(qos))


def _iter_streaming(path: Path, wanted: set[str] | None) -> Iterator[RecordedMessage]:
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    qos_cache: dict[int, dict] = {}
    for record in _stream_records(path):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels.get(record.channel_id)
            if channel is None:
                raise McapError(f"{path}: message on unknown channel {record.channel_id}")
            if wanted is not None and channel.topic not in wanted:
                continue
            schema = schemas.get(channel.schema_id)
            qos = qos_cache.get(channel.id)
            if qos is None:
                qos = qos_cache[channel.id] = _first_qos(channel)
            yield RecordedMessage(channel.topic, schema.name if schema else "", record.data,
                                  record.log_time, dict(qos))


def deserialize(msgtype: str, data: bytes) -> Any:
    """Turn CDR bytes back into a message object of type ``msgtype`` (``pkg/msg/Type``)."""
    return deserialize_message(bytes(data), get_message(msgtype))


def _records_of(path: str | os.PathLike[str], kind: type, recover: bool) -> Iterator[Any]:
    for mcap_file in resolve_mcap_paths(path):
        if is_finished(mcap_file):
            with open(mcap_file, "rb") as handle:
                reader = make_reader(handle)
                if kind is Attachment:
                    yield from reader.iter_attachments()
                else:
                    yield from reader.iter_metadata()
        elif recover:
            yield from (r for r in _stream_records(mcap_file) if isinstance(r, kind))
        else:
            _require_finished(mcap_file)


def read_attachments(path: str | os.PathLike[str], *,
                     recover: bool = False) -> list[AttachmentRecord]:
    """Return the attachments of an MCAP file or bag directory, in file order."""
    return [AttachmentRecord(a.name, a.media_type, bytes(a.data), a.log_time, a.create_time)
            for a in _records_of(path, Attachment, recover)]


def read_metadata(path: str | os.PathLike[str], *,
                  recover: bool = False) -> list[tuple[str, dict[str, str]]]:
    """Return every Metadata record as ``(name, {key: value})``, in file order.

    The rosbag2 record (name ``rosbag2``) is included; see :func:`read_bag_metadata`.
    """
    return [(m.name, dict(m.metadata)) for m in _records_of(path, Metadata, recover)]


def read_bag_metadata(path: str | os.PathLike[str], *, recover: bool = False) -> dict:
    """Return the rosbag2 BagMetadata stored in the file, parsed from YAML.

    The last ``rosbag2`` record wins, as in rosbag2_storage_mcap.

    Raises:
        LookupError: the file has no rosbag2 metadata record (e.g. an unfinished file, whose
            record was never written).
    """
    serialized = None
    for name, data in read_metadata(path, recover=recover):
        if name == ROSBAG2_METADATA_NAME and ROSBAG2_METADATA_KEY in data:
            serialized = data[ROSBAG2_METADATA_KEY]
    if serialized is None:
        raise LookupError(f"{path} has no '{ROSBAG2_METADATA_NAME}' metadata record")
    return yaml.safe_load(serialized)


__all__ = ["AttachmentRecord", "RecordedMessage", "deserialize", "is_finished", "iter_messages", "read_attachments", "read_bag_metadata", "read_metadata", "resolve_mcap_paths"]
