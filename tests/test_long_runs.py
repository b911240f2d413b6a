"""Long runs (issue #8): flat memory in the run pipeline, and a slow subscriber on the rig.

* The summary and the plots are built from the rows as they stream by (``SummaryBuilder``,
  ``PerStep``, ``PlotData``): the same summary.json bytes as the list-of-rows functions, nothing
  per row kept but a few numbers.
* A subscriber that reads slowly (50 ms per step) from the ROS rig, in another process, gets every
  step, in order, and the rig finishes; the rig's peak RSS is about the same as with a fast
  subscriber: the per-step topics are reliable, transient local, keep-last with a depth of the
  run's number of steps, so the publisher holds the run once (memory bounded by the run length),
  whatever the subscriber does, and nothing is dropped while the subscriber catches up.

Nothing here is timed (the rig's time budget only guards against a hang).
"""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from virtual_kc.report import run_report as report_mod
from virtual_kc.kc.rows import PerStep, SummaryBuilder, dump_summary, iter_csv, read_csv, row_of, summary_from_rows, write_summary
from virtual_kc.kc.run_meta import run_meta
from virtual_kc.kc.runner import iter_steps, resolve_model
from virtual_kc.kc.sequence_file import load_sequence, sequence_from_text

REPO = Path(__file__).resolve().parents[1]


def _long_lateral(n_steps: int) -> str:
    return textwrap.dedent(f"""\
        name: lateral_{n_steps}
        model: double_wishbone.yaml
        reports: [lateral_steer, lateral_camber, lateral_compliance]
        base: {{Fz_N: 4709}}
        phases:
          - name: static
            steps: [{{label: static}}]
          - name: lateral
            load_at: contact_patch
            sweep: {{Fy_N: {{from: -4000, to: 4000, steps: {n_steps // 2}}}}}
            up_down: true
        """)


def _reference_dump(d) -> str:
    """What dump_summary wrote before it was streamed: one json.dumps of plain lists and dicts."""
    d = json.loads(json.dumps(d, default=list, allow_nan=True))

    def clean(o):
        if isinstance(o, float):
            return o if math.isfinite(o) else None
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items()}
        if isinstance(o, list):
            return [clean(v) for v in o]
        return o

    return json.dumps(clean(d), sort_keys=True, indent=2, allow_nan=False) + "\n"


