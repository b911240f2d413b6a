"""Tests of virtual_kc.sinks.mcap_ros2: rosbag2-compatible MCAP writing and reading.

Independent readers check the files: rosbags (AnyReader on the bag directory, which also checks
every topic's RIHS01 type hash against its own computation from the embedded definitions, and
rosbags' Reader on the bare .mcap), the mcap package's summary and streaming readers, and the
``rerun mcap`` CLI of rerun-sdk.
"""
from __future__ import annotations

import array
import dataclasses
import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader

from builtin_interfaces.msg import Duration, Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point, PoseStamped, WrenchStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import ColorRGBA, String
from visualization_msgs.msg import Marker, MarkerArray, UVCoordinate

from virtual_kc.signals import hold_signals
from virtual_kc.sinks import msgdefs
from virtual_kc.sinks.mcap_ros2 import QosSpec, Ros2McapWriter, UnfinishedMcapError
from virtual_kc.sinks.mcap_reader import deserialize, is_finished, iter_messages, read_attachments, read_bag_metadata, read_metadata

REPO_ROOT = Path(__file__).resolve().parents[1]
T0_NS = 1_700_000_000_000_000_000
DELIM = "=" * 80
RERUN = Path(sys.executable).with_name("rerun")

TOPICS = {
    "/kc/wheel_pose": ("geometry_msgs/msg/PoseStamped", QosSpec()),
    "/kc/contact_wrench": ("geometry_msgs/msg/WrenchStamped", QosSpec(reliability="best_effort")),
    "/kc/run_info": ("std_msgs/msg/String",
                     QosSpec(durability="transient_local", depth=1)),
    "/diagnostics": ("diagnostic_msgs/msg/DiagnosticArray", QosSpec(history="keep_all")),
    "/kc/markers": ("visualization_msgs/msg/MarkerArray", QosSpec(depth=5)),
    "/joint_states": ("sensor_msgs/msg/JointState", QosSpec()),
}


# ---------------------------------------------------------------------------------------------
# message factories: every field set to a value that differs from its default
# ---------------------------------------------------------------------------------------------

def _stamp(ns: int) -> Time:
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def make_pose(i: int, ns: int) -> PoseStamped:
    m = PoseStamped()
    m.header.stamp = _stamp(ns)
    m.header.frame_id = "grs"
    m.pose.position.x = 1.0 / 3.0 + i
    m.pose.position.y = -0.7567 - 1e-9 * i
    m.pose.position.z = 0.3 + 1e300 * (i == 2)
    half = 0.01 * i
    m.pose.orientation.z = math.sin(half)
    m.pose.orientation.w = math.cos(half)
    return m


def make_wrench(i: int, ns: int) -> WrenchStamped:
    m = WrenchStamped()
    m.header.stamp = _stamp(ns)
    m.header.frame_id = "contact_patch"
    m.wrench.force.x, m.wrench.force.y, m.wrench.force.z = 10.0 * i, -4000.5, 5e-324
    m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z = 1.25, -2.5, float(i) ** 0.5
    return m


def make_string(i: int, ns: int) -> String:
    return String(data=f"run {i}: config=ref_car.yaml, µ=1.0, ✓")


def make_diagnostics(i: int, ns: int) -> DiagnosticArray:
    m = DiagnosticArray()
    m.header.stamp = _stamp(ns)
    ok = DiagnosticStatus(level=DiagnosticStatus.OK, name="solver", message="converged",
                          hardware_id="virtual_rig",
                          values=[KeyValue(key="iterations", value=str(3 + i)),
                                  KeyValue(key="residual_N", value="1e-09")])
    warn = DiagnosticStatus(level=DiagnosticStatus.WARN, name="bushing/front_lower",
                            message="near end stop", hardware_id="", values=[])
    m.status = [ok, warn]
    return m


