"""Tests of virtual_kc.sinks.mcap_sink: the per-run rosbag2 recording of the rig's messages.

Synthetic StepRecords from the real solver are written with make_mcap_sink; the file is read
back with rosbags (every message deserializes) and the mcap package's summary reader (schemas,
channels, statistics, chunk and message indexes), and a SIGKILLed writer leaves every completed
step readable. The recording of a real run (run_sequence) is checked in test_rig_node.py.
"""
from __future__ import annotations

import hashlib
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from subprocesses import kill_after_progress
from virtual_kc import LoadCase, load_model, solve
from virtual_kc.kc.stream import step_record
from rclpy.serialization import serialize_message

from virtual_kc.sinks import ros_messages as rm
from virtual_kc.sinks.msgdefs import msgtype_name
from virtual_kc.sinks.mcap_reader import deserialize, is_finished, iter_messages, read_attachments, read_metadata
from virtual_kc.sinks.mcap_sink import (BAG_DIRNAME, METADATA_NAME, RUN_METADATA_NAME, McapSink,
                                        make_mcap_sink, mcap_path_of)

N = 4
T0 = 1_800_000_000_000_000_000
SEQ_TEXT = "name: synthetic\nphases:\n- name: lat\n  sweep: {Fy_N: {from: 0, to: -3000, steps: 4}}\n"


class FakeSequence:
    name = "synthetic"
    file = "/somewhere/synthetic.yaml"
    text = SEQ_TEXT
    n_steps = N


@pytest.fixture(scope="module")
def model():
    return load_model("double_wishbone.yaml")


@pytest.fixture(scope="module")
def steps(model):
    out = []
    for i in range(N):
        fy = -1000.0 * i
        r = solve(model, LoadCase.at_wheel(model, force_N=(0, fy, 4709)))
        out.append(step_record(i, f"lat/{i:03d}", "lat", {"Fy_N": fy}, r))
    return out


def _per_step_topics(model, ns="/virtual_kc"):
    layout = rm.layout_of_model(model)
    return [rm.join_topic(ns, s.name)
            for s in rm.topic_specs(layout["bushing_names"], layout["rod_names"])
            if s.name != rm.SETUP_TOPIC]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, model, steps):
    run_dir = tmp_path_factory.mktemp("run")
    ctx = rm.PublishContext(clock=rm.StepClock(period_ns=2_000_000, t0_ns=T0))
    with rm.use_context(ctx):
        sink = make_mcap_sink(run_dir, model, FakeSequence())
    with sink:
        for s in steps:
            sink.write(s)
    return run_dir


def test_layout_is_a_bag_directory(recorded):
    bag = recorded / BAG_DIRNAME
    assert sorted(p.name for p in bag.iterdir()) == ["bag_0.mcap", "metadata.yaml"]
    assert mcap_path_of(recorded) == bag / "bag_0.mcap"
    assert is_finished(mcap_path_of(recorded))
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["storage_identifier"] == "mcap" and info["relative_file_paths"] == ["bag_0.mcap"]


def test_rosbags_reads_every_message(recorded, model):
    counts = {}
    with AnyReader([recorded / BAG_DIRNAME]) as reader:
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if hasattr(msg, "header"):
                assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == t
    assert counts.pop("/virtual_kc/setup") == 1
    assert counts == {t: N for t in _per_step_topics(model)}


def test_mcap_summary_indexes_and_counts(recorded, model):
    with open(mcap_path_of(recorded), "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    by_topic = {c.topic: summary.statistics.channel_message_counts[cid]
                for cid, c in summary.channels.items()}
    assert by_topic.pop("/virtual_kc/setup") == 1
    assert by_topic == {t: N for t in _per_step_topics(model)}
    assert summary.chunk_indexes, "no chunk index"
    indexed = set()
    for ci in summary.chunk_indexes:
        indexed |= set(ci.message_index_offsets)
    assert indexed == set(summary.channels), "every channel has message indexes"
    # a run's recorder closes its chunk every RUN_FLUSH_S (McapSink's default: every step), so
    # these N steps, written at once, share fewer chunks than one per step
    assert 1 <= len(summary.chunk_indexes) < N
    names = {s.name for s in summary.schemas.values()}
    assert "visualization_msgs/msg/MarkerArray" in names and all(
        s.encoding == "ros2msg" for s in summary.schemas.values())
    assert {a.name for a in summary.attachment_indexes} == {"model.yaml", "sequence.yaml"}


