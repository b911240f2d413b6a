"""End-to-end tests of the ``rig`` node, each in separate processes with timeouts.

The rig runs the bundled ``lateral`` sequence (34 steps) as a subprocess; the example
subscriber examples/bench_subscriber.py (``--jsonl --raw``) receives in another process. The
received values are checked against the run's results.csv after unit conversion, the received
bytes against the run's MCAP, which is also read back with rosbags and the mcap summary reader.
"""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from virtual_kc.kc.rows import read_csv
from virtual_kc.sinks.mcap_reader import is_finished, iter_messages
from virtual_kc.sinks.mcap_sink import mcap_path_of

REPO = Path(__file__).resolve().parents[1]
SUBSCRIBER = REPO / "examples" / "bench_subscriber.py"
RERUN = Path(sys.executable).with_name("rerun")
BUDGET_S = 28.0
SEQUENCE = "lateral"


def _rig(args, env):
    return subprocess.Popen([sys.executable, "-m", "virtual_kc.ros.rig", *args], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


class _Subscriber(subprocess.Popen):
    """The example subscriber; its JSON lines go to a file (a pipe would fill up and block it
    while the test waits for the rig), ``communicate()`` returns them as stdout."""

    def __init__(self, args, env):
        import tempfile

        self._out = tempfile.TemporaryFile(mode="w+", encoding="utf-8")
        super().__init__([sys.executable, str(SUBSCRIBER), "--jsonl", "--raw", *args], env=env,
                         stdin=subprocess.DEVNULL, stdout=self._out, stderr=subprocess.PIPE,
                         text=True)

    def communicate(self, input=None, timeout=None):
        _, err = super().communicate(input, timeout)
        self._out.seek(0)
        return self._out.read(), err


def _subscriber(args, env):
    return _Subscriber(args, env)


def _finish(procs, t0, budget=BUDGET_S):
    outs = []
    try:
        for p in procs:
            outs.append(p.communicate(timeout=max(1.0, budget - (time.monotonic() - t0))))
    except subprocess.TimeoutExpired:
        report = []
        for p in procs:
            if p.poll() is None:
                p.kill()
            o, e = p.communicate(timeout=5)
            report.append(f"--- {' '.join(map(str, p.args[1:4]))} rc={p.returncode}\n"
                          f"{o[-2000:]}\n{e[-3000:]}")
        pytest.fail(f"not finished within {budget} s\n" + "\n".join(report))
    return outs


def _signal_after_rows(rig, run_dir, rows: int, sig, *, timeout_s: float):
    """Send ``sig`` to the rig once its results.csv.partial has ``rows`` rows; its output."""
    t0 = time.monotonic()
    try:
        partial = run_dir / "results.csv.partial"
        while time.monotonic() - t0 < timeout_s:
            if partial.exists() and len(partial.read_text().splitlines()) >= rows + 1:  # + header
                break
            if rig.poll() is not None:
                break
            time.sleep(0.05)
        assert rig.poll() is None, rig.communicate()
        rig.send_signal(sig)
        return rig.communicate(timeout=20)
    finally:
        if rig.poll() is None:
            rig.kill()
            rig.wait(timeout=5)


def _exchange(rig_args, sub_args, env, *, sub_first=True, grace_s=4.0, budget=13.0):
    """Run the rig and a subscriber; the subscriber gets ``grace_s`` after the rig exits.

    Returns (rig, rig_out, rig_err, sub, sub_out, sub_err)."""
    t0 = time.monotonic()
    sub = rig = None
    try:
        if sub_first:
            sub = _subscriber(sub_args, env)
            assert sub.stderr.readline().strip() == "READY"  # the subscriber's node exists
        rig = _rig(rig_args, env)
        rig_out, rig_err = rig.communicate(timeout=budget)
        if sub is None:
            sub = _subscriber(sub_args, env)
        sub_out, sub_err = sub.communicate(timeout=grace_s + max(0.0, budget - (time.monotonic() - t0)))
    except subprocess.TimeoutExpired:
        for p in (rig, sub):
            if p is not None and p.poll() is None:
                p.kill()
        rig_out, rig_err = rig.communicate(timeout=5) if rig else ("", "")
        sub_out, sub_err = sub.communicate(timeout=5) if sub else ("", "")
    return rig, rig_out, rig_err, sub, sub_out, sub_err


def _received(sub_out):
    """topic -> [json line, ...] in arrival order."""
    out = {}
    for line in sub_out.splitlines():
        d = json.loads(line)
        out.setdefault(d["topic"], []).append(d)
    return out


def _stamp(d):
    return d["stamp_ns"]


def _check_against_csv(received, rows, ns, period_ns=1_000_000):
    """Values the subscriber got == results.csv after unit conversion (exactly: same float ops)."""
    assert len(rows) > 0
    status = received[f"{ns}/status"]
    assert len(status) == len(rows)
    stamps = []
    for d, row in zip(status, rows):
        st = {s["name"]: s for s in d["msg"]["status"]}
        got_row = {kv["key"]: kv["value"] for kv in st["virtual_kc/row"]["values"]}
        assert got_row == row  # the CSV row, string for string
        stamps.append(d["msg"]["header"]["stamp"]["sec"] * 10**9
                      + d["msg"]["header"]["stamp"]["nanosec"])
    # one stamp per step: t0 + index * period (1 ms unpaced, 1/rate with --rate)
    assert [s - stamps[0] for s in stamps] == [int(r["step"]) * period_ns for r in rows]
    by_stamp = dict(zip(stamps, rows))
    for d in received[f"{ns}/wheel/channels"]:
        row = by_stamp[_stamp(d)]
        values = dict(zip(d["msg"]["name"], d["msg"]["position"]))
        for k in ("dX", "dY", "dZ", "dTrack", "dWheelbase"):
            assert values[f"{k}_m"] == float(row[f"{k}_mm"]) * 1e-3, k
        for k in ("dCamber", "dSWA", "dToe"):
            assert values[f"{k}_rad"] == math.radians(float(row[f"{k}_deg"])), k
        assert values["input/Fy_N"] == float(row["Fy_N"])
        assert values["spring.force_N"] == float(row["spring.force_N"])
    for topic, lines in received.items():
        if "/bushings/" in topic:
            name = topic.rsplit("/", 1)[1]
            for d in lines:
                row = by_stamp[_stamp(d)]
                w = d["msg"]["wrench"]
                assert w["force"]["x"] == float(row[f"{name}.Fx_N"])
                assert w["force"]["z"] == float(row[f"{name}.Fz_N"])
                assert w["torque"]["y"] == float(row[f"{name}.My_Nmm"]) * 1e-3
                assert d["msg"]["header"]["frame_id"] == f"bushing/{name}"
        if "/spring_rods/" in topic:
            name = topic.rsplit("/", 1)[1]
            for d in lines:
                row = by_stamp[_stamp(d)]
                assert d["msg"]["effort"] == [float(row[f"{name}.force_N"])]
                assert d["msg"]["position"] == [float(row[f"{name}.deformation_mm"]) * 1e-3]


def _check_bytes_match_mcap(received, run_dir):
    """What the subscriber received is what the MCAP holds (plus DDS padding to 4 bytes)."""
    recorded = {}
    for m in iter_messages(run_dir / "bag"):
        recorded.setdefault(m.topic, []).append(bytes(m.data).hex())
    assert set(received) == set(recorded)
    for topic, datas in recorded.items():
        got = [d["cdr"] for d in received[topic]]
        assert len(got) == len(datas), topic
        for want, have in zip(datas, got):
            assert have[:len(want)] == want and len(have) - len(want) <= 6, topic


def _check_mcap_readers(run_dir, rows, ns, interrupted=False):
    n_ok = sum(r["converged"] == "true" for r in rows)
    if interrupted:
        # run_sequence hands each step to every sink with SIGINT/SIGTERM held back, so an
        # interrupted run has exactly the same steps in results.csv and in the recording.
        n_status = sum(1 for m in iter_messages(run_dir / "bag") if m.topic == f"{ns}/status")
        assert n_status == len(rows), (n_status, len(rows))
    with AnyReader([run_dir / "bag"]) as reader:
        counts = {}
        for conn, t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    with open(mcap_path_of(run_dir), "rb") as f:
        summary = make_reader(f).get_summary()
    stats = {c.topic: summary.statistics.channel_message_counts[cid]
             for cid, c in summary.channels.items()}
    assert stats == counts
    assert stats.pop(f"{ns}/setup") == 1
    assert stats.pop(f"{ns}/status") == len(rows)
    assert set(stats.values()) == {n_ok}
    indexed = set()
    for ci in summary.chunk_indexes:
        indexed |= set(ci.message_index_offsets)
    assert indexed == set(summary.channels)


@pytest.mark.ros
@pytest.mark.slow
def test_subscriber_from_the_start_gets_every_topic_of_every_step(tmp_path, ros_env):
    t0 = time.monotonic()
    for attempt in range(2):
        run_dir = tmp_path / f"run{attempt}"
        left = BUDGET_S - (time.monotonic() - t0)
        rig, rig_out, rig_err, sub, sub_out, sub_err = _exchange(
            ["--sequence", SEQUENCE, "--out", str(run_dir), "--no-rerun"], ["--timeout", "25"],
            ros_env, grace_s=3.0, budget=left - 3.5)
        report = (f"rig rc={rig.returncode}\n{rig_out}\n{rig_err}\nsub rc={sub.returncode}\n"
                  f"{sub_err}")
        assert rig.returncode == 0, report
        # Retried once, if time is left, only when DDS discovery never connected the two
        # processes (nothing at all received; seen on a loaded shared host): missing messages
        # are never retried.
        if sub_out.strip() or BUDGET_S - (time.monotonic() - t0) < 12.0:
            break
    assert sub.returncode == 0, report
    received = _received(sub_out)
    rows = read_csv(run_dir / "results.csv")
    assert len(rows) == 34
    ns = "/virtual_kc"
    expected = {f"{ns}/{t}" for t in ("status", "setup", "wheel/pose", "wheel/channels", "load",
                                       "geometry", "spring_rods/spring", "spring_rods/trackrod")}
    assert expected <= set(received)
    assert sum("/bushings/" in t for t in received) == 10
    for topic, lines in received.items():
        assert len(lines) == (1 if topic.endswith("/setup") else 34), topic
    # all messages of a step share one stamp
    stamps = {t: [d["stamp_ns"] for d in lines] for t, lines in received.items()
              if not t.endswith("/setup")}
    assert len({tuple(v) for v in stamps.values()}) == 1
    _check_against_csv(received, rows, ns)
    _check_bytes_match_mcap(received, run_dir)
    _check_mcap_readers(run_dir, rows, ns)
    setup = received[f"{ns}/setup"][0]["msg"]["data"]
    assert "sequence_yaml:" in setup and "model_yaml:" in setup


@pytest.mark.ros
@pytest.mark.slow
def test_late_volatile_subscriber_with_wait_misses_nothing_params_and_namespace(tmp_path, ros_env):
    """Options as ROS parameters, the namespace remapped, the subscriber started after the rig."""
    run_dir = tmp_path / "run"
    t0 = time.monotonic()
    rig = _rig(["--ros-args", "-r", "__ns:=/front_left", "-p", f"sequence:={SEQUENCE}",
                "-p", f"out:={run_dir}", "-p", "wait_for_subscribers:=1", "-p", "no_rerun:=true",
                "-p", "rate:=200"], ros_env)
    # the rig is up and waiting before the subscriber exists
    line = ""
    while "waiting for 1 subscriber" not in line and time.monotonic() - t0 < 15:
        line = rig.stderr.readline()
        if not line and rig.poll() is not None:
            break
    assert "waiting for 1 subscriber" in line, f"rig rc={rig.poll()}: {line}"
    time.sleep(0.5)
    sub = _subscriber(["--namespace", "/front_left", "--volatile", "--timeout", "20"], ros_env)
    (sub_out, sub_err), (rig_out, rig_err) = _finish([sub, rig], t0)
    report = f"rig rc={rig.returncode}\n{rig_out}\n{rig_err}\nsub rc={sub.returncode}\n{sub_err}"
    assert rig.returncode == 0 and sub.returncode == 0, report
    received = _received(sub_out)
    assert all(t.startswith("/front_left/") for t in received)
    for topic, lines in received.items():
        assert len(lines) == (1 if topic.endswith("/setup") else 34), (topic, report)
    rows = read_csv(run_dir / "results.csv")
    _check_against_csv(received, rows, "/front_left", period_ns=5_000_000)
    _check_bytes_match_mcap(received, run_dir)
    # paced at 200 Hz: stamps 5 ms apart
    st = [d["stamp_ns"] for d in received["/front_left/status"]]
    assert {b - a for a, b in zip(st, st[1:])} == {5_000_000}


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_signal_mid_sequence_leaves_valid_outputs(tmp_path, ros_env, sig, code):
    run_dir = tmp_path / "run"
    rig = _rig(["--sequence", SEQUENCE, "--out", str(run_dir), "--rate", "10"], ros_env)
    out, err = _signal_after_rows(rig, run_dir, 5, sig, timeout_s=20)
    assert rig.returncode == code, err
    rows = read_csv(run_dir / "results.csv")  # renamed from .partial at close: complete rows
    assert 5 <= len(rows) < 34
    assert [int(r["step"]) for r in rows] == list(range(len(rows)))
    assert (run_dir / "results.csv").read_text().endswith("\n")
    mcap = mcap_path_of(run_dir)
    assert is_finished(mcap) and (run_dir / "bag" / "metadata.yaml").is_file()
    _check_mcap_readers(run_dir, rows, "/virtual_kc", interrupted=True)
    ver = subprocess.run([str(RERUN), "rrd", "verify", str(run_dir / "run.rrd")],
                         capture_output=True, text=True, timeout=60)
    assert ver.returncode == 0, ver.stdout + ver.stderr
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["steps"]["planned"] == 34 and summary["status"] == "interrupted"
    # every sink got the same steps (signals are held while a step is handed out)
    assert summary["steps"]["solved"] == len(rows)


@pytest.mark.ros
@pytest.mark.slow
def test_a_long_run_recorded_in_the_side_process_holds_the_bytes_published(tmp_path, ros_env):
    """From REMOTE_MCAP_MIN_STEPS steps on, the rig's recorder runs in its side process, fed the
    bytes the publisher made (ForwardingMcapSink): what a subscriber received is what the bag
    holds, step for step, and the bag reads back as any other (rosbags, the mcap summary)."""
    from virtual_kc.apps.run import REMOTE_MCAP_MIN_STEPS

    from benchmarks.long_run import write_sequence
    n = 240
    seq = write_sequence(tmp_path, n)  # the long-run benchmark's lateral sweep
    assert n >= REMOTE_MCAP_MIN_STEPS  # else this run would record in the rig's own process
    run_dir = tmp_path / "run"
    rig, rig_out, rig_err, sub, sub_out, sub_err = _exchange(
        ["--sequence", str(seq), "--out", str(run_dir), "--no-rerun"], ["--timeout", "40"],
        ros_env, grace_s=4.0, budget=45.0)
    report = f"rig rc={rig.returncode}\n{rig_out}\n{rig_err}\nsub rc={sub.returncode}\n{sub_err}"
    assert rig.returncode == 0 and sub.returncode == 0, report
    rows = read_csv(run_dir / "results.csv")
    assert len(rows) == n
    received = _received(sub_out)
    assert len(received["/virtual_kc/status"]) == n, report
    _check_against_csv(received, rows, "/virtual_kc")
    _check_bytes_match_mcap(received, run_dir)
    _check_mcap_readers(run_dir, rows, "/virtual_kc")


@pytest.mark.ros
@pytest.mark.slow
@pytest.mark.parametrize("sig,code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_during_a_long_run_leaves_the_same_steps_in_the_bag_and_the_csv(tmp_path, ros_env, sig, code):
    """The side process's recorder gets the steps in batches: a run interrupted mid-way still
    has in its finished bag exactly the steps of its results.csv."""
    from benchmarks.long_run import write_sequence
    seq = write_sequence(tmp_path, 240)
    run_dir = tmp_path / "run"
    rig = _rig(["--sequence", str(seq), "--out", str(run_dir), "--rate", "100", "--no-rerun"], ros_env)
    out, err = _signal_after_rows(rig, run_dir, 50, sig, timeout_s=30)
    assert rig.returncode == code, err
    rows = read_csv(run_dir / "results.csv")
    assert 50 <= len(rows) < 240
    assert is_finished(mcap_path_of(run_dir)) and (run_dir / "bag" / "metadata.yaml").is_file()
    _check_mcap_readers(run_dir, rows, "/virtual_kc", interrupted=True)


@pytest.mark.ros
@pytest.mark.slow
def test_failed_step_exit_1_status_only(tmp_path, ros_env):
    run_dir = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "virtual_kc.ros.rig", "--sequence", "overload",
                           "--out", str(run_dir), "--no-rerun", "--debug"], env=ros_env, capture_output=True,
                          text=True, timeout=BUDGET_S)
    assert proc.returncode == 1, proc.stderr
    # --debug: how the rig joined the graph, and when each phase of the run ended, in order
    assert "Fast DDS profile fastdds_participant.xml applied" in proc.stderr, proc.stderr
    line = [x for x in proc.stderr.splitlines() if "timeline (s since the process started): " in x]
    assert len(line) == 1, proc.stderr
    marks = [part.rpartition(" ") for part in line[0].split(": ", 2)[-1].split(", ")]
    assert [m[0] for m in marks] == ["joined the ROS graph", "run started", "outputs open", "first step",
                                     "last step", "outputs closed", "subscribers served"], line
    values = [float(m[2]) for m in marks]
    assert values == sorted(values) and 0 < values[0] < values[-1] < BUDGET_S, line
    rows = read_csv(run_dir / "results.csv")
    assert rows[-1]["converged"] == "false"
    _check_mcap_readers(run_dir, rows, "/virtual_kc")  # the failed step: on status only
    msgs = [m for m in iter_messages(run_dir / "bag") if m.topic.endswith("/status")]
    from virtual_kc.sinks.mcap_reader import deserialize

    last = deserialize(msgs[-1].msgtype, msgs[-1].data).status[0]
    assert last.level == b"\x02" and last.name == "virtual_kc/step"