def make_markers(i: int, ns: int) -> MarkerArray:
    arrow = Marker()
    arrow.header.stamp = _stamp(ns)
    arrow.header.frame_id = "grs"
    arrow.ns, arrow.id, arrow.type, arrow.action = "forces", i, Marker.ARROW, Marker.ADD
    arrow.pose.position.x, arrow.pose.orientation.w = 0.1 * i, 1.0
    arrow.scale.x, arrow.scale.y, arrow.scale.z = 0.02, 0.04, 0.0
    arrow.color = ColorRGBA(r=1.0, g=0.25, b=0.0, a=0.75)
    arrow.lifetime = Duration(sec=1, nanosec=500_000_000)
    arrow.frame_locked = True
    arrow.points = [Point(x=0.0, y=0.0, z=0.0), Point(x=0.1, y=-0.2, z=0.3 * i)]
    arrow.colors = [ColorRGBA(r=0.5, g=0.5, b=0.5, a=1.0)] * 2
    arrow.texture_resource = "package://virtual_kc/tex.png"
    arrow.texture.format = "png"
    arrow.texture.data = array.array("B", [137, 80, 78, 71, i % 256])
    arrow.uv_coordinates = [UVCoordinate(u=0.25, v=0.75)]
    arrow.text = "Fy = -4000 N"
    arrow.mesh_resource = ""
    arrow.mesh_file.filename = "knuckle.stl"
    arrow.mesh_file.data = array.array("B", b"solid knuckle\n")
    arrow.mesh_use_embedded_materials = True
    text = Marker(ns="labels", id=1000 + i, type=Marker.TEXT_VIEW_FACING, action=Marker.ADD,
                  text=f"step {i}")
    text.pose.orientation.w = 1.0
    return MarkerArray(markers=[arrow, text])


def make_joints(i: int, ns: int) -> JointState:
    m = JointState()
    m.header.stamp = _stamp(ns)
    m.name = ["steer_rack", "wheel_spin", "damper"]
    m.position = [0.001 * i, 2.0 * math.pi, -0.05]
    m.velocity = [0.0, 1.5, float("inf")]
    m.effort = [float("nan"), -1.0, 250.0]
    return m


FACTORIES = {
    "/kc/wheel_pose": (make_pose, 40),
    "/kc/contact_wrench": (make_wrench, 40),
    "/kc/run_info": (make_string, 1),
    "/diagnostics": (make_diagnostics, 10),
    "/kc/markers": (make_markers, 20),
    "/joint_states": (make_joints, 40),
}


def build_messages() -> list[tuple[str, object, int]]:
    """Interleaved (topic, msg, stamp_ns) in time order; stamps 1 ms apart."""
    out = []
    step = 0
    for i in range(max(n for _, n in FACTORIES.values())):
        for topic, (factory, count) in FACTORIES.items():
            if i < count:
                ns = T0_NS + step * 1_000_000
                out.append((topic, factory(i, ns), ns))
                step += 1
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> dict:
    """One bag directory with all six message types, small chunks, an attachment, metadata."""
    bag = tmp_path_factory.mktemp("rec") / "kc_run"
    messages = build_messages()
    with Ros2McapWriter(bag, bag_dir=True, max_chunk_messages=25,
                        custom_data={"vehicle": "reference_car"}) as writer:
        writer.attach("config.yaml", b"vehicle: reference_car\n", "application/yaml",
                      log_time_ns=T0_NS)
        writer.add_metadata("virtual_kc", {"sequence": "lateral_compliance", "units": "SI"})
        for topic, msg, ns in messages:
            writer.write(topic, msg, ns, TOPICS[topic][1])
    return {"bag": bag, "mcap": writer.mcap_path, "messages": messages}


# ---------------------------------------------------------------------------------------------
# field-by-field comparison of an rclpy message with a rosbags-deserialized one
# ---------------------------------------------------------------------------------------------

def _scalars(value):
    if isinstance(value, (bytes, bytearray)):
        return list(value)
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, array.array):
        return value.tolist()
    return value


def _same_scalar(a, b) -> bool:
    if isinstance(a, float) or isinstance(b, float):
        return (math.isnan(a) and math.isnan(b)) or a == b
    return a == b


def assert_same(ros_msg, other, path: str = "msg") -> None:
    for field, idl_type in ros_msg.get_fields_and_field_types().items():
        a, b = getattr(ros_msg, field), getattr(other, field)
        where = f"{path}.{field}"
        if hasattr(a, "get_fields_and_field_types"):
            assert_same(a, b, where)
            continue
        if idl_type == "octet":  # rclpy: bytes of length 1, rosbags: int
            assert a == (b if isinstance(b, bytes) else bytes([b])), f"{where}: {a!r} != {b!r}"
            continue
        a, b = _scalars(a), _scalars(b)
        if isinstance(a, list):
            assert len(a) == len(b), where
            for k, (x, y) in enumerate(zip(a, b)):
                if hasattr(x, "get_fields_and_field_types"):
                    assert_same(x, y, f"{where}[{k}]")
                else:
                    assert _same_scalar(x, _scalars(y)), f"{where}[{k}]: {x!r} != {y!r}"
        else:
            assert _same_scalar(a, b), f"{where}: {a!r} != {b!r}"


