"""``rig --live`` end to end: the rig and the example client examples/live_client.py in separate
processes (timeouts everywhere; no timing is asserted).

200 commands get 200 answers whose stamps are the commands' and whose numbers are those of an
offline solve of the same commands (virtual_kc.kc.live.LiveSolver, the same warm-started chain)
to 1e-9; bad commands get an ERROR status and the rig goes on serving; SIGINT and SIGTERM leave a
finished MCAP (commands and answers) and a complete results.csv.
"""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest

from virtual_kc import load_model
from virtual_kc.kc.live import LiveSolver
from virtual_kc.kc.rows import read_csv
from virtual_kc.sinks import ros_messages as rm
from virtual_kc.sinks.mcap_reader import deserialize, is_finished, iter_messages, read_metadata
from virtual_kc.sinks.mcap_sink import mcap_path_of

REPO = Path(__file__).resolve().parents[1]
CLIENT = REPO / "examples" / "live_client.py"
NS = "/virtual_kc"
FZ = 4709.0

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def _start_rig(args, env, live=("--live",), preexec_fn=None):
    rig = subprocess.Popen([sys.executable, "-m", "virtual_kc.ros.rig", *live, *args], env=env,
                           stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, preexec_fn=preexec_fn)
    line = rig.stdout.readline()  # "rig: live: ready, ..." once it takes commands
    if "ready" not in line:
        rig.kill()
        out, err = rig.communicate(timeout=10)
        pytest.fail(f"the live rig did not start: {line}{out}\n{err[-3000:]}")
    return rig


def _stop_rig(rig, sig=signal.SIGINT, timeout=30.0):
    rig.send_signal(sig)
    try:
        out, err = rig.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        rig.kill()
        out, err = rig.communicate(timeout=10)
        pytest.fail(f"the live rig did not stop on {sig!r}: {err[-3000:]}")
    return out, err


def _client(commands, tmp_path, env, rate=100.0, timeout=30.0):
    cmd_file = tmp_path / "commands.json"
    cmd_file.write_text(json.dumps([{"name": n, "position": v} for n, v in commands]))
    out = tmp_path / "answers.jsonl"
    proc = subprocess.run([sys.executable, str(CLIENT), "--commands", str(cmd_file), "--rate", str(rate),
                           "--jsonl", str(out), "--timeout", "20"], env=env, capture_output=True, text=True,
                          timeout=timeout + 30)
    lines = proc.stdout.strip().splitlines()
    assert lines, proc.stderr
    result = json.loads(lines[-1])
    answers = [json.loads(x) for x in out.read_text().splitlines()]
    return proc, result, answers


def _by_topic(answers):
    out = {}
    for a in answers:
        out.setdefault(a["topic"], []).append(a)
    return out


def _sent_stamps(run_dir):
    """The commands' stamps as the rig recorded them, in arrival order."""
    return [m.log_time_ns for m in iter_messages(run_dir / "bag", topics=[f"{NS}/command"])]


def _check_answers_against_offline(answers, commands, stamps, model, failed=()):
    """Every answer == the offline chain's step converted to SI (the same float operations)."""
    solver = LiveSolver(model)
    got = _by_topic(answers)
    channels = {a["stamp_ns"]: a for a in got["wheel/channels"]}
    poses = {a["stamp_ns"]: a for a in got["wheel/pose"]}
    n_checked = 0
    for (names, values), stamp in zip(commands, stamps):
        try:
            step = solver.step(names, values)
        except Exception:  # a refused command: the rig refuses it too (checked by the caller)
            continue
        if not step.ok:
            assert stamp not in channels and stamp not in poses
            continue
        ch = channels[stamp]
        want = dict(rm.si(k, v) for k, v in step.channels.items())
        want.update({"input/" + rm.si(k, v)[0]: rm.si(k, v)[1] for k, v in step.inputs.items()})
        assert ch["name"] == list(want)
        for name, v in zip(ch["name"], ch["position"]):
            assert abs(v - want[name]) <= 1e-9 * max(1.0, abs(want[name])), (stamp, name, v, want[name])
        pos = poses[stamp]["position"]
        for a, b in zip(pos, step.wheel_centre_mm):
            assert abs(a - b * 1e-3) <= 1e-12
        n_checked += 1
    return n_checked


