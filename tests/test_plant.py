"""The plant profile's library part (virtual_kc.kc.plant, virtual_kc.sinks.plant), in-process.

Checked on a corner written here (``my_plant_corner.yaml``: its own name and hardpoints, and a
declared spin axis with static camber and toe) and on an axle (every wheel's pose):

- the plant vector is the full answer's ``wheel/pose`` and ``wheel/channels`` values, bit for bit;
- the warm-started chain (chord steps with the previous factorisation) gives the exact cold solve
  of each command to the solver's tolerance, and does reuse the factorisation;
- the plant message's bytes decode with rclpy to the names and values, and with decode_plant;
- a command without equilibrium or a refused one gets its status and the last solved values
  (never NaN), and the next command starts from the last solved state;
- the rebuild replays a session to the same plant vectors and full answers as the live chain.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from virtual_kc import load_model
from virtual_kc.kc.live import LiveSolver
from virtual_kc.kc.plant import (NOT_CONVERGED, REJECTED, SOLVED, WHEEL_FIELDS, PlantSolver, plant_names,
                                 rebuild)
from virtual_kc.resources import resolve_resource
from virtual_kc.sinks import ros_messages as rm
from virtual_kc.sinks.plant import PlantPacker, decode_plant
from virtual_kc.analysis.result import solve
from virtual_kc.solver import SolverOptions

FZ = 4709.0


def _my_corner_text() -> str:
    """The paper's corner with hardpoints of its own (a wider track, a lower upper-arm ball joint)
    and a declared spin axis (static camber -1.2 deg, toe 0.15 deg)."""
    text = resolve_resource("double_wishbone.yaml", "config").read_text(encoding="utf-8")
    subs = {"UAW:  [-30, 660, 450]": "UAW:  [-30, 680, 441]", "LAW:  [30, 700, 200]": "LAW:  [30, 720, 200]",
            "TRw:  [100, 660, 450]": "TRw:  [100, 680, 446]", "WC:   [0, 750, 320]": "WC:   [0, 770, 320]",
            "CP:   [0, 750, 0]": "CP:   [0, 770, 0]"}
    for a, b in subs.items():
        assert a in text, a
        text = text.replace(a, b)
    text = text.replace("name: paper_double_wishbone_linear", "name: my_plant_corner", 1)
    old = "steering_axis: [UAW, LAW]}"
    assert old in text
    return text.replace(old, "steering_axis: [UAW, LAW], static_camber_deg: -1.2, static_toe_deg: 0.15}", 1)


@pytest.fixture(scope="module")
def my_corner(tmp_path_factory):
    path = tmp_path_factory.mktemp("plant") / "my_plant_corner.yaml"
    path.write_text(_my_corner_text(), encoding="utf-8")
    m = load_model(path)
    assert m.name == "my_plant_corner" and m.wheel.spin_axis is not None
    return m


@pytest.fixture(scope="module")
def axle():
    return load_model("double_wishbone_axle.yaml")


def _commands(n, axle=False):
    out = []
    for k in range(n):
        fy = 4000.0 * math.sin(2 * math.pi * k / 25.0)
        names = ["input/Fz_N", "input/Fy_N", "input/rack_m"]
        values = [FZ, fy, 0.004 * math.sin(math.pi * k / 25.0)]
        if axle:
            names, values = names[:2] + ["input/front_left.Fx_N"], values[:2] + [300.0 * math.cos(k / 3.0)]
        out.append((names, values))
    return out


def test_names_are_status_then_each_wheel_pose_and_six_channels(my_corner, axle):
    assert plant_names(my_corner) == ("status", "x_m", "y_m", "z_m", "qx", "qy", "qz", "qw",
                                      "dX_m", "dY_m", "dZ_m", "dCamber_rad", "dSWA_rad", "dToe_rad")
    names = plant_names(axle)
    assert len(names) == 1 + 13 * len(axle.wheels) and len(axle.wheels) == 2
    for k, w in enumerate(axle.wheels):
        assert names[1 + 13 * k: 14 + 13 * k] == tuple(f"{w.name}.{f}" for f in WHEEL_FIELDS)


def _full_answer_values(step, model):
    """{plant name: value} of the full answer's wheel/pose and wheel/channels messages (their
    plain data, the one mapping of a record to the messages)."""
    parts = rm.step_parts(step, stamp=1, geometry=False, row=False, **rm.layout_of_model(model))
    out = {}
    for topic, kind, data in parts:
        wheel = topic.split("/")[0] + "." if model.is_axle and "/wheel/" in topic else ""
        if kind == "pose":
            _, _, xyz, q = data
            out.update({wheel + k: v for k, v in zip(("x_m", "y_m", "z_m"), xyz)})
            out.update({wheel + k: v for k, v in zip(("qx", "qy", "qz", "qw"), q)})
        elif kind == "joints" and topic.endswith("wheel/channels"):
            out.update({wheel + n: v for n, v in zip(data[2], data[3])})
    return out


@pytest.mark.parametrize("which", ["my_corner", "axle"])
def test_plant_vector_is_the_full_answer_bit_for_bit(which, request):
    model = request.getfixturevalue(which)
    plant = PlantSolver(model)
    names = plant.names
    seen = set()
    for names_, values in _commands(12, axle=model.is_axle):
        index = plant.index
        inputs = plant.parse(names_, values)
        status, res = plant.solve(inputs)
        assert status == SOLVED and plant.values[0] == SOLVED
        full = _full_answer_values(plant.record(index, inputs, res), model)
        for name, v in zip(names[1:], plant.values[1:]):
            assert v == full[name] or (v != v and full[name] != full[name]), (name, v, full[name])
            assert math.isfinite(v)
        seen.add(plant.values.tobytes())
    assert len(seen) == 12  # every command has an answer of its own


def test_the_full_record_is_the_full_profiles_answer(my_corner):
    """PlantSolver.record of a command is what the full profile (LiveSolver) answers it: the same
    warm-started chain, the same channels, compliance and row, bit for bit."""
    plant, full = PlantSolver(my_corner), LiveSolver(my_corner)
    for names, values in _commands(8):
        index = plant.index
        inputs = plant.parse(names, values)
        _, res = plant.solve(inputs)
        a, b = plant.record(index, inputs, res), full.step(names, values)
        assert a.index == b.index and a.ok and b.ok
        assert a.channels == b.channels and a.inputs == b.inputs
        assert np.array_equal(a.compliance_6x6, b.compliance_6x6)
        assert rm.row_of_step(a) == rm.row_of_step(b) or _rows_equal_but_timing(a, b)


def _rows_equal_but_timing(a, b):
    ra, rb = dict(rm.row_of_step(a)), dict(rm.row_of_step(b))
    ra.pop("solve_ms", None), rb.pop("solve_ms", None)
    return ra == rb


@pytest.mark.parametrize("which", ["my_corner", "axle"])
def test_chord_warm_start_gives_the_exact_cold_solve(which, request):
    """The live chain starts each solve from the last equilibrium and its factorised Jacobian
    (chord steps); each answer equals the cold solve of the same command with a fresh Jacobian at
    every iteration (no reuse) to the solver's tolerance, and the factorisation was reused."""
    model = request.getfixturevalue(which)
    plant = PlantSolver(model)
    exact = SolverOptions(reuse_tangent=False)
    reused = 0
    prev_tangent = None
    # a 1 kHz stream: the loads change a little from one command to the next
    stream = [(["input/Fz_N", "input/Fy_N"], [FZ, 2000.0 + 3000.0 * math.sin(2 * math.pi * k / 500.0)])
              for k in range(10)]
    for names, values in stream:
        inputs = plant.parse(names, values)
        _, res = plant.solve(inputs)
        if prev_tangent is not None and np.array_equal(res.tangent.J, prev_tangent.J):
            reused += 1  # the whole solve on the previous factorisation (chord steps only)
        prev_tangent = res.tangent
        cold = solve(model, plant._plan.load_case(inputs, "contact_patch"), options=exact)
        assert cold.converged and res.converged
        for k, v in cold.channels.items():
            if any(k.endswith(s) for s in ("dX_mm", "dY_mm", "dZ_mm")):
                assert abs(res.channels[k] - v) <= 1e-6, (k, res.channels[k], v)
            elif any(k.endswith(s) for s in ("dCamber_deg", "dSWA_deg", "dToe_deg")):
                assert abs(res.channels[k] - v) <= 1e-7, (k, res.channels[k], v)
    if not model.is_axle:  # (on the axle the chord steps give way to a fresh Jacobian within a solve)
        assert reused >= 3, reused  # the chord method was used, not a fresh Jacobian each command