# ---------------------------------------------------------------------------------------------
# (a) rosbags
# ---------------------------------------------------------------------------------------------

def test_rosbags_anyreader_reads_every_message_of_the_bag_dir(recorded):
    from rosbags.highlevel import AnyReader

    expected = recorded["messages"]
    with AnyReader([recorded["bag"]]) as reader:  # checks each type hash against the schemas
        conns = {c.topic: c for c in reader.connections}
        assert set(conns) == set(TOPICS)
        for topic, (msgtype, qos) in TOPICS.items():
            conn = conns[topic]
            assert conn.msgtype == msgtype
            assert conn.msgcount == FACTORIES[topic][1]
            assert conn.digest == msgdefs.type_description_hash(msgtype)
            offered = conn.ext.offered_qos_profiles[0]
            assert offered.reliability.name.lower() == qos.reliability
            assert offered.durability.name.lower() == qos.durability
            assert offered.history.name.lower() == qos.history
            assert offered.depth == qos.depth
        got = [(c.topic, t, reader.deserialize(raw, c.msgtype))
               for c, t, raw in reader.messages()]
    assert len(got) == len(expected)
    for (topic, msg, ns), (rtopic, rns, rmsg) in zip(expected, got):
        assert (rtopic, rns) == (topic, ns)
        assert_same(msg, rmsg, topic)


def test_rosbags_reader_opens_the_bare_mcap(recorded):
    from rosbags.rosbag2 import Reader

    with Reader(recorded["mcap"]) as reader:
        assert reader.message_count == len(recorded["messages"])
        assert {t: i.msgcount for t, i in reader.topics.items()} == {
            t: n for t, (_, n) in FACTORIES.items()}
        assert reader.start_time == T0_NS
        stamps = [t for _, t, _ in reader.messages()]
    assert stamps == [ns for _, _, ns in recorded["messages"]]


# ---------------------------------------------------------------------------------------------
# (b) mcap summary, schemas, channels
# ---------------------------------------------------------------------------------------------