def test_stamps_qos_and_same_messages_as_live(recorded, model, steps):
    msgs = list(iter_messages(recorded / BAG_DIRNAME))
    status = [m for m in msgs if m.topic == "/virtual_kc/status"]
    assert [m.log_time_ns for m in status] == [T0 + i * 2_000_000 for i in range(N)]
    assert next(m for m in msgs if m.topic.endswith("/setup")).qos["durability"] == "transient_local"
    pose_qos = next(m for m in msgs if m.topic.endswith("/wheel/pose")).qos
    assert (pose_qos["reliability"], pose_qos["history"], pose_qos["depth"]) == (
        "reliable", "keep_last", N)
    # the very mapping the live publisher uses, with the same stamp
    expected = rm.step_messages(steps[2], stamp=T0 + 4_000_000, n_steps=N,
                                **rm.layout_of_model(model))
    got = {m.topic: deserialize(m.msgtype, m.data) for m in msgs
           if m.log_time_ns == T0 + 4_000_000 and not m.topic.endswith("/setup")}
    assert list(got) == [f"/virtual_kc/{t}" for t, _ in expected]
    for topic, msg in expected:  # round trip: float32 fields (colours) are rounded on the wire
        assert got[f"/virtual_kc/{topic}"] == deserialize(msgtype_name(msg),
                                                          serialize_message(msg)), topic


def test_attachments_and_metadata(recorded, model):
    att = {a.name: a for a in read_attachments(recorded / BAG_DIRNAME)}
    assert att["model.yaml"].data.decode() == model.source_text
    assert att["sequence.yaml"].data.decode() == SEQ_TEXT
    assert att["model.yaml"].media_type == "application/yaml"
    meta = dict(read_metadata(recorded / BAG_DIRNAME))
    m = meta[METADATA_NAME]
    assert m["sequence_sha256"] == hashlib.sha256(SEQ_TEXT.encode()).hexdigest()
    assert m["model_sha256"] == hashlib.sha256(model.source_text.encode()).hexdigest()
    assert m["virtual_kc_version"] and m["solver_settings"].startswith("{")
    assert m["stamp_period_ns"] == "2000000" and m["n_steps"] == str(N)
    assert int(m["recording_start_ns"]) > 0 and m["frame_id"] == "vehicle"
    assert meta[RUN_METADATA_NAME]["steps_written"] == str(N)
    assert meta[RUN_METADATA_NAME]["outcome"] == "completed"
    setup = next(m for m in iter_messages(recorded / BAG_DIRNAME, ["/virtual_kc/setup"]))
    text = deserialize(setup.msgtype, setup.data).data
    assert yaml.safe_load(text)["model_yaml"] == model.source_text


def test_failed_step_is_recorded_on_status_only(tmp_path, model, steps):
    import dataclasses

    bad = dataclasses.replace(steps[1], converged=False, message="diverged")
    with McapSink(tmp_path / "bag", model=model, sequence=FakeSequence()) as sink:
        sink.write(steps[0])
        sink.write(bad)
    per_index = {}
    for m in iter_messages(tmp_path / "bag"):
        per_index.setdefault(m.log_time_ns, []).append(m.topic)
    counts = sorted(len(v) for v in per_index.values())
    assert counts[0] == 1  # the failed step: status only
    assert counts[-1] == len(_per_step_topics(model)) + 1  # step 0 plus the setup


def test_close_on_exception_finishes_file_and_is_idempotent(tmp_path, model, steps):
    sink = McapSink(tmp_path / "bag", model=model, sequence=FakeSequence())
    with pytest.raises(KeyboardInterrupt):
        with sink:
            sink.write(steps[0])
            raise KeyboardInterrupt
    sink.close()
    assert is_finished(sink.mcap_path)
    meta = dict(read_metadata(tmp_path / "bag"))
    assert meta[RUN_METADATA_NAME]["outcome"] == "KeyboardInterrupt"
    assert meta[RUN_METADATA_NAME]["steps_written"] == "1"


KILL_SCRIPT = textwrap.dedent("""
    import sys, time
    from virtual_kc import LoadCase, load_model, solve
    from virtual_kc.kc.stream import step_record
    from virtual_kc.sinks.mcap_sink import McapSink
    m = load_model("double_wishbone.yaml")
    sink = McapSink(sys.argv[1], model=m, sequence=None, n_steps=100)
    sink.open()
    for i in range(100):
        r = solve(m, LoadCase.at_wheel(m, force_N=(0, -30.0 * i, 4709)))
        sink.write(step_record(i, f"s/{i:03d}", "s", {"Fy_N": -30.0 * i}, r))
        print("WROTE", i, flush=True)
        time.sleep(0.05)
""")