@pytest.mark.parametrize("which", ["my_corner", "axle"])
def test_plant_message_decodes_with_rclpy(which, request):
    pytest.importorskip("rclpy")
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    model = request.getfixturevalue(which)
    plant = PlantSolver(model)
    packer = PlantPacker(plant.names)
    for k, (names, values) in enumerate(_commands(3, axle=model.is_axle)):
        plant.solve(plant.parse(names, values))
        stamp = 1_766_000_000_123_456_789 + k
        data = packer.pack(stamp, plant.values)
        msg = deserialize_message(data, JointState)
        assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(stamp, 1_000_000_000)
        assert msg.header.frame_id == "vehicle"
        assert list(msg.name) == list(plant.names)
        assert list(msg.position) == plant.values.tolist()  # every bit
        assert list(msg.velocity) == [] and list(msg.effort) == []
        # rclpy's own message of the same fields reads back the same
        again = deserialize_message(serialize_message(msg), JointState)
        assert list(again.position) == plant.values.tolist()
        st, nm, vals = decode_plant(data)
        assert st == stamp and nm == plant.names and vals.tolist() == plant.values.tolist()


def test_not_converged_and_rejected_answers_hold_the_last_solved_values(my_corner):
    plant = PlantSolver(my_corner)
    good = plant.solve(plant.parse(["input/Fz_N", "input/Fy_N"], [FZ, 1500.0]))
    assert good[0] == SOLVED
    held = plant.values[1:].copy()
    status, res = plant.solve(plant.parse(["input/Fz_N", "input/Fy_N"], [FZ, -100e3]))
    assert status == NOT_CONVERGED and not res.converged and plant.values[0] == NOT_CONVERGED
    assert np.array_equal(plant.values[1:], held) and np.isfinite(plant.values).all()
    # the next command starts from the last solved state: the same answer as straight after it
    again = PlantSolver(my_corner)
    again.solve(again.parse(["input/Fz_N", "input/Fy_N"], [FZ, 1500.0]))
    again.solve(again.parse(["input/Fz_N", "input/Fy_N"], [FZ, 800.0]))
    plant.solve(plant.parse(["input/Fz_N", "input/Fy_N"], [FZ, 800.0]))
    assert plant.values.tolist() == again.values.tolist()
    # a refused command (rebuild: as the rig refuses it) keeps everything and says so
    out = list(rebuild(my_corner, [(["input/Fz_N"], [FZ]), (["input/Fq_N"], [1.0]), (["input/Fy_N"], [math.inf])]))
    assert [o[0] for o in out] == [SOLVED, REJECTED, REJECTED]
    assert out[1][1][1:].tolist() == out[0][1][1:].tolist() == out[2][1][1:].tolist()
    assert out[1][2] is None and "unknown input" in str(out[1][3])


