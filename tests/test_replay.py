"""Tests of ``replay``: a recorded run republished, in separate processes with timeouts.

The recording is made in-process with make_mcap_sink from real solver steps and a 300 ms step
period; ``replay`` runs as a subprocess and examples/bench_subscriber.py (``--jsonl --raw``)
receives what it publishes in another one.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.kc.stream import step_record
from virtual_kc.sinks import ros_messages as rm
from virtual_kc.sinks.mcap_reader import iter_messages
from virtual_kc.sinks.mcap_sink import make_mcap_sink

REPO = Path(__file__).resolve().parents[1]
SUBSCRIBER = REPO / "examples" / "bench_subscriber.py"
N = 6
PERIOD_NS = 300_000_000
BUDGET_S = 25.0


class Seq:
    name = "replay_test"
    file = "replay_test.yaml"
    text = "name: replay_test\n"
    n_steps = N


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    model = load_model("double_wishbone.yaml")
    run_dir = tmp_path_factory.mktemp("replay_run")
    ctx = rm.PublishContext(namespace="/vkc_replay", clock=rm.StepClock(period_ns=PERIOD_NS))
    with rm.use_context(ctx), make_mcap_sink(run_dir, model, Seq()) as sink:
        for i in range(N):
            fy = -600.0 * i
            r = solve(model, LoadCase.at_wheel(model, force_N=(0, fy, 4709)))
            sink.write(step_record(i, f"s/{i:03d}", "s", {"Fy_N": fy}, r))
    return run_dir / "bag"


def _replay(args, env):
    return subprocess.Popen([sys.executable, "-m", "virtual_kc.ros.replay", *args], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _subscriber(args, env):
    return subprocess.Popen([sys.executable, str(SUBSCRIBER), "--jsonl", "--raw", *args], env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _finish(procs, budget):
    """communicate() with every process within ``budget`` seconds; kill what is left."""
    t0 = time.monotonic()
    outs = []
    try:
        for p in procs:
            outs.append(p.communicate(timeout=max(1.0, budget - (time.monotonic() - t0))))
    except subprocess.TimeoutExpired:
        for p in procs:
            if p.poll() is None:
                p.kill()
        report = []
        for p in procs:
            o, e = p.communicate(timeout=5)
            report.append(f"--- {p.args[:4]} rc={p.returncode}\n{o[-3000:]}\n{e[-3000:]}")
        pytest.fail("processes did not finish in time\n" + "\n".join(report))
    return outs


@pytest.mark.ros
def test_replay_publishes_recorded_bytes_in_order_at_rate(recording, ros_env):
    sub = _subscriber(["--namespace", "/vkc_replay", "--timeout", "20"], ros_env)
    rep = _replay([str(recording), "--rate", "2", "--wait-for-subscribers", "1",
                   "--wait-timeout", "15"], ros_env)
    (sub_out, sub_err), (rep_out, rep_err) = _finish([sub, rep], BUDGET_S)
    report = f"subscriber rc={sub.returncode}\n{sub_err}\nreplay rc={rep.returncode}\n{rep_err}"
    assert rep.returncode == 0 and sub.returncode == 0, report

    recorded = {}
    for m in iter_messages(recording):
        recorded.setdefault(m.topic, []).append(bytes(m.data).hex())
    received, arrivals = {}, []
    for line in sub_out.splitlines():
        d = json.loads(line)
        received.setdefault(d["topic"], []).append(d["cdr"])
        if d["topic"].endswith("/status"):
            arrivals.append(d["received_ns"])
    # every topic, every message, byte-identical and in the recorded order. DDS pads a serialized
    # payload to a multiple of 4 bytes (the CDR header's options say by how much), so what a
    # raw subscription hands over is the recorded bytes plus 0-3 padding bytes.
    assert set(received) == set(recorded), report
    for topic, datas in recorded.items():
        got = received.get(topic, [])
        assert len(got) == len(datas), (topic, len(got), len(datas))
        for i, (want, have) in enumerate(zip(datas, got)):
            pad = len(have) // 2 - len(want) // 2
            assert have[:len(want)] == want and 0 <= pad <= 3, (topic, i, pad)
    assert len(recorded["/vkc_replay/status"]) == N

    # recorded span (N-1) * 300 ms = 1.5 s, at --rate 2: 0.75 s (rate 1 would be 1.5 s)
    span = (arrivals[-1] - arrivals[0]) / 1e9
    expected = (N - 1) * PERIOD_NS / 1e9 / 2
    assert expected * 0.8 < span < expected + 0.4, (span, expected)


@pytest.mark.ros
def test_replay_topics_filter_loop_and_sigint(recording, ros_env):
    """--topics publishes only those; --loop starts again; SIGINT ends it with 130."""
    sub = _subscriber(["--namespace", "/vkc_replay", "--timeout", "20", "--count", str(N + 2)],
                      ros_env)
    rep = _replay([str(recording), "--rate", "10", "--loop", "--topics", "/vkc_replay/status",
                   "--wait-for-subscribers", "1", "--wait-timeout", "15"], ros_env)
    try:
        sub_out, sub_err = sub.communicate(timeout=BUDGET_S)
        assert sub.returncode == 0, sub_err
        assert rep.poll() is None, "replay --loop stopped by itself"
        rep.send_signal(signal.SIGINT)
        rep_out, rep_err = rep.communicate(timeout=10)
    finally:
        for p in (sub, rep):
            if p.poll() is None:
                p.kill()
                p.wait(timeout=5)
    assert rep.returncode == 130, rep_err
    topics = {json.loads(line)["topic"] for line in sub_out.splitlines()}
    assert topics == {"/vkc_replay/status"}
    labels = [s["values"][1]["value"] for line in sub_out.splitlines()
              for s in json.loads(line)["msg"]["status"] if s["name"] == "virtual_kc/step"]
    assert labels[:N + 2] == [f"s/{i % N:03d}" for i in range(N + 2)]  # looped back to s/000


def test_replay_renders_rerun_without_ros(recording, tmp_path):
    out = tmp_path / "replay.rrd"
    proc = subprocess.run([sys.executable, "-m", "virtual_kc.ros.replay", str(recording),
                           "--rerun", str(out)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert f"({N} steps)" in proc.stdout
    rerun = Path(sys.executable).with_name("rerun")
    ver = subprocess.run([str(rerun), "rrd", "verify", str(out)], capture_output=True, text=True,
                         timeout=60)
    assert ver.returncode == 0, ver.stdout + ver.stderr
    from virtual_kc.sinks.rerun_sink import read_rrd_points

    pts = read_rrd_points(out, "suspension/true/wheel_centre")
    assert sorted(pts) == list(range(N))


def test_replay_bad_input(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "virtual_kc.ros.replay", str(tmp_path / "nope")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "no such file" in proc.stderr