def test_mcap_summary_statistics_indexes_and_schemas(recorded):
    with open(recorded["mcap"], "rb") as handle:
        reader = make_reader(handle)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == "ros2"
    assert header.library.startswith("virtual_kc ")
    assert summary is not None and summary.statistics is not None
    stats = summary.statistics
    by_topic = {ch.topic: ch for ch in summary.channels.values()}
    assert set(by_topic) == set(TOPICS)
    for topic, (msgtype, qos) in TOPICS.items():
        channel = by_topic[topic]
        assert stats.channel_message_counts[channel.id] == FACTORIES[topic][1]
        assert channel.message_encoding == "cdr"
        schema = summary.schemas[channel.schema_id]
        assert (schema.name, schema.encoding) == (msgtype, "ros2msg")
        assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", channel.metadata["topic_type_hash"])
        profiles = yaml.safe_load(channel.metadata["offered_qos_profiles"])
        assert profiles == [qos.to_rosbag2_dict()]
        assert profiles[0]["reliability"] in ("reliable", "best_effort")  # v9: strings, not ints
        assert profiles[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
    assert stats.message_count == len(recorded["messages"])
    assert stats.message_start_time == T0_NS
    assert stats.message_end_time == recorded["messages"][-1][2]
    assert stats.attachment_count == 1
    # 151 messages, a chunk closed every 25 -> 7 chunks, each with message indexes
    assert stats.chunk_count == len(summary.chunk_indexes) == 7
    assert all(ci.message_index_offsets and ci.compression in ("zstd", "lz4", "")
               for ci in summary.chunk_indexes)
    assert len(summary.attachment_indexes) == 1
    assert [m.name for m in summary.metadata_indexes].count("rosbag2") == 1

    pose_schema = summary.schemas[by_topic["/kc/wheel_pose"].schema_id].data.decode()
    pose_msg_file = msgdefs.package_share_directory("geometry_msgs") / "msg" / "PoseStamped.msg"
    assert pose_schema.startswith(pose_msg_file.read_text())
    assert f"\n{DELIM}\nMSG: std_msgs/Header\n" in pose_schema
    assert f"\n{DELIM}\nMSG: builtin_interfaces/Time\n" in pose_schema
    assert "MSG: std_msgs/msg/" not in pose_schema
    blocks = pose_schema.split(f"\n{DELIM}\n")
    names = [b.split("\n", 1)[0] for b in blocks[1:]]
    assert names == ["MSG: geometry_msgs/Pose", "MSG: geometry_msgs/Point",
                     "MSG: geometry_msgs/Quaternion", "MSG: std_msgs/Header",
                     "MSG: builtin_interfaces/Time"]  # sorted, depth first, once each


def test_full_definitions_list_each_dependency_once():
    text = msgdefs.full_message_definition("visualization_msgs/msg/MarkerArray").text
    names = re.findall(rf"^{DELIM}\nMSG: (\S+)$", text, flags=re.M)
    assert len(names) == len(set(names))
    assert {"visualization_msgs/Marker", "std_msgs/Header", "sensor_msgs/CompressedImage",
            "visualization_msgs/MeshFile", "builtin_interfaces/Duration"} <= set(names)


def test_idl_fallback_form_parses_with_rosbags():
    from rosbags.typesys import get_types_from_idl

    text = msgdefs._build("geometry_msgs/msg/PoseStamped", ".idl", "IDL")
    assert text.startswith(f"{DELIM}\nIDL: geometry_msgs/msg/PoseStamped\n")
    types = {}
    for part in text.split(f"{DELIM}\n")[1:]:
        header, idl = part.split("\n", 1)
        assert header.startswith("IDL: ")
        # rosbags' IDL grammar (0.11.9) has no preprocessor; the #include lines only name the
        # dependencies, whose definitions follow in their own blocks.
        types.update(get_types_from_idl(re.sub(r"(?m)^#include .*$", "", idl)))
    assert {"geometry_msgs/msg/PoseStamped", "std_msgs/msg/Header",
            "builtin_interfaces/msg/Time"} <= set(types)


@pytest.mark.ros
def test_type_hashes_equal_what_rclpy_reports():
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("vkc_type_hash_probe", context=context)
        try:
            for k, (msgtype, qos) in enumerate(TOPICS.values()):
                topic = f"/vkc_hash_probe_{k}"
                node.create_publisher(msgdefs.get_message(msgtype), topic, qos.to_rclpy())
                infos = node.get_publishers_info_by_topic(topic)
                assert infos, topic
                assert str(infos[0].topic_type_hash) == msgdefs.type_description_hash(msgtype)
                assert infos[0].qos_profile.reliability == qos.to_rclpy().reliability
                assert infos[0].qos_profile.durability == qos.to_rclpy().durability
        finally:
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)


# ---------------------------------------------------------------------------------------------
# (c) rosbag2 metadata
# ---------------------------------------------------------------------------------------------

def test_rosbag2_metadata_record_and_metadata_yaml(recorded):
    meta = read_bag_metadata(recorded["mcap"])
    assert meta["version"] == 9
    assert meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == len(recorded["messages"])
    assert meta["starting_time"]["nanoseconds_since_epoch"] == T0_NS
    assert meta["duration"]["nanoseconds"] == recorded["messages"][-1][2] - T0_NS
    assert meta["relative_file_paths"] == ["kc_run_0.mcap"]
    assert meta["files"][0]["path"] == "kc_run_0.mcap"
    assert meta["files"][0]["message_count"] == len(recorded["messages"])
    assert meta["compression_format"] == "" and meta["compression_mode"] == ""
    assert meta["custom_data"] == {"vehicle": "reference_car"}
    assert meta["ros_distro"]
    topics = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    for topic, (msgtype, qos) in TOPICS.items():
        tm = topics[topic]["topic_metadata"]
        assert topics[topic]["message_count"] == FACTORIES[topic][1]
        assert tm["type"] == msgtype and tm["serialization_format"] == "cdr"
        assert tm["offered_qos_profiles"] == [qos.to_rosbag2_dict()]  # v9: a list, not a string
        assert tm["type_description_hash"] == msgdefs.type_description_hash(msgtype)

    on_disk = yaml.safe_load((recorded["bag"] / "metadata.yaml").read_text())
    assert on_disk == {"rosbag2_bagfile_information": meta}
    assert read_bag_metadata(recorded["bag"]) == meta  # a bag directory works as path too

    names = [name for name, _ in read_metadata(recorded["mcap"])]
    assert names == ["virtual_kc", "rosbag2"]
    assert read_metadata(recorded["mcap"])[0][1] == {"sequence": "lateral_compliance",
                                                     "units": "SI"}
    [att] = read_attachments(recorded["mcap"])
    assert (att.name, att.media_type, att.data, att.log_time_ns) == (
        "config.yaml", "application/yaml", b"vehicle: reference_car\n", T0_NS)