def test_values_before_any_solved_command_are_the_empty_commands(my_corner):
    plant = PlantSolver(my_corner)
    plant.reject()
    first = plant.values.copy()
    assert first[0] == REJECTED and np.isfinite(first).all()
    ref = PlantSolver(my_corner)
    ref.solve(ref.parse([], []))
    assert first[1:].tolist() == ref.values[1:].tolist()


@pytest.mark.parametrize("which", ["my_corner", "axle"])
def test_rebuild_gives_the_live_chains_answers(which, request):
    model = request.getfixturevalue(which)
    cmds = _commands(9, axle=model.is_axle)
    cmds.insert(4, (["input/Fz_N", "input/Fy_N"], [FZ, -100e3]))  # no equilibrium
    cmds.insert(6, (["input/bogus_N"], [1.0]))  # refused
    live = PlantSolver(model)
    expected = []
    for names, values in cmds:
        try:
            inputs = live.parse(names, values)
        except Exception:
            live.reject()
        else:
            live.solve(inputs)
        expected.append(live.values.tobytes())
    got = list(rebuild(model, cmds))
    assert [v.tobytes() for _, v, _, _ in got] == expected
    assert [s for s, *_ in got].count(NOT_CONVERGED) == 1 and [s for s, *_ in got].count(REJECTED) == 1
    steps = [st for _, _, st, _ in got if st is not None]
    assert [st.index for st in steps] == list(range(len(cmds) - 1))
    assert sum(1 for st in steps if not st.ok) == 1


@pytest.mark.parametrize("which", ["my_corner", "axle"])
def test_fast_parse_gives_the_live_parse_and_its_errors(which, request):
    """PlantSolver.parse works out a name set's mapping once; it gives LiveSolver.parse's dict
    (keys, order, every float) for random commands, and the same refusal for bad ones."""
    from virtual_kc.kc.live import CommandError, command_names

    model = request.getfixturevalue(which)
    plant, live = PlantSolver(model), LiveSolver(model, compliance=False)
    names = list(command_names(model))
    rng = np.random.default_rng(31)
    for _ in range(60):
        chosen = list(rng.choice(names, size=int(rng.integers(0, 6)), replace=False))
        values = [float(rng.uniform(0.0, 5.0)) if n.endswith("preload_factor") else
                  float(rng.uniform(-0.3, 0.3)) if n.endswith("_m") else float(rng.uniform(-5e3, 5e3)) for n in chosen]
        for _repeat in range(2):  # the second time through the cached plan
            a, b = plant.parse(chosen, values), live.parse(chosen, values)
            assert list(a) == list(b) and [x.hex() for x in a.values()] == [x.hex() for x in b.values()]
    bad = [(["input/Fz_N", "input/Fz_N"], [1.0, 2.0]), (["input/Fy_N"], [math.nan]), (["input/Fy_N"], [2e6]),
           (["input/preload_factor"], [-0.5]), (["input/Fy_N"], ["x"]), (["input/Fy_N"], [1.0, 2.0]),
           (["input/Fq_N"], [1.0])]
    for names_, values in bad:
        for _repeat in range(2):
            with pytest.raises(CommandError) as e1:
                plant.parse(names_, values)
            with pytest.raises(CommandError) as e2:
                live.parse(names_, values)
            assert str(e1.value) == str(e2.value)
    # a good set of names with a bad value, after its plan was made, is refused as before
    plant.parse(["input/Fy_N"], [10.0])
    with pytest.raises(CommandError, match="beyond the limit"):
        plant.parse(["input/Fy_N"], [2e6])
