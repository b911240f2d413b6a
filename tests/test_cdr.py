"""virtual_kc.sinks.cdr: the CDR bytes written straight from ros_messages.step_parts.

For every topic of every bundled model (converged, failed and paced/decimated steps): rclpy
deserializes the bytes into exactly the message step_messages makes, rclpy's own serialization
has the same length (the bytes differ at most in padding, which rclpy leaves uninitialised), and
rosbags, an independent CDR implementation, reads them with the same values.
"""
from __future__ import annotations

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore

from virtual_kc import load_model
from virtual_kc.kc.runner import iter_steps
from virtual_kc.kc.sequence_file import sequence_from_text
from virtual_kc.resources import bundled_names
from virtual_kc.sinks import cdr
from virtual_kc.sinks import ros_messages as rm
from virtual_kc.sinks.msgdefs import msgtype_name

STAMP = 1_700_000_000_123_456_789
SWEEP = """
name: cdr_check
base: {Fz_N: 4709}
phases:
  - name: sweep
    sweep: {Fy_N: {from: -3000, to: 3000, steps: 3}, Mz_Nm: {from: -50, to: 50, steps: 3}}
"""


def _steps(model_file):
    model = load_model(model_file)
    steps = list(iter_steps(model, sequence_from_text(SWEEP)))
    if model_file == "double_wishbone.yaml":  # and a step that did not converge (status only)
        steps += list(iter_steps(model, "overload", on_failure="continue"))[-1:]
        assert not steps[-1].converged
    return model, steps


@pytest.mark.parametrize("model_file", [n for n in bundled_names("config")])
def test_cdr_bytes_are_the_messages_of_step_messages(model_file):
    model, steps = _steps(model_file)
    layout = rm.layout_of_model(model)
    store = get_typestore(Stores.ROS2_JAZZY)
    for step in steps:
        for geometry in (True, False):
            kw = dict(stamp=STAMP + step.index, n_steps=len(steps), geometry=geometry, **layout)
            msgs = rm.step_messages(step, **kw)
            data = cdr.encode_parts(rm.step_parts(step, **kw))
            assert [t for t, _ in msgs] == [t for t, _, _ in data]
            for (topic, msg), (_, msgtype, raw) in zip(msgs, data):
                assert msgtype == msgtype_name(msg)
                reference = serialize_message(msg)
                assert len(raw) == len(reference), topic
                back = deserialize_message(raw, type(msg))
                assert back == deserialize_message(reference, type(msg)), topic
                other = store.deserialize_cdr(raw, msgtype)  # strict about the length, too
                if msgtype.endswith("JointState"):
                    assert list(other.name) == list(msg.name)
                    assert list(other.position) == list(msg.position)
                elif msgtype.endswith("PoseStamped"):
                    assert other.pose.position.x == msg.pose.position.x
                    assert other.header.stamp.nanosec == msg.header.stamp.nanosec
                elif msgtype.endswith("DiagnosticArray"):
                    assert [kv.value for kv in other.status[-1].values] == \
                           [kv.value for kv in msg.status[-1].values]
            if not step.ok:
                assert [t for t, _, _ in data] == ["status"]


def test_publish_context_shares_one_encoding_per_step():
    model, steps = _steps("double_wishbone.yaml")
    ctx = rm.PublishContext()
    layout = rm.layout_of_model(model)
    a = ctx.serialized_for(steps[0], n_steps=3, **layout)
    assert ctx.serialized_for(steps[0], n_steps=3, **layout) is a  # every sink: the same bytes
    msgs = ctx.messages_for(steps[0], n_steps=3, **layout)
    for (topic, msg), (_, _, raw) in zip(msgs, a):
        assert deserialize_message(raw, type(msg)) == deserialize_message(serialize_message(msg), type(msg))