def _sine(n):
    return [(["input/Fz_N", "input/Fy_N", "input/rack_m"],
             [FZ, 4000.0 * math.sin(2 * math.pi * k / 100.0), 0.005 * math.sin(math.pi * k / 100.0)])
            for k in range(n)]


def test_200_commands_200_answers_stamped_and_equal_to_an_offline_solve(tmp_path, ros_env):
    run_dir = tmp_path / "run"
    commands = _sine(200)
    rig = _start_rig(["--out", str(run_dir)], ros_env)
    try:
        client, result, answers = _client(commands, tmp_path, ros_env, rate=100.0)
    finally:
        out, err = _stop_rig(rig, signal.SIGINT)
    assert rig.returncode == 130, err[-3000:]
    assert "200 commands, 200 answered, 0 not converged, 0 rejected" in out, out
    assert client.returncode == 0, (result, client.stderr[-2000:])
    assert result["sent"] == 200 and result["answered"] == 200 and result["lost"] == 0
    assert result["answered_twice"] == 0 and result["out_of_order"] == 0 and result["errors"] == 0
    got = _by_topic(answers)
    for topic in ("wheel/pose", "wheel/channels", "status"):
        assert len(got[topic]) == 200, topic
    stamps = _sent_stamps(run_dir)
    assert len(stamps) == 200 and stamps == sorted(stamps)
    # each answer carries its command's stamp, in order, once
    assert [a["stamp_ns"] for a in got["wheel/pose"]] == stamps
    assert [a["stamp_ns"] for a in got["status"]] == stamps
    assert all(a["level"] == 0 and a["name"] == "virtual_kc/step" for a in got["status"])
    assert _check_answers_against_offline(answers, commands, stamps, load_model("double_wishbone.yaml")) == 200

    # the run folder: the recording holds the commands and the answers; results.csv the rows
    mcap = mcap_path_of(run_dir)
    assert is_finished(mcap) and (run_dir / "bag" / "metadata.yaml").is_file()
    counts = Counter(m.topic for m in iter_messages(run_dir / "bag"))
    assert counts[f"{NS}/command"] == 200 and counts[f"{NS}/status"] == 200
    assert counts[f"{NS}/wheel/pose"] == 200 and counts[f"{NS}/bushings/UAFc"] == 200
    assert 1 <= counts[f"{NS}/geometry"] < 200  # the markers at a lower rate (20 Hz of stamps)
    rows = read_csv(run_dir / "results.csv")
    assert [int(r["step"]) for r in rows] == list(range(200))
    recorded = [deserialize(m.msgtype, m.data) for m in iter_messages(run_dir / "bag", topics=[f"{NS}/command"])]
    assert [list(c.position) for c in recorded] == [v for _, v in commands]
    run = dict(read_metadata(run_dir / "bag"))["virtual_kc/run"]
    assert run["steps_written"] == "200" and run["outcome"] == "KeyboardInterrupt"
    assert (run_dir / "sequence.yaml").read_text().count("input/Fy_N") == 1  # the session's inputs