@pytest.mark.parametrize("name", ["lateral", "bounce", "sensitivity", "paper_load_cases", "overload"])
def test_streamed_summary_is_byte_identical(tmp_path, name):
    seq = load_sequence(name)
    if name == "sensitivity":
        seq = seq.thinned(3)
    model = resolve_model(None, seq)
    rows = [row_of(s) for s in iter_steps(model, seq, on_failure="continue")]
    meta = json.loads(json.dumps(run_meta(model, seq, run_dir="x", started="2026-01-01T00:00:00+00:00")))
    b = SummaryBuilder(meta)
    for r in rows:
        b.add(r)
    streamed = b.summary()
    assert isinstance(streamed["solver"]["per_step"], PerStep)
    listed = summary_from_rows(iter(rows), meta)  # any iterable; per_step a plain list here
    assert isinstance(listed["solver"]["per_step"], list)
    assert streamed == listed  # PerStep compares equal to the list of its dicts
    text = dump_summary(listed)
    assert dump_summary(streamed) == text == _reference_dump(listed)
    write_summary(tmp_path / "s.json", streamed)
    assert (tmp_path / "s.json").read_text() == text
    assert json.loads(text) == json.loads(json.dumps(listed))
    # for every prefix too (interrupted runs, stopped at a failure)
    for cut in (0, 1, len(rows) // 2):
        assert dump_summary(summary_from_rows(rows[:cut], meta)) == _reference_dump(summary_from_rows(rows[:cut], meta))


def test_per_step_statistics_are_compact_and_exact():
    p = PerStep()
    items = [{"step": i, "label": f"ph/é{i}", "converged": i % 3 != 0, "iterations": i, "substeps": 1,
              "residual_N": 1e-7 * i, "residual_Nmm": None if i == 2 else 0.1 + i, "solve_ms": 0.25 * i}
             for i in range(5)]
    for it in items:
        p.append(it)
    assert len(p) == 5 and p[2] == items[2] and p[-1] == items[-1] and p[1:3] == items[1:3]
    assert list(p) == items and p == items and p.tolist() == items
    # the template JSON of an item is json.dumps' own
    for it, text in zip(items, p.json_items("      ")):
        want = "      " + json.dumps(it, sort_keys=True, indent=2).replace("\n", "\n      ")
        assert text == want
    with pytest.raises(IndexError):
        p[5]


def test_long_run_report_sink_keeps_no_rows(tmp_path):
    """The run's close reads results.csv once, streaming; plots come from compact float arrays."""
    from virtual_kc.apps.run import run_sequence

    seq = sequence_from_text(_long_lateral(400), "lateral_400.yaml")
    out = run_sequence(seq, out_dir=tmp_path / "r", mcap=False, rerun=None, progress=False)
    assert out.exit_code == 0 and out.solved == 400
    text = (tmp_path / "r" / "summary.json").read_text()
    assert dump_summary(summary_from_rows(read_csv(tmp_path / "r" / "results.csv"), out.meta)) == text
    assert len(out.summary["solver"]["per_step"]) == 400
    data = report_mod.PlotData.from_rows(iter_csv(tmp_path / "r" / "results.csv"), out.meta)
    assert data.n == 400
    nbytes = sum(a.itemsize * len(a) for a in data._cols.values())
    assert nbytes <= 400 * 8 * (len(data.names) + 1)  # floats only: a few numbers per step
    # every gradient drawn on its channel's panel: one figure of the channels and one of the geometry
    # metrics (issue 14), no separate gradient figures
    plots = sorted(p.name for p in (tmp_path / "r" / "plots").glob("*.png"))
    assert plots == ["lateral_Fy_N.png", "lateral_Fy_N_geometry.png"]
    page = (tmp_path / "r" / "report.html").read_text()
    assert "deflections magnified x" in page and "Geometry at the peak load" in page


def test_magnification_makes_the_deflection_visible():
    seq = load_sequence("lateral")
    model = resolve_model(None, seq)
    steps = list(iter_steps(model, seq))
    peak = steps[1]  # Fy -4 kN
    f = report_mod.magnification(model, peak)
    assert f >= 2 and str(f).rstrip("0").rstrip(".")[0] in "125"
    png = report_mod.draw_geometry_png(model, peak, "t", exaggerate=f)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert report_mod.magnification(model, None) == 1.0


# ------------------------------------------------------------------------------------------------
# A slow subscriber on the rig, cross-process
# ------------------------------------------------------------------------------------------------
SLOW_SUBSCRIBER = textwrap.dedent("""
    import sys, time
    import rclpy
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState

    ns, n, sleep_s, out_path, timeout_s = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4], float(sys.argv[5])
    # what the README tells a test bench to use: reliable, transient local, keep all
    qos = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     history=HistoryPolicy.KEEP_ALL, depth=1)
    rclpy.init()
    node = rclpy.create_node("vkc_slow_subscriber")
    got = {"status": [], "channels": []}
    out = open(out_path, "w")

    def on_status(msg):
        st = {s.name: {kv.key: kv.value for kv in s.values} for s in msg.status}
        step = st["virtual_kc/step"]
        got["status"].append(int(step["index"]))
        out.write(f"S {step['index']} {step['label']} {step['progress']}\\n")
        out.flush()
        time.sleep(sleep_s)  # a slow reader: a bench writing to a database, say

    def on_channels(msg):
        got["channels"].append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)

    node.create_subscription(DiagnosticArray, ns + "/status", on_status, qos)
    node.create_subscription(JointState, ns + "/wheel/channels", on_channels, qos)
    print("READY", file=sys.stderr, flush=True)
    deadline = time.monotonic() + timeout_s
    while (len(got["status"]) < n or len(got["channels"]) < n) and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    out.write(f"DONE {len(got['status'])} {len(got['channels'])}\\n")
    st = got["channels"]
    out.write(f"CHANNELS_IN_ORDER {int(st == sorted(st) and len(set(st)) == len(st))}\\n")
    out.close()
    node.destroy_node()
    rclpy.try_shutdown()
    sys.exit(0 if len(got["status"]) >= n and len(got["channels"]) >= n else 1)
""")


def _run_rig(args, env, tmp_path, tag, budget_s):
    """The rig in a subprocess; returns (returncode, stdout, stderr, peak RSS in MB) of that process."""
    so = open(tmp_path / f"{tag}.out", "w+")
    se = open(tmp_path / f"{tag}.err", "w+")
    p = subprocess.Popen([sys.executable, "-m", "virtual_kc.ros.rig", *args], env=env, stdin=subprocess.DEVNULL,
                         stdout=so, stderr=se)
    deadline = time.monotonic() + budget_s
    status = ru = None
    while time.monotonic() < deadline:
        pid, status, ru = os.wait4(p.pid, os.WNOHANG)
        if pid == p.pid:
            break
        time.sleep(0.05)
    else:
        p.kill()
        pid, status, ru = os.wait4(p.pid, 0)
        so.seek(0)
        se.seek(0)
        pytest.fail(f"the rig did not finish within {budget_s} s (a hang guard, not a timing check)\n"
                    f"{so.read()[-2000:]}\n{se.read()[-3000:]}")
    p.returncode = os.waitstatus_to_exitcode(status)  # reaped here: Popen must not wait again
    so.seek(0)
    se.seek(0)
    return p.returncode, so.read(), se.read(), ru.ru_maxrss / 1024.0


def _slow_exchange(tmp_path, ros_env, n_steps, sleep_s, tag):
    seq_file = tmp_path / f"lateral_{n_steps}.yaml"
    seq_file.write_text(_long_lateral(n_steps))
    run_dir = tmp_path / f"run_{tag}"
    received = tmp_path / f"{tag}.received"
    sub_timeout = 60.0 + n_steps * sleep_s
    sub = subprocess.Popen([sys.executable, "-c", SLOW_SUBSCRIBER, "/virtual_kc", str(n_steps), str(sleep_s),
                            str(received), str(sub_timeout)], env=ros_env, stdin=subprocess.DEVNULL,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        assert sub.stderr.readline().strip() == "READY"
        rc, out, err, rss = _run_rig(["--sequence", str(seq_file), "--out", str(run_dir), "--no-rerun",
                                      "--wait-for-subscribers", "1"], ros_env, tmp_path, tag, budget_s=120.0)
        assert rc == 0, f"rig rc={rc}\n{out}\n{err}"
        sub_err = sub.communicate(timeout=sub_timeout + 10)[1]
    finally:
        if sub.poll() is None:
            sub.kill()
            sub.wait(timeout=5)
    lines = received.read_text().splitlines()
    return sub.returncode, sub_err, lines, rss, run_dir


@pytest.mark.ros
@pytest.mark.slow
def test_slow_subscriber_gets_every_step_and_the_rig_memory_stays_bounded(tmp_path, ros_env):
    n = 200
    # a fast subscriber first: the rig's memory for this run when nobody lags behind
    fast_rc, fast_err, fast_lines, fast_rss, _ = _slow_exchange(tmp_path, ros_env, n, 0.0, "fast")
    assert fast_rc == 0, fast_err + "\n".join(fast_lines[-5:])
    rc, sub_err, lines, rss, run_dir = _slow_exchange(tmp_path, ros_env, n, 0.05, "slow")
    print(f"rig peak RSS: fast subscriber {fast_rss:.0f} MB, slow subscriber (50 ms/step) {rss:.0f} MB")
    assert rc == 0, sub_err + "\n".join(lines[-5:])
    steps = [ln.split() for ln in lines if ln.startswith("S ")]
    # every step, once, in order, the last one saying n/n
    assert [int(s[1]) for s in steps] == list(range(n))
    assert steps[-1][3] == f"{n}/{n}"
    assert f"DONE {n} {n}" in lines and "CHANNELS_IN_ORDER 1" in lines
    rows = read_csv(run_dir / "results.csv")
    assert [r["label"] for r in rows] == [s[2] for s in steps]
    # bounded: a subscriber that lags does not make the rig hold more than the run (which it
    # holds anyway: transient-local history of the run's depth); allow for allocator noise
    assert rss < fast_rss + 60.0, (fast_rss, rss)
