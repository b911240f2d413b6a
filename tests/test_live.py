"""The live rig's library part (virtual_kc.kc.live), in-process, no nodes.

Command names are the rig's input names on ``wheel/channels``; a command is converted once (m ->
mm, then the sequences' N*m -> N*mm) and solved warm-started; the answer is the equilibrium of
the command's loads whatever came before; bad commands are refused without changing the state;
a command that cannot be solved is reported and the next one starts from the last good state.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.kc import live
from virtual_kc.kc.live import CommandError, LiveSolver, command_names
from virtual_kc import PointLoad
from virtual_kc.sinks import ros_messages as rm

FZ = 4709.0
WHEEL = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg")


@pytest.fixture(scope="module")
def model():
    return load_model("double_wishbone.yaml")


def _channels_close(a, b, tol):
    for k in WHEEL:
        assert abs(a.channels[k] - b.channels[k]) <= tol, (k, a.channels[k], b.channels[k])


def test_command_names_are_the_input_names_on_wheel_channels(model):
    s = LiveSolver(model)
    step = s.step(["input/Fz_N"], [FZ])
    msgs = dict(rm.step_messages(step, stamp=1, **rm.layout_of_model(model)))
    published = [n for n in msgs["wheel/channels"].name if n.startswith("input/")]
    assert published == list(s.names) == list(live.command_names(model))
    assert {"input/Fy_N", "input/Mz_Nm", "input/rack_m", "input/preload_factor"} <= set(s.names)
    assert "input/wheel_travel_m" not in s.names  # only with the wheel pad
    assert "input/wheel_travel_m" in LiveSolver(model, wheel_pad=True).names
    # a model without a rack takes no rack travel
    rear = load_model("multilink_5link.yaml")
    assert "input/rack_m" not in LiveSolver(rear).names


def test_name_parsing_leaves_room_for_a_wheel_prefix():
    assert live.split_command_name("input/Fy_N") == (None, "Fy_N")
    assert live.split_command_name("Fy_N") == (None, "Fy_N")
    assert live.split_command_name("input/front_left.Fy_N") == ("front_left", "Fy_N")
    assert live.command_name("rack_mm") == "input/rack_m"
    assert live.command_name("Fy_N", wheel="front_left") == "input/front_left.Fy_N"


def test_answer_is_the_equilibrium_of_the_command_in_config_units(model):
    """input/rack_m in m and input/Mz_Nm in N*m give the solve of rack_mm and N*mm loads."""
    s = LiveSolver(model)
    step = s.step(["input/Fz_N", "input/Fy_N", "input/Mz_Nm", "input/rack_m"], [FZ, -2500.0, 80.0, 0.004])
    assert step.converged and step.ok
    assert step.inputs["rack_mm"] == pytest.approx(4.0, abs=1e-12)
    assert step.inputs["Mz_Nm"] == 80.0 and step.inputs["Fx_N"] == 0.0 and step.inputs["preload_factor"] == 1.0
    direct = solve(model, LoadCase.at_wheel(model, force_N=(0, -2500.0, FZ), moment_Nmm=(0, 0, 80e3),
                                            rack_mm=4.0))
    assert direct.converged
    _channels_close(step, direct, 1e-6)
    # global equilibrium: what goes into the chassis balances the applied load
    assert step.equilibrium_error <= 1e-6
    # and a wheel-centre force is applied at the wheel centre
    wc = LiveSolver(model).step(["input/Fz_N", "input/Fx_wc_N"], [FZ, 1000.0])
    d_wc = solve(model, LoadCase(loads=(PointLoad(model.wheel.carrier, model.wheel.contact_patch, (0, 0, FZ)),
                                        PointLoad(model.wheel.carrier, model.wheel.centre, (1000.0, 0, 0)))))
    _channels_close(wc, d_wc, 1e-6)


def test_answer_does_not_depend_on_the_commands_before(model):
    a = LiveSolver(model)
    for fy in (-4000.0, 3000.0, 500.0):
        a.step(["input/Fz_N", "input/Fy_N"], [FZ, fy])
    after_history = a.step(["input/Fz_N", "input/Fy_N"], [FZ, 1234.0])
    fresh = LiveSolver(model).step(["input/Fz_N", "input/Fy_N"], [FZ, 1234.0])
    assert after_history.index == 3 and fresh.index == 0
    _channels_close(after_history, fresh, 1e-6)  # the solver tolerance, not the path
    assert after_history.iterations <= fresh.iterations  # the warm start helps


def test_small_commands_are_linear(model):
    s = LiveSolver(model)
    base = s.step(["input/Fz_N"], [FZ])
    plus = s.step(["input/Fz_N", "input/Fy_N"], [FZ, 20.0])
    minus = s.step(["input/Fz_N", "input/Fy_N"], [FZ, -20.0])
    for k in WHEEL:
        up, down = plus.channels[k] - base.channels[k], base.channels[k] - minus.channels[k]
        assert abs(up - down) <= 0.02 * max(abs(up), 1e-6) + 1e-7, (k, up, down)
    assert plus.channels["dY_mm"] > base.channels["dY_mm"]  # pushed left, moves left


@pytest.mark.parametrize("names,values,words", [
    (["input/Fy"], [1.0], ["unknown input 'input/Fy'", "did you mean 'input/Fy_N'"]),
    (["input/Fy_N"], [math.nan], ["'input/Fy_N'", "finite"]),
    (["input/Fy_N"], [math.inf], ["'input/Fy_N'", "finite"]),
    (["input/Fy_N"], [2e6], ["'input/Fy_N'", "beyond the limit", "1e+06 N"]),
    (["input/Mz_Nm"], [2e5], ["'input/Mz_Nm'", "beyond the limit"]),
    (["input/rack_m"], [0.6], ["'input/rack_m'", "0.5 m"]),
    (["input/preload_factor"], [-0.5], ["preload_factor", "between 0 and 10"]),
    (["input/wheel_travel_m"], [0.01], ["wheel pad"]),
    (["input/front_left.Fy_N"], [1.0], ["wheel prefix 'front_left'"]),
    (["input/Fy_N", "Fy_N"], [1.0, 2.0], ["given twice"]),
    (["input/Fy_N", "input/Fz_N"], [1.0], ["2 names but 1 positions"]),
])
def test_bad_commands_are_refused_in_one_line_and_change_nothing(model, names, values, words):
    s = LiveSolver(model)
    s.step(["input/Fz_N"], [FZ])
    last, index = s.last, s.index
    with pytest.raises(CommandError) as e:
        s.step(names, values)
    text = str(e.value)
    assert "\n" not in text and text.startswith("command: ")
    for w in words:
        assert w in text, text
    assert s.last is last and s.index == index


def test_rack_travel_on_a_model_without_rack_is_refused():
    s = LiveSolver(load_model("multilink_5link.yaml"))
    with pytest.raises(CommandError, match="without a rack"):
        s.step(["input/rack_m"], [0.001])


def test_unsolvable_command_is_reported_and_the_next_starts_from_the_last_good_state(model):
    s = LiveSolver(model)
    good = s.step(["input/Fz_N", "input/Fy_N"], [FZ, 1000.0])
    bad = s.step(["input/Fz_N", "input/Fy_N"], [FZ, -100e3])  # the overload sequence's load
    assert not bad.converged and not bad.ok and bad.message
    assert s.last is not None and s.last.load.loads[0].force_N[1] == 1000.0  # kept
    msgs = rm.step_messages(bad, stamp=5, **rm.layout_of_model(model))
    assert [t for t, _ in msgs] == ["status"]  # never NaN on a topic: the status only
    assert msgs[0][1].status[0].level == b"\x02"
    after = s.step(["input/Fz_N", "input/Fy_N"], [FZ, 1500.0])
    assert after.converged and after.index == 2
    _channels_close(after, LiveSolver(model).step(["input/Fz_N", "input/Fy_N"], [FZ, 1500.0]), 1e-6)
    assert good.ok


def test_wheel_pad_holds_the_contact_patch_at_the_commanded_travel(model):
    s = LiveSolver(model, wheel_pad=True)
    step = s.step(["input/wheel_travel_m"], [0.02])
    assert step.converged and step.inputs["wheel_travel_mm"] == pytest.approx(20.0, abs=1e-12)
    w = model.wheel
    cp = step.hardpoints_mm[f"{w.carrier}/{w.contact_patch}"]
    assert cp[2] - model.hardpoints[w.contact_patch][2] == pytest.approx(20.0, abs=0.05)
    assert step.channels["pad_force_N"] > 0  # the pad pushes the wheel up into bump


def test_live_sequence_describes_the_session(model):
    seq = live.live_sequence(model, wheel_pad=True)
    assert seq.inputs == live.live_inputs(model, wheel_pad=True)
    assert seq.displacement_control and seq.base_value("preload_factor") == 1.0
    assert set(seq.load_points) == {"contact_patch", "centre"}


def test_solve_commands_gives_the_live_answers(model):
    cmds = [(["input/Fz_N", "input/Fy_N"], [FZ, fy]) for fy in np.linspace(-3000, 3000, 5)]
    out = list(live.solve_commands(model, cmds))
    s = LiveSolver(model)
    for rec, (n, v) in zip(out, cmds):
        ref = s.step(n, v)
        assert rec.channels == ref.channels  # the same chain: the same numbers, exactly


def test_deferred_compliance_gives_the_same_record(model):
    a, b = LiveSolver(model), LiveSolver(model)
    cmd = (["input/Fz_N", "input/Fy_N"], [FZ, -1500.0])
    whole = a.step(*cmd)
    early = b.solve(b.parse(*cmd), defer_compliance=True)
    assert early.compliance_6x6 is None and early.channels == whole.channels
    done = b.with_compliance(early)
    assert np.array_equal(done.compliance_6x6, whole.compliance_6x6)
    # the compliance is the wheel centre's: dY per Fy positive (pushed left, moves left)
    assert done.compliance_6x6[1, 1] > 0
    with pytest.raises(ValueError):
        b.with_compliance(early)  # once


def test_an_axle_takes_per_wheel_commands():
    """On an axle a command names a wheel (input/front_left.Fy_N) or none (every wheel); the answer
    equals a direct solve of the same per-wheel loads; an unknown wheel is refused in one line."""
    from virtual_kc.solver.loads import wheel_load
    m = load_model("double_wishbone_axle.yaml")
    names = command_names(m)
    assert "input/front_left.Fy_N" in names and "input/Fy_N" in names and "input/front_left.rack_m" not in names
    live = LiveSolver(m, compliance=False)
    rec = live.step(["input/Fz_N", "input/front_left.Fy_N", "input/front_right.Fy_N", "input/Fy_N"],
                    [4709.0, 2500.0, -3500.0, 500.0])
    assert rec.converged
    ref = solve(m, LoadCase(loads=(wheel_load(m.wheels[0], (0.0, 3000.0, 4709.0)),
                                   wheel_load(m.wheels[1], (0.0, -3000.0, 4709.0)))))
    for k in ("front_left.dTrack_mm", "front_right.dToe_deg", "front_bar.twist_deg"):
        assert rec.channels[k] == pytest.approx(ref.channels[k], abs=1e-9)
    with pytest.raises(CommandError, match="wheel prefix 'rear_left'"):
        live.parse(["input/rear_left.Fy_N"], [1.0])


@pytest.mark.parametrize("model_file", ["double_wishbone.yaml", "double_wishbone_axle.yaml"])
def test_poses_published_on_equilibrium_are_the_bytes_of_the_whole_answer(model_file):
    """The live rig publishes the wheel poses from ``on_equilibrium``, before the record exists:
    called once per converged, equilibrium-checked command with that command's index, and
    ``pose_parts`` of its result give the very CDR bytes the whole step's messages carry (the
    recording and the live topics agree). A command that does not converge calls nothing."""
    m = load_model(model_file)
    s = LiveSolver(m, compliance=False)
    ctx = rm.PublishContext(clock=rm.CommandClock())
    layout = rm.layout_of_model(m)
    calls = []
    for k, fy in enumerate((1500.0, -2500.0)):
        ctx.clock.set(s.index, 1_000_000_000 + 7 * k)
        rec = s.solve(s.parse(["input/Fz_N", "input/Fy_N"], [FZ, fy]),
                      on_equilibrium=lambda i, res: calls.append((i, ctx.serialized_poses(
                          i, res.wheel_centre_mm, res.wheel_rotation, res.wheel_states, **layout))))
        assert rec.ok and len(calls) == k + 1 and calls[-1][0] == rec.index == k
        whole = {t: cdr for t, _, cdr in ctx.serialized_for(rec, n_steps=0, **layout)}
        poses = calls[-1][1]
        expected = [f"{w.name}/wheel/pose" for w in m.wheels] if m.is_axle else ["wheel/pose"]
        assert [t for t, _, _ in poses] == expected
        for t, msgtype, cdr in poses:
            assert msgtype == "geometry_msgs/msg/PoseStamped" and cdr == whole[t], t
    bad = s.solve(s.parse(["input/Fz_N", "input/Fy_N"], [FZ, -100e3]),
                  on_equilibrium=lambda i, res: calls.append(i))
    assert not bad.converged and len(calls) == 2


class _Publisher:
    def __init__(self, log, name):
        self.log, self.topic_name = log, f"/virtual_kc/{name}"

    def publish(self, data):
        self.log.append((self.topic_name, data))

    def get_subscription_count(self):
        return 0


class _Node:
    """What RosPublisherSink uses of an rclpy node, recording every publish in order."""

    def __init__(self):
        self.log = []

    def get_namespace(self):
        return "/virtual_kc"

    def create_publisher(self, msgtype, name, qos):
        return _Publisher(self.log, name)

    def destroy_publisher(self, pub):
        pass


def test_the_sink_publishes_each_topic_of_an_answer_once_the_poses_first(model):
    """The live rig's order on the wire: the poses (publish_early, from the checked equilibrium),
    then the channels (write_first), then the rest (write); nothing twice. publish_early takes
    only the early topics."""
    pytest.importorskip("rclpy")
    from virtual_kc.sinks.ros_sink import RosPublisherSink

    node = _Node()
    ctx = rm.PublishContext(clock=rm.CommandClock())
    layout = rm.layout_of_model(model)
    sink = RosPublisherSink(node, model=model, n_steps=0, context=ctx, first=("wheel/pose", "wheel/channels"),
                            qos=rm.live_qos())
    sink.open()
    s = LiveSolver(model, compliance=False)
    for k in range(2):
        del node.log[:]
        ctx.clock.set(s.index, 2_000_000_000 + k)
        rec = s.solve(s.parse(["input/Fz_N", "input/Fy_N"], [FZ, 800.0 * (k + 1)]),
                      on_equilibrium=lambda i, res: sink.publish_early(i, ctx.serialized_poses(
                          i, res.wheel_centre_mm, res.wheel_rotation, res.wheel_states, **layout)))
        sink.write_first(rec)
        sink.write(rec)
        topics = [t for t, _ in node.log]
        assert topics[:2] == ["/virtual_kc/wheel/pose", "/virtual_kc/wheel/channels"], topics[:3]
        assert len(topics) == len(set(topics)) and "/virtual_kc/status" in topics[2:], topics
        whole = {f"/virtual_kc/{t}": cdr for t, _, cdr in ctx.serialized_for(rec, n_steps=0, **layout)}
        assert all(whole[t] == cdr for t, cdr in node.log)  # the bytes of the whole answer
    with pytest.raises(ValueError, match="only the first topics"):
        sink.publish_early(s.index, [("status", "diagnostic_msgs/msg/DiagnosticArray", b"")])
    sink.close()