def test_bad_commands_get_an_error_status_and_the_rig_goes_on(tmp_path, ros_env):
    run_dir = tmp_path / "run"
    good = (["input/Fz_N", "input/Fy_N"], [FZ, 1000.0])
    commands = [
        good,
        (["input/Fy"], [1.0]),  # unknown name
        (["input/Fy_N"], [math.nan]),  # not finite
        (["input/rack_m"], [0.7]),  # beyond the documented limit (0.5 m)
        (["input/Fz_N", "input/Fy_N"], [FZ, -100e3]),  # valid, but no equilibrium (overload)
        (["input/Fz_N", "input/Fy_N"], [FZ, 1500.0]),  # from the last good state
    ]
    # live as a ROS parameter this time
    rig = _start_rig(["--out", str(run_dir)], ros_env, live=("--ros-args", "-p", "live:=true", "--"))
    try:
        client, result, answers = _client(commands, tmp_path, ros_env, rate=20.0)
        assert rig.poll() is None  # it survived them all
    finally:
        out, err = _stop_rig(rig, signal.SIGTERM)
    assert rig.returncode == 143, err[-3000:]
    assert "6 commands, 2 answered, 1 not converged, 3 rejected" in out, out
    assert result["answered"] == 6 and result["lost"] == 0 and result["errors"] == 4, result
    stamps = _sent_stamps(run_dir)
    assert len(stamps) == 6
    status = {a["stamp_ns"]: a for a in _by_topic(answers)["status"]}
    levels = [status[s]["level"] for s in stamps]
    assert levels == [0, 2, 2, 2, 2, 0]
    assert [status[s]["name"] for s in stamps[1:4]] == ["virtual_kc/command"] * 3
    assert "unknown input 'input/Fy'" in status[stamps[1]]["message"]
    assert "finite" in status[stamps[2]]["message"]
    assert "beyond the limit" in status[stamps[3]]["message"]
    assert status[stamps[4]]["name"] == "virtual_kc/step" and "did not converge" in status[stamps[4]]["message"]
    poses = {a["stamp_ns"] for a in _by_topic(answers)["wheel/pose"]}
    assert poses == {stamps[0], stamps[5]}  # nothing published for the failed or refused ones
    for a in _by_topic(answers)["wheel/channels"]:
        assert all(math.isfinite(v) for v in a["position"])
    assert _check_answers_against_offline(answers, commands, stamps, load_model("double_wishbone.yaml")) == 2
    rows = read_csv(run_dir / "results.csv")
    assert [r["converged"] for r in rows] == ["true", "false", "true"]
    assert is_finished(mcap_path_of(run_dir))
    recorded = Counter(m.topic for m in iter_messages(run_dir / "bag"))
    assert recorded[f"{NS}/command"] == 6 and recorded[f"{NS}/status"] == 6