def test_iter_messages_and_deserialize_round_trip(recorded):
    got = list(iter_messages(recorded["bag"]))
    assert [(m.topic, m.log_time_ns) for m in got] == [
        (t, ns) for t, _, ns in recorded["messages"]]
    for message, (_, original, _) in zip(got, recorded["messages"]):
        assert message.msgtype == msgdefs.msgtype_name(original)
        assert_same(original, deserialize(message.msgtype, message.data))
        assert QosSpec.from_rosbag2_dict(message.qos) == TOPICS[message.topic][1]
    only = list(iter_messages(recorded["mcap"], topics=["/kc/run_info"]))
    assert [m.topic for m in only] == ["/kc/run_info"]
    assert deserialize(only[0].msgtype, only[0].data).data == make_string(0, 0).data


# ---------------------------------------------------------------------------------------------
# (d) crash: what survives a killed writer
# ---------------------------------------------------------------------------------------------

CRASH_SCRIPT = textwrap.dedent("""
    import os, signal, sys, time
    sys.path.insert(0, {root!r})
    from std_msgs.msg import String
    from virtual_kc.sinks.mcap_ros2 import Ros2McapWriter, QosSpec
    w = Ros2McapWriter({path!r}, max_chunk_messages=5, chunk_size=1 << 20).open()
    w.attach("config.yaml", b"a: 1\\n", "application/yaml", log_time_ns=1)
    for i in range(12):            # chunks close after messages 5 and 10
        w.write("/auto", String(data=f"auto {{i}}"), 1000 + i)
    w.write("/flushed", String(data="flushed"), 2000, QosSpec(durability="transient_local"))
    w.flush()                      # closes the chunk holding auto 10, auto 11 and flushed
    for i in range(3):             # stays in the open chunk: lost
        w.write("/lost", String(data=f"lost {{i}}"), 3000 + i)
    if {mode!r} == "exit":
        os._exit(0)                # no close(), no atexit
    print("ready", flush=True)
    time.sleep(60)                 # the test sends SIGKILL
""")


def _killed_writer_file(path: Path, mode: str) -> Path:
    """Run CRASH_SCRIPT in a subprocess that ends by os._exit ("exit") or SIGKILL ("sigkill")."""
    script = CRASH_SCRIPT.format(root=str(REPO_ROOT), path=str(path), mode=mode)
    if mode == "exit":
        subprocess.run([sys.executable, "-c", script], check=True, timeout=60)
    else:
        proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
        try:
            assert proc.stdout.readline().strip() == "ready"
            proc.send_signal(signal.SIGKILL)
            assert proc.wait(timeout=30) == -signal.SIGKILL
        finally:
            proc.kill()
            proc.wait()
    return path


#: What CRASH_SCRIPT's killed writer leaves readable: the 10 messages of the two chunks closed
#: by max_chunk_messages=5, the 3 of the chunk closed by flush(); not the 3 of the open chunk.
SURVIVORS = [("/auto", f"auto {i}", 1000 + i) for i in range(12)] + [("/flushed", "flushed", 2000)]


@pytest.mark.parametrize("mode", ["exit", "sigkill"])
def test_killed_writer_leaves_completed_chunks_readable(tmp_path, mode):
    path = _killed_writer_file(tmp_path / "crashed.mcap", mode)
    assert not is_finished(path)
    with pytest.raises(UnfinishedMcapError):
        list(iter_messages(path))
    got = [(m.topic, deserialize(m.msgtype, m.data).data, m.log_time_ns)
           for m in iter_messages(path, recover=True)]
    assert got == SURVIVORS
    [att] = read_attachments(path, recover=True)
    assert att.data == b"a: 1\n"
    with pytest.raises(LookupError):  # the rosbag2 record is written by close() only
        read_bag_metadata(path, recover=True)

    # The mcap package's own streaming reader sees the same records and then hits end of file.
    from mcap.exceptions import EndOfFile
    from mcap.records import Chunk, Footer

    chunks = 0
    with open(path, "rb") as handle, pytest.raises(EndOfFile):
        for record in StreamReader(handle, emit_chunks=True).records:
            assert not isinstance(record, Footer)
            chunks += isinstance(record, Chunk)
    assert chunks == 3


