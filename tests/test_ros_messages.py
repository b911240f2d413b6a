"""Tests of virtual_kc.sinks.ros_messages: the one StepRecord -> ROS 2 messages mapping.

In-process (no nodes): units (SI, REP-103), frames, shared stamps, topic set and QoS, the
status/row contents, failed and non-finite steps, and that an independent CDR implementation
(rosbags) reads every message.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import yaml
from rclpy.serialization import serialize_message
from rosbags.typesys import Stores, get_typestore

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.kc.stream import step_record
from virtual_kc.sinks import ros_messages as rm
from virtual_kc.sinks.msgdefs import msgtype_name

STAMP_NS = 1_700_000_000_123_456_789


@pytest.fixture(scope="module")
def model():
    return load_model("double_wishbone.yaml")


@pytest.fixture(scope="module")
def step(model):
    r = solve(model, LoadCase.at_wheel(model, force_N=(0, -3000, 4709)))
    return step_record(3, "lateral/003", "lateral", {"Fy_N": -3000.0, "rack_mm": 2.5,
                                                     "Mz_Nm": 12.0}, r)


@pytest.fixture(scope="module")
def msgs(model, step):
    return dict(rm.step_messages(step, stamp=STAMP_NS, n_steps=7, row={"step": "3", "a": "x"},
                                 **rm.layout_of_model(model)))


def _floats(obj, path=""):
    """Every float in a message, recursively, with its field path."""
    if hasattr(obj, "get_fields_and_field_types"):
        for f in obj.get_fields_and_field_types():
            yield from _floats(getattr(obj, f), f"{path}.{f}")
    elif isinstance(obj, float):
        yield path, obj
    elif isinstance(obj, (list, tuple)) or type(obj).__name__ in ("array", "ndarray"):
        for i, v in enumerate(obj):
            yield from _floats(v, f"{path}[{i}]")


def test_topic_set_matches_specs(model, msgs):
    specs = rm.topic_specs(**{k: v for k, v in rm.layout_of_model(model).items()
                              if k in ("bushing_names", "rod_names")}, n_steps=7)
    assert [s.name for s in specs if s.name != rm.SETUP_TOPIC] == list(msgs)
    for s in specs:
        if s.name in msgs:
            assert msgtype_name(msgs[s.name]) == s.msgtype
    assert {f"bushings/{b.name}" for b in model.bushings} <= set(msgs)
    assert {f"spring_rods/{r.name}" for r in model.spring_rods} <= set(msgs)


def test_qos():
    specs = {s.name: s.qos for s in rm.topic_specs(["B"], ["R"], n_steps=42)}
    assert specs["setup"] == rm.SETUP_QOS
    assert (specs["setup"].durability, specs["setup"].depth) == ("transient_local", 1)
    for name, q in specs.items():
        assert q.reliability == "reliable"
        if name != "setup":
            assert (q.history, q.depth, q.durability) == ("keep_last", 42, "transient_local")
    # memory stays flat: a long run keeps its last STEP_HISTORY_MAX steps for late joiners, not all
    assert (rm.step_qos(None).history, rm.step_qos(None).depth) == ("keep_last", rm.STEP_HISTORY_MAX)
    assert rm.step_qos(10_000).depth == rm.STEP_HISTORY_MAX == 1000 and rm.step_qos(999).depth == 999


def test_one_stamp_for_every_header(msgs):
    for topic, m in msgs.items():
        headers = [m.header] if hasattr(m, "header") else []
        if topic == "geometry":
            headers = [mk.header for mk in m.markers]
        assert headers, topic
        for h in headers:
            assert h.stamp.sec * 10**9 + h.stamp.nanosec == STAMP_NS, topic


def test_wheel_pose_si_and_quaternion(step, msgs):
    from scipy.spatial.transform import Rotation

    m = msgs["wheel/pose"]
    assert m.header.frame_id == "vehicle"
    p = m.pose.position
    np.testing.assert_allclose([p.x, p.y, p.z], step.wheel_centre_mm * 1e-3, rtol=0, atol=1e-15)
    q = m.pose.orientation
    R = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    np.testing.assert_allclose(R, step.wheel_rotation, atol=1e-12)
    assert math.isclose(q.x**2 + q.y**2 + q.z**2 + q.w**2, 1.0, rel_tol=1e-12)


def test_channels_in_si_with_names(step, msgs):
    js = msgs["wheel/channels"]
    values = dict(zip(js.name, js.position))
    assert len(js.velocity) == len(js.effort) == len(js.name)
    assert values["dX_m"] == step.channels["dX_mm"] * 1e-3
    assert values["dZ_m"] == step.channels["dZ_mm"] * 1e-3
    assert values["dCamber_rad"] == math.radians(step.channels["dCamber_deg"])
    assert values["dToe_rad"] == math.radians(step.channels["dToe_deg"])
    assert values["dSWA_rad"] == math.radians(step.channels["dSWA_deg"])
    assert values["spring.force_N"] == step.channels["spring.force_N"]
    assert values["input/Fy_N"] == -3000.0
    assert values["input/rack_m"] == 2.5e-3
    assert values["input/Mz_Nm"] == 12.0  # already SI


def test_geometry_metrics_in_si(step, msgs):
    """The geometry channels (virtual_kc.analysis.metrics) convert like the others: mm -> m, deg -> rad,
    percent and motion ratios (no unit in the name) unchanged."""
    values = dict(zip(msgs["wheel/channels"].name, msgs["wheel/channels"].position))
    ch = step.channels
    assert values["caster_rad"] == math.radians(ch["caster_deg"])
    assert values["kingpin_inclination_rad"] == math.radians(ch["kingpin_inclination_deg"])
    assert values["scrub_radius_m"] == ch["scrub_radius_mm"] * 1e-3
    assert values["roll_centre_height_m"] == ch["roll_centre_height_mm"] * 1e-3
    assert values["dTrack_cp_m"] == ch["dTrack_cp_mm"] * 1e-3
    assert values["anti_dive_pct"] == ch["anti_dive_pct"]
    assert values["spring.motion_ratio"] == ch["spring.motion_ratio"]
    assert 5.0 < math.degrees(values["caster_rad"]) < 20.0  # the paper's DW: about 13.5 deg at design


def test_load_bushings_rods(step, msgs):
    load = msgs["load"]
    assert load.header.frame_id == rm.LOAD_FRAME
    f = load.wrench.force
    np.testing.assert_array_equal([f.x, f.y, f.z], step.load_force_N)
    t = load.wrench.torque
    np.testing.assert_allclose([t.x, t.y, t.z], step.load_moment_Nmm * 1e-3, atol=1e-12)
    for name, b in step.bushings.items():
        w = msgs[f"bushings/{name}"]
        assert w.header.frame_id == f"bushing/{name}"
        assert [w.wrench.force.x, w.wrench.force.y, w.wrench.force.z] == list(b.force_local_N)
        np.testing.assert_allclose([w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z],
                                   b.moment_local_Nmm * 1e-3)
    for name, r in step.spring_rods.items():
        js = msgs[f"spring_rods/{name}"]
        assert list(js.name) == [name]
        assert js.effort[0] == r.axial_force_N
        assert js.position[0] == r.axial_deformation_mm * 1e-3


def test_geometry_markers(step, model, msgs):
    from visualization_msgs.msg import Marker

    markers = {m.ns: m for m in msgs["geometry"].markers}
    assert markers["links"].type == Marker.LINE_LIST and len(markers["links"].points) % 2 == 0
    assert markers["spring_rods"].type == Marker.LINE_LIST
    assert len(markers["spring_rods"].points) == 2 * len(model.spring_rods)
    hp = markers["hardpoints"]
    assert hp.type == Marker.SPHERE_LIST
    np.testing.assert_allclose([[p.x, p.y, p.z] for p in hp.points],
                               np.array(list(step.hardpoints_mm.values())) * 1e-3)
    wheel = markers["wheel"]
    assert wheel.type == Marker.CYLINDER
    assert wheel.scale.x == pytest.approx(2 * model.wheel.radius_mm * 1e-3)
    assert wheel.scale.z == pytest.approx(model.wheel.width_mm * 1e-3)
    load = markers["load"]
    np.testing.assert_allclose([load.points[0].x, load.points[0].y, load.points[0].z],
                               step.load_point_mm * 1e-3)
    for m in markers.values():
        assert m.header.frame_id == "vehicle" and m.action == Marker.ADD and m.color.a > 0


def test_status_and_row(step, msgs):
    from diagnostic_msgs.msg import DiagnosticStatus

    st = {s.name: s for s in msgs["status"].status}
    s = st[rm.STEP_STATUS]
    assert s.level == DiagnosticStatus.OK
    kv = {v.key: v.value for v in s.values}
    assert kv["index"] == "3" and kv["label"] == "lateral/003" and kv["phase"] == "lateral"
    assert kv["converged"] == "true" and kv["progress"] == "4/7"
    assert float(kv["residual_N"]) == step.residual_N
    assert float(kv["residual_Nmm"]) == step.residual_Nmm
    assert int(kv["iterations"]) == step.iterations and int(kv["substeps"]) == step.substeps
    row = st[rm.ROW_STATUS]
    assert [(v.key, v.value) for v in row.values] == [("step", "3"), ("a", "x")]


def test_nothing_non_finite_is_published(msgs):
    for topic, m in msgs.items():
        for path, v in _floats(m):
            assert math.isfinite(v), f"{topic}{path} = {v}"


@pytest.mark.parametrize("how", ["not_converged", "nan_channel", "inf_bushing"])
def test_failed_step_publishes_status_only(step, model, how):
    from diagnostic_msgs.msg import DiagnosticStatus

    if how == "not_converged":
        bad = dataclasses.replace(step, converged=False, message="diverged")
    elif how == "nan_channel":
        bad = dataclasses.replace(step, channels={**step.channels, "dToe_deg": float("nan")})
    else:
        name = next(iter(step.bushings))
        b = dataclasses.replace(step.bushings[name], force_local_N=np.array([np.inf, 0, 0]))
        bad = dataclasses.replace(step, bushings={**step.bushings, name: b})
    out = rm.step_messages(bad, stamp=STAMP_NS, row={"dToe_deg": "nan"},
                           **rm.layout_of_model(model))
    assert [t for t, _ in out] == ["status"]
    st = {s.name: s for s in out[0][1].status}
    assert st[rm.STEP_STATUS].level == DiagnosticStatus.ERROR
    assert {v.key: v.value for v in st[rm.STEP_STATUS].values}["published"] == "false"
    assert st[rm.ROW_STATUS].values[0].value == "nan"  # the CSV string, not a float NaN
    for path, v in _floats(out[0][1]):
        assert math.isfinite(v), path


def test_every_message_reads_in_rosbags(msgs):
    """An independent CDR implementation reads every message (and the setup string)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    for topic, m in msgs.items():
        decoded = ts.deserialize_cdr(serialize_message(m), msgtype_name(m))
        if hasattr(m, "header"):
            assert decoded.header.stamp.nanosec == m.header.stamp.nanosec, topic
    ts.deserialize_cdr(serialize_message(rm.setup_message("a: 1\n")), "std_msgs/msg/String")