@pytest.mark.parametrize("n", [cdr.COMPILED_MIN_KEY_VALUES, 141])
def test_compiled_key_values_are_the_python_bytes(n, monkeypatch):
    """A long KeyValue run (the CSV row's) encoded by the compiled cdr_kernel gives the bytes of
    the Python encoder: values of every length modulo 4, empty ones, keys of any length; a
    value that is not ASCII goes the Python way (its UTF-8 length is not its length)."""
    from virtual_kc.sinks import cdr_kernel

    if not cdr_kernel.AVAILABLE:
        pytest.skip("numba is not installed")
    values = [(f"k{'x' * (i % 7)}{i}", "" if i % 5 == 0 else "9" * (i % 11)) for i in range(n)]
    status = ((1, 2), [(0, "virtual_kc/row", "label", "virtual_kc", values)])
    compiled = cdr.encode_part("status", status)
    assert cdr._KEY_BLOCKS  # the compiled path ran
    monkeypatch.setattr(cdr, "COMPILED_MIN_KEY_VALUES", 10 ** 9)
    python = cdr.encode_part("status", status)
    assert compiled == python
    msg = deserialize_message(compiled, rm._msg().DiagnosticArray)
    assert [(kv.key, kv.value) for kv in msg.status[0].values] == values
    values[3] = ("degrees", "12 \u00b0")  # not ASCII
    status = ((1, 2), [(0, "virtual_kc/row", "label", "virtual_kc", values)])
    monkeypatch.undo()  # the compiled path is tried, and declines
    msg = deserialize_message(cdr.encode_part("status", status), rm._msg().DiagnosticArray)
    assert [(kv.key, kv.value) for kv in msg.status[0].values] == values


def _joint_state(frame_id, names, position, velocity=(), effort=(), sec=1_700_000_000, nanosec=123):
    from sensor_msgs.msg import JointState

    m = JointState()
    m.header.frame_id = frame_id
    m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
    m.name, m.position, m.velocity, m.effort = list(names), list(position), list(velocity), list(effort)
    return m


def _rclpy_fields(data):
    from sensor_msgs.msg import JointState

    m = deserialize_message(data, JointState)
    return m.header.stamp.sec, m.header.stamp.nanosec, list(m.name), list(m.position)


@pytest.mark.parametrize("frame_id", ["", "a", "abc", "base_link", "ü"])
def test_decode_joint_state_reads_what_rclpy_reads(frame_id):
    """The live rig's command reader: the values rclpy gives, for every padding after the
    frame_id and the names, empty and full sequences; every prefix of a message it reads only
    where rclpy reads the same values (else None: rclpy takes it then)."""
    cases = [([], [], [], []), (["input/Fy_N"], [3000.5], [], []),
             (["input/Fz_N", "input/Fy_N", "input/rack_m"], [4709.0, -1e-300, 0.005], [], []),
             (["a", "bb", "ccc"], [], [1.0, 2.0], [3.0]), (["é"], [1.0, 2.0, 3.0], [], [7.0])]
    for names, pos, vel, eff in cases:
        data = serialize_message(_joint_state(frame_id, names, pos, vel, eff, sec=7, nanosec=999_999_999))
        assert cdr.decode_joint_state(data) == _rclpy_fields(data) == (7, 999_999_999, names, pos)
        for k in range(len(data)):
            got = cdr.decode_joint_state(data[:k])
            if got is not None:
                assert got == _rclpy_fields(data[:k]), k


def test_decode_joint_state_leaves_other_streams_to_rclpy():
    data = bytearray(serialize_message(_joint_state("f", ["input/Fy_N"], [1.0])))
    assert cdr.decode_joint_state(bytes(data))[2:] == (["input/Fy_N"], [1.0])
    big = bytearray(data)
    big[1] = 0  # big-endian encapsulation
    assert cdr.decode_joint_state(bytes(big)) is None
    i = data.find(b"input/Fy_N")
    nul = bytearray(data)
    nul[i + 3] = 0  # a NUL inside the name
    assert cdr.decode_joint_state(bytes(nul)) is None
    bad_utf8 = bytearray(data)
    bad_utf8[i] = 0xFF
    assert cdr.decode_joint_state(bytes(bad_utf8)) is None
    unterminated = bytearray(data)
    unterminated[i + len("input/Fy_N")] = ord("x")  # the NUL replaced
    assert cdr.decode_joint_state(bytes(unterminated)) is None
    assert cdr.decode_joint_state(b"") is None and cdr.decode_joint_state(b"\x00\x01\x00\x00") is None