# ---------------------------------------------------------------------------------------------
# (e) close on error
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("error", [RuntimeError, KeyboardInterrupt])
def test_exception_inside_with_still_finishes_the_file(tmp_path, error):
    path = tmp_path / "interrupted.mcap"
    with pytest.raises(error):
        with Ros2McapWriter(path, compression="none") as writer:
            for i in range(7):
                writer.write("/s", String(data=str(i)), T0_NS + i)
            raise error("solver blew up")
    assert is_finished(path)
    assert [deserialize(m.msgtype, m.data).data for m in iter_messages(path)] == [
        str(i) for i in range(7)]
    assert read_bag_metadata(path)["message_count"] == 7
    writer.close()  # idempotent
    with pytest.raises(RuntimeError):
        writer.write("/s", String(data="late"), T0_NS)


def test_signals_during_close_are_delivered_after_it():
    with pytest.raises(KeyboardInterrupt):
        with hold_signals():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # the handler has run by now; it only recorded the signal
            finished = True
    assert finished


def test_writer_rejects_bad_input(tmp_path):
    path = tmp_path / "x.mcap"
    path.write_bytes(b"")
    with pytest.raises(FileExistsError):
        Ros2McapWriter(path).open()
    with Ros2McapWriter(path, overwrite=True) as writer:
        writer.write("/s", String(data="a"), 5)
        with pytest.raises(ValueError):
            writer.write("/s", PoseStamped(), 6)  # another type on the same topic
        with pytest.raises(ValueError):
            writer.write("/s", String(), 7, QosSpec(reliability="best_effort"))
        with pytest.raises(ValueError):
            writer.write("/s", String(), -1)
        with pytest.raises(TypeError):
            writer.write("/s", String(), 1.5)  # type: ignore[arg-type]
        with pytest.raises(ValueError):
            writer.add_metadata("rosbag2", {"a": "b"})
        writer.add_topic("/never_written", "sensor_msgs/msg/JointState")
    with open(path, "rb") as handle:
        summary = make_reader(handle).get_summary()
    assert {c.topic for c in summary.channels.values()} == {"/s", "/never_written"}
    meta = read_bag_metadata(path)
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in meta["topics_with_message_count"]} == {"/s": 1, "/never_written": 0}


def test_empty_file_is_valid(tmp_path):
    path = tmp_path / "empty.mcap"
    Ros2McapWriter(path).open().close()
    assert is_finished(path) and list(iter_messages(path)) == []
    meta = read_bag_metadata(path)
    assert meta["message_count"] == 0
    assert meta["starting_time"]["nanoseconds_since_epoch"] == 2**63 - 1  # as rosbag2 writes it


# ---------------------------------------------------------------------------------------------
# QosSpec
# ---------------------------------------------------------------------------------------------

def test_qos_spec_conversions():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy

    spec = QosSpec(reliability="best_effort", durability="transient_local", depth=3)
    profile = spec.to_rclpy()
    assert profile.reliability == ReliabilityPolicy.BEST_EFFORT
    assert profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert profile.history == HistoryPolicy.KEEP_LAST and profile.depth == 3
    assert QosSpec.from_rosbag2_dict(spec.to_rosbag2_dict()) == spec
    assert QosSpec.from_rosbag2_dict(yaml.safe_load(spec.offered_qos_profiles_yaml())[0]) == spec
    # a v8 profile (enums as ints) and one recorded from the graph (history unknown, depth 0)
    assert QosSpec.from_rosbag2_dict({"history": 1, "depth": 4, "reliability": 2,
                                      "durability": 1}) == dataclasses.replace(spec, depth=4)
    assert QosSpec.from_rosbag2_dict({"history": "unknown", "depth": 0,
                                      "reliability": "reliable",
                                      "durability": "volatile"}) == QosSpec()
    for bad in ({"reliability": "sometimes"}, {"durability": "forever"}, {"history": "all"},
                {"depth": 0}):
        with pytest.raises(ValueError):
            QosSpec(**bad)