def test_clock_and_context(model, step):
    c = rm.StepClock(period_ns=5_000_000, t0_ns=10**18)
    assert c.stamp_ns(0) == 10**18 and c.stamp_ns(4) == 10**18 + 20_000_000
    assert rm.StepClock.for_rate(50).period_ns == 20_000_000
    assert rm.StepClock.for_rate(None).period_ns == rm.DEFAULT_PERIOD_NS == 1_000_000
    lazy = rm.StepClock()
    assert not lazy.started
    a = lazy.stamp_ns(2)
    assert lazy.started and lazy.stamp_ns(2) == a and lazy.t0_ns == a - 2_000_000

    ctx = rm.PublishContext(namespace="/front_left", clock=c)
    assert ctx.topic("wheel/pose") == "/front_left/wheel/pose"
    ctx.topic_names["load"] = "/remapped"
    assert ctx.topic("load") == "/remapped"
    layout = rm.layout_of_model(model)
    first = ctx.serialized_for(step, **layout)
    assert ctx.serialized_for(step, **layout) is first  # one serialization per step
    assert ctx.messages_for(step, **layout) is ctx.messages_for(step, **layout)
    assert rm.current_context() is None
    with rm.use_context(ctx):
        assert rm.current_context() is ctx
    assert rm.current_context() is None