def test_bad_input_one_line_exit_2(tmp_path, ros_env):
    for args in (["--sequence", "no_such_sequence"], [], ["--sequence", SEQUENCE, "--rate", "-1"],
                 ["--sequence", SEQUENCE, "--model", "no_such_model"]):
        proc = subprocess.run([sys.executable, "-m", "virtual_kc.ros.rig", "--out",
                               str(tmp_path / "r"), *args], env=ros_env, capture_output=True,
                              text=True, timeout=BUDGET_S)
        lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("rig: ")]
        assert proc.returncode == 2, (args, proc.stderr)
        assert len(lines) == 1 and lines[0].startswith("rig: error: "), (args, proc.stderr)
        assert "Traceback" not in proc.stderr


def test_help_without_rclpy():
    code = ("import sys, contextlib, io\n"
            "import virtual_kc.ros.rig as rig\n"
            "buf = io.StringIO()\n"
            "with contextlib.redirect_stdout(buf):\n"
            "    try:\n"
            "        rig.main(['--help'])\n"
            "    except SystemExit as e:\n"
            "        assert e.code == 0\n"
            "assert 'usage: rig' in buf.getvalue() and '--wait-for-subscribers' in buf.getvalue()\n"
            "assert 'rclpy' not in sys.modules, 'rclpy imported for --help'\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr


@pytest.mark.ros
@pytest.mark.slow
def test_hold_latches_the_run_for_a_late_subscriber(tmp_path, ros_env):
    """--hold: after the run, a transient-local subscriber still gets every step, ending with
    the last state; Ctrl-C ends the hold with the run's exit code."""
    run_dir = tmp_path / "run"
    t0 = time.monotonic()
    rig = _rig(["--sequence", SEQUENCE, "--out", str(run_dir), "--no-rerun", "--hold"], ros_env)
    sub = None
    try:
        line = ""
        while not line.startswith("rig: ") and time.monotonic() - t0 < 15:
            line = rig.stdout.readline()
            if not line and rig.poll() is not None:
                break
        assert line.startswith("rig: complete"), (line, rig.poll())
        assert rig.poll() is None, "rig did not hold"
        sub = _subscriber(["--timeout", "12"], ros_env)
        sub_out, sub_err = sub.communicate(timeout=BUDGET_S - (time.monotonic() - t0))
        assert sub.returncode == 0, sub_err
        rig.send_signal(signal.SIGINT)
        rig.communicate(timeout=10)
    finally:
        for p in (rig, sub):
            if p is not None and p.poll() is None:
                p.kill()
                p.wait(timeout=5)
    assert rig.returncode == 0
    received = _received(sub_out)
    for topic, lines in received.items():
        assert len(lines) == (1 if topic.endswith("/setup") else 34), topic
    rows = read_csv(run_dir / "results.csv")
    last = received["/virtual_kc/wheel/channels"][-1]["msg"]
    values = dict(zip(last["name"], last["position"]))
    assert values["dY_m"] == float(rows[-1]["dY_mm"]) * 1e-3


def test_virtual_kc_replay_and_export_delegate(tmp_path):
    for cmd, word in (("replay", "usage: virtual-kc replay"), ("export", "usage: virtual-kc export")):
        proc = subprocess.run([sys.executable, "-m", "virtual_kc.cli", cmd, "--help"],
                              capture_output=True, text=True, timeout=60)
        assert proc.returncode == 0 and word in proc.stdout, proc.stdout + proc.stderr