@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_interruption_mid_stream_leaves_a_valid_mcap(tmp_path, ros_env, sig, code):
    from rosbags.highlevel import AnyReader

    run_dir = tmp_path / "run"
    rig = _start_rig(["--out", str(run_dir)], ros_env)
    cmd_file = tmp_path / "commands.json"
    cmd_file.write_text(json.dumps([{"name": n, "position": v} for n, v in _sine(3000)]))
    client = subprocess.Popen([sys.executable, str(CLIENT), "--commands", str(cmd_file), "--rate", "200",
                               "--timeout", "20"], env=ros_env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    try:
        partial = run_dir / "results.csv.partial"
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60:
            if partial.exists() and len(partial.read_text().splitlines()) > 50:
                break
            time.sleep(0.05)
        assert rig.poll() is None
    finally:
        out, err = _stop_rig(rig, sig)
        client.kill()
        client.communicate(timeout=10)
    assert rig.returncode == code, err[-3000:]
    rows = read_csv(run_dir / "results.csv")
    assert 50 <= len(rows) < 3000
    assert [int(r["step"]) for r in rows] == list(range(len(rows)))
    mcap = mcap_path_of(run_dir)
    assert is_finished(mcap) and (run_dir / "bag" / "metadata.yaml").is_file()
    poses = [m for m in iter_messages(run_dir / "bag", topics=[f"{NS}/wheel/pose"])]
    commands = [m for m in iter_messages(run_dir / "bag", topics=[f"{NS}/command"])]
    assert len(poses) == len(rows) == len(commands)  # every answered command, complete
    assert [m.log_time_ns for m in poses] == [m.log_time_ns for m in commands]
    run = dict(read_metadata(run_dir / "bag"))["virtual_kc/run"]
    assert run["outcome"] == ("KeyboardInterrupt" if sig == signal.SIGINT else "RunTerminated")
    with AnyReader([run_dir / "bag"]) as reader:  # an independent reader opens it
        n = sum(1 for c, *_ in reader.messages() if c.topic == f"{NS}/wheel/channels")
    assert n == len(rows)


def test_sigint_stops_a_rig_started_with_sigint_ignored(tmp_path, ros_env):
    """A background job of a script (``rig --live & ... kill -INT $!``) starts with SIGINT
    ignored; the rig stops on it all the same, as rclpy's own nodes do: exit 130, outputs closed
    (it used to go on serving until killed)."""
    run_dir = tmp_path / "run"
    rig = _start_rig(["--out", str(run_dir)], ros_env,
                     preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    try:
        client, result, answers = _client(_sine(20), tmp_path, ros_env, rate=100.0)
    finally:
        out, err = _stop_rig(rig, signal.SIGINT)
    assert rig.returncode == 130, err[-3000:]
    assert result["answered"] == 20 and len(read_csv(run_dir / "results.csv")) == 20
    assert is_finished(mcap_path_of(run_dir))
    run = dict(read_metadata(run_dir / "bag"))["virtual_kc/run"]
    assert run["outcome"] == "KeyboardInterrupt"


def test_live_and_sequence_together_is_bad_input(ros_env):
    proc = subprocess.run([sys.executable, "-m", "virtual_kc.ros.rig", "--live", "--sequence", "lateral"],
                          env=ros_env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].startswith("rig: error: --live takes its loads")


def test_the_single_threaded_executor_serves_commands_too(tmp_path, ros_env):
    """The rig spins its node with rclpy's EventsExecutor where rclpy has it;
    VIRTUAL_KC_EXECUTOR=single keeps the SingleThreadedExecutor (a fallback): the same answers."""
    from virtual_kc.ros.rig import EXECUTOR_ENV, make_executor

    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    try:
        from rclpy.experimental import EventsExecutor  # noqa: F401
        has_events = True
    except ImportError:  # an rclpy without it: the fallback
        has_events = False
    rclpy.init()
    try:
        ex = make_executor()
        assert isinstance(ex, SingleThreadedExecutor) is not has_events
        assert type(ex).__name__ == ("EventsExecutor" if has_events else "SingleThreadedExecutor")
        ex.shutdown()
    finally:
        rclpy.shutdown()
    env = dict(ros_env, **{EXECUTOR_ENV: "single"})
    run_dir = tmp_path / "run"
    commands = _sine(40)
    rig = _start_rig(["--out", str(run_dir), "--debug"], env)
    try:
        client, result, answers = _client(commands, tmp_path, env, rate=100.0)
    finally:
        out, err = _stop_rig(rig, signal.SIGINT)
    assert rig.returncode == 130, err[-3000:]
    assert "executor: SingleThreadedExecutor" in out + err, (out + err)[-3000:]
    assert result["answered"] == 40 and result["lost"] == 0 and result["answered_twice"] == 0, result
    stamps = _sent_stamps(run_dir)
    assert _check_answers_against_offline(answers, commands, stamps, load_model("double_wishbone.yaml")) == 40


def test_an_unknown_executor_choice_is_bad_input(tmp_path, ros_env, monkeypatch):
    """VIRTUAL_KC_EXECUTOR takes events or single: anything else stops the rig before it starts,
    exit 2, one line naming the variable, what was found and what is expected."""
    from virtual_kc.ros.rig import EXECUTOR_ENV, BadInput, make_executor

    monkeypatch.setenv(EXECUTOR_ENV, "singel")
    with pytest.raises(BadInput, match="VIRTUAL_KC_EXECUTOR: found 'singel'; expected 'events' or 'single'"):
        make_executor()
    p = subprocess.run([sys.executable, "-m", "virtual_kc.ros.rig", "--live", "--out", "unused"],
                       env=dict(ros_env, **{EXECUTOR_ENV: "singel"}), capture_output=True, text=True,
                       timeout=120, stdin=subprocess.DEVNULL, cwd=tmp_path)
    assert p.returncode == 2, p.stdout + p.stderr
    assert not (tmp_path / "unused").exists()  # stopped before anything was written
    lines = [line for line in p.stderr.splitlines() if line.strip()]
    assert lines[-1].startswith("rig: error: environment variable VIRTUAL_KC_EXECUTOR: found 'singel'"), p.stderr


def test_commands_read_from_the_bytes_get_the_answers_of_rclpys_reading(tmp_path, ros_env, monkeypatch):
    """The rig reads a command straight from its CDR (virtual_kc.sinks.cdr.decode_joint_state) and
    leaves what that reader does not take to rclpy: the same results.csv either way, and a stream
    that is no JointState or has a negative stamp is rejected on both paths, the rig serving on."""
    import rclpy
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    from virtual_kc.ros.live import LiveRig
    from virtual_kc.sinks import cdr

    def command(names, values, sec=1000, nanosec=5):
        m = JointState()
        m.header.stamp.sec, m.header.stamp.nanosec = sec, nanosec
        m.name, m.position = names, values
        return serialize_message(m)

    stream = [command(["input/Fz_N", "input/Fy_N"], [FZ, 1000.0 * k], nanosec=k) for k in range(4)]
    stream.insert(2, b"\x00\x01\x00\x00garbage")  # no JointState
    stream.insert(3, command(["input/Fy_N"], [1.0], sec=-1))  # a negative stamp
    rclpy.init()
    rows = {}
    try:
        for path in ("bytes", "rclpy"):
            if path == "rclpy":
                monkeypatch.setattr(cdr, "decode_joint_state", lambda data: None)
            node = rclpy.create_node("vkc_live_reader_" + path, namespace=NS)
            rig = LiveRig(node, model=load_model("double_wishbone.yaml"), run_dir=tmp_path / path, mcap=False)
            rig.open()
            for data in stream:
                rig.handle(data)
            rig.close()
            node.destroy_node()
            assert (rig.received, rig.answered, rig.rejected) == (6, 4, 2), path
            rows[path] = read_csv(tmp_path / path / "results.csv")
    finally:
        rclpy.shutdown()
    drop = ("solve_ms",)
    assert [{k: v for k, v in r.items() if k not in drop} for r in rows["bytes"]] == \
        [{k: v for k, v in r.items() if k not in drop} for r in rows["rclpy"]]
    assert [r["Fy_N"] for r in rows["bytes"]] == ["0.0", "1000.0", "2000.0", "3000.0"]


def _client_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("live_client", CLIENT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.parametrize("frame", ["", "a", "ab", "abc", "abcd", "base_link", "wheel_centre_frame_1"])
def test_the_client_reads_stamps_and_a_status_level_from_the_bytes_as_rclpy_decodes_them(frame):
    """The example client counts answers from the head of their CDR (stamp; the first status's
    level) and deserializes only what it must: those fields agree with rclpy's decoding, for
    every length of frame_id (the padding after it), and an unreadable stream gives None (the
    client then deserializes)."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import PoseStamped
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    client = _client_module()
    stamp = (1_797_000_123, 987_654_321)
    want = stamp[0] * 1_000_000_000 + stamp[1]
    for level in (0, 1, 2, 3):
        msg = DiagnosticArray()
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
        msg.header.frame_id = frame
        msg.status = [DiagnosticStatus(level=bytes([level]), name="virtual_kc/step", message="m",
                                       values=[KeyValue(key="k", value="v")]),
                      DiagnosticStatus(level=b"\x00", name="virtual_kc/row")]
        data = serialize_message(msg)
        assert client.header_stamp_ns(data) == want
        assert client.first_status_level(data) == bytes([level])
    msg.status = []
    assert client.first_status_level(serialize_message(msg)) is None  # no status: decode it
    for other in (PoseStamped(), JointState(name=["a"], position=[1.0])):
        other.header.stamp.sec, other.header.stamp.nanosec = stamp
        other.header.frame_id = frame
        assert client.header_stamp_ns(serialize_message(other)) == want
    data = bytearray(serialize_message(other))
    data[1] = 0  # big-endian CDR: not read from the bytes
    assert client.header_stamp_ns(bytes(data)) is None and client.first_status_level(bytes(data)) is None
    assert client.header_stamp_ns(b"\x00\x01\x00\x00") is None  # truncated