def test_si_and_names():
    assert rm.si("rack_mm", 2.0) == ("rack_m", 0.002)
    assert rm.si("x_Nmm", 1500.0) == ("x_Nm", 1.5)
    assert rm.si("a_deg", 180.0) == ("a_rad", math.pi)
    assert rm.si("Fy_N", -3.0) == ("Fy_N", -3.0)
    assert rm.si("K", 2.0) == ("K", 2.0)
    assert rm.safe_name("front-left 1") == "front_left_1"
    assert rm.safe_name("1abc") == "_1abc"


def test_setup_text_round_trips(model):
    class Seq:
        text = "name: lateral\nphases: []\n"
        file = "/x/lateral.yaml"

    data = yaml.safe_load(rm.setup_text(model, Seq()))
    assert data["model_yaml"] == model.source_text
    assert data["sequence_yaml"] == Seq.text
    assert data["sequence_file"] == "/x/lateral.yaml" and data["frame_id"] == "vehicle"


def test_quaternions_match_scipy(step, msgs):
    """The mapping's own quaternion arithmetic (no scipy.spatial) agrees with scipy's."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(11)
    mats = [np.eye(3), Rotation.from_rotvec([np.pi, 0, 0]).as_matrix(),
            Rotation.from_rotvec([0, 0, np.pi]).as_matrix()]
    mats += list(Rotation.random(30, random_state=5).as_matrix())
    mats.append(mats[-1] + 1e-7 * rng.standard_normal((3, 3)))  # not orthonormal: SVD path
    for m in mats:
        q = rm.quat_from_matrix(m)
        np.testing.assert_allclose(Rotation.from_quat(q).as_matrix(),
                                   Rotation.from_matrix(m).as_matrix(), atol=1e-12)
    wheel = {mk.ns: mk for mk in msgs["geometry"].markers}["wheel"].pose.orientation
    expected = (Rotation.from_matrix(step.wheel_rotation)
                * Rotation.from_rotvec([-math.pi / 2.0, 0.0, 0.0])).as_quat()
    np.testing.assert_allclose([wheel.x, wheel.y, wheel.z, wheel.w], expected, atol=1e-15)


def test_messages_cached_per_step_for_every_sink(model, step):
    """Two sinks with equal (not identical) layouts share one set of messages per step."""
    ctx = rm.PublishContext(clock=rm.StepClock(t0_ns=10**18))
    a, b = rm.layout_of_model(model), rm.layout_of_model(model)
    assert a is not b and a["bushing_names"] is not b["bushing_names"]
    assert ctx.serialized_for(step, n_steps=3, **a) is ctx.serialized_for(step, n_steps=3, **b)
    assert ctx.messages_for(step, n_steps=4, **a) is not ctx.messages_for(step, n_steps=3, **a)


def test_setup_text_is_dumped_once_per_content(model):
    class Seq:
        text = "name: s\nphases: []\n"
        file = "/x/s.yaml"

    first = rm.setup_text(model, Seq())
    assert rm.setup_text(model, Seq()) is first
    assert rm.setup_text(model, Seq(), extra={"k": "v"}) != first