def test_sigkill_keeps_every_completed_step(tmp_path, model):
    bag = tmp_path / "bag"
    proc = subprocess.Popen([sys.executable, "-c", KILL_SCRIPT, str(bag)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    written = kill_after_progress(proc, "WROTE", 3, 20)
    assert written >= 3, proc.stderr.read()
    mcap = bag / "bag_0.mcap"
    assert not is_finished(mcap) and not (bag / "metadata.yaml").exists()
    msgs = list(iter_messages(bag, recover=True))
    per_stamp = {}
    for m in msgs:
        per_stamp.setdefault(m.log_time_ns, set()).add(m.topic)
    full = set(_per_step_topics(model))
    complete = [s for s, topics in per_stamp.items() if full <= topics]
    # every step reported WROTE is there completely; at most the one being written is missing
    assert len(complete) >= written + 1
    assert all(full <= topics for topics in per_stamp.values())  # no step is half-written
    for m in msgs:
        deserialize(m.msgtype, m.data)
    names = {a.name for a in read_attachments(bag, recover=True)}
    assert names == {"model.yaml", "sequence.yaml"}


_TIMES = ("recording_start_ns", "recording_start", "recording_end_ns")  # when, not what


def _recording_of(bag):
    """Everything a bag holds, but the wall-clock times of its writing: messages (topic, type,
    log time, bytes), channels' QoS, attachments, metadata records, rosbag2's metadata.yaml."""
    from virtual_kc.sinks.mcap_reader import read_bag_metadata

    msgs = [(m.topic, m.msgtype, m.log_time_ns, bytes(m.data)) for m in iter_messages(bag)]
    with open(mcap_path_of(bag.parent), "rb") as f:
        summary = make_reader(f).get_summary()
    channels = sorted((c.topic, c.message_encoding, dict(c.metadata)) for c in summary.channels.values())
    attachments = [(a.name, a.media_type, a.data) for a in read_attachments(bag)]
    metadata = [(name, {k: v for k, v in d.items() if k not in _TIMES})
                for name, d in read_metadata(bag) if name != "rosbag2"]
    info = read_bag_metadata(bag)
    for key in ("starting_time", "duration"):
        info.pop(key, None)
    return msgs, channels, attachments, metadata, info


def test_a_forwarding_sink_in_a_side_process_records_the_same_bag(tmp_path, model, steps):
    """ForwardingMcapSink (the rig's recorder beside its Rerun file): each step serialized here
    once, its bytes written there. The bag is the in-process recorder's, message for message,
    with a namespace and a remapped topic, the messages outside the step stream (the live rig's
    commands, with their QoS) and the run metadata; only the times of writing differ."""
    from virtual_kc.sinks.mcap_sink import forwarding_mcap_sink
    from virtual_kc.sinks.side_process import SideProcess

    meta = {"planned_steps": N, "sequence": "synthetic"}
    command = serialize_message(rm.part_message("joints", ((1, 2), "", ["input/Fy_N"], [1.0], [], [])))

    def record(sink):
        with sink:
            sink.register_topics([("command", "sensor_msgs/msg/JointState", rm.command_qos())])
            for s in steps:
                sink.write(s)
                sink.write_serialized("command", "sensor_msgs/msg/JointState", command,
                                      T0 + 17 * int(s.index), rm.command_qos())
            sink.flush()

    def context():
        ctx = rm.PublishContext(namespace="/front", clock=rm.StepClock(period_ns=2_000_000, t0_ns=T0))
        ctx.topic_names["wheel/pose"] = "/front/remapped/pose"
        return ctx

    here = tmp_path / "here"
    record(make_mcap_sink(here, model, FakeSequence(), context=context(), meta=meta))
    there = tmp_path / "there"
    with SideProcess(("virtual_kc.sinks.mcap_sink",)) as side:
        sink = forwarding_mcap_sink(side, there, model=model, sequence=FakeSequence(), context=context(),
                                    meta=meta)
        record(sink)
        assert sink.steps_written == N
    a, b = _recording_of(here / BAG_DIRNAME), _recording_of(there / BAG_DIRNAME)
    assert len(a[0]) == N * (len(_per_step_topics(model)) + 1) + 1  # + the commands, the setup
    assert "/front/remapped/pose" in {m[0] for m in a[0]}
    assert a == b
    assert is_finished(mcap_path_of(there))