# ---------------------------------------------------------------------------------------------
# rerun CLI
# ---------------------------------------------------------------------------------------------

def _rerun_mcap(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(RERUN), "mcap", *args], capture_output=True, text=True,
                          timeout=300)


def _rerun_has_mcap_check() -> bool:
    if not RERUN.exists():
        return False
    return _rerun_mcap("check", "--help").returncode == 0


@pytest.mark.skipif(not _rerun_has_mcap_check(), reason="rerun CLI has no 'mcap check'")
def test_rerun_mcap_check_and_info_accept_the_file(recorded, tmp_path):
    check = _rerun_mcap("check", "--full", str(recorded["mcap"]))
    assert check.returncode == 0, check.stderr
    rows = [line.split() for line in check.stdout.splitlines()]
    statuses = {row[-2]: row[0] for row in rows if len(row) >= 5 and row[-2] in TOPICS}
    assert statuses == {topic: "ok" for topic in TOPICS}, check.stdout
    info = _rerun_mcap("info", str(recorded["mcap"]))
    assert info.returncode == 0, info.stderr
    assert re.search(r"Profile\s+ros2", info.stdout)
    assert re.search(rf"Messages\s+{len(recorded['messages'])}\b", info.stdout)
    assert "multiple" not in info.stderr  # one rosbag2 metadata record


@pytest.mark.skipif(not _rerun_has_mcap_check(), reason="rerun CLI has no 'mcap info'")
def test_rerun_mcap_recovers_a_killed_writers_file(tmp_path):
    path = _killed_writer_file(tmp_path / "crashed.mcap", "exit")
    assert _rerun_mcap("check", str(path)).returncode != 0  # no summary: refused without --recover
    info = _rerun_mcap("info", "--recover", str(path))
    assert info.returncode == 0, info.stderr
    assert re.search(rf"Messages\s+{len(SURVIVORS)}\b", info.stdout), info.stdout
    assert re.search(r"Summary\s+reconstructed", info.stdout), info.stdout


def test_yaml_texts_are_the_pure_python_dumpers(recorded):
    """The bag metadata and QoS YAML (libyaml's emitter when available, QoS texts cached) are
    exactly what yaml.safe_dump writes."""
    from virtual_kc.sinks import mcap_ros2

    def reference(data):
        return yaml.safe_dump(data, sort_keys=False, default_flow_style=False).rstrip("\n")

    meta = read_bag_metadata(recorded["mcap"])
    meta["custom_data"] = {"a b": "x: y", "empty": "", "quote'": '"q"', "long": "w " * 80,
                           "unicode": "Zürich"}
    assert mcap_ros2._dump_yaml(meta) == reference(meta)
    for q in (QosSpec(), QosSpec("best_effort", "transient_local", "keep_all", 7)):
        assert q.offered_qos_profiles_yaml() == reference([q.to_rosbag2_dict()])
        assert q.offered_qos_profiles_yaml() is q.offered_qos_profiles_yaml()


def test_write_serialized_many_writes_the_file_add_message_writes(tmp_path, monkeypatch):
    """The batched path (Message records appended to the chunk in one write) against the mcap
    library's own add_message: the same bytes, chunks closed at the same points."""
    import virtual_kc.sinks.mcap_ros2 as m

    def write(name, fast):
        monkeypatch.setattr(m, "_FAST_MCAP", m._FAST_MCAP if fast else ())
        path = tmp_path / name / "x.mcap"  # the same name: the rosbag2 metadata holds it
        with m.Ros2McapWriter(path, chunk_size=10**7) as w:
            for i in range(60):
                w.write_serialized_many([("/a", "std_msgs/msg/String", b"\x00\x01\x00\x00" + bytes([i % 7]) * (3 + i), None),
                                         ("/b", "std_msgs/msg/String", b"\x00\x01\x00\x00xyz", None)], 1000 + i)
                if i % 10 == 9:
                    w.flush()
        return path.read_bytes()

    assert m._MCAP_VERSION in m._FAST_MCAP  # else this compares the library with itself
    fast, slow = write("fast", True), write("slow", False)
    assert fast == slow
    msgs = list(iter_messages(tmp_path / "fast" / "x.mcap"))
    assert [x.log_time_ns for x in msgs if x.topic == "/a"] == list(range(1000, 1060))
