"""The offline run (`virtual-kc run`, kc/run.py) and the umbrella CLI.

Physics: the paper's ten load cases through the CLI reproduce Tables 6 and 7 (nRMSE per channel
= RMSE / RMS of the reference: <= 2 % against Simscape, Table 7; <= 5 % against the paper's own
model, Table 6). Plumbing: the run folder and its files, never overwriting, exit codes 0/1/2/130/143,
one-line errors, files that stay valid when the run is interrupted, summary.json rebuilt from the
rows alone.
"""
from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from paper_data import CHANNELS, LOAD_CASES, TABLE6, TABLE7
from virtual_kc.cli import main
from virtual_kc.kc.rows import dump_summary, read_csv, summary_from_rows
from virtual_kc.apps.run import OutputExistsError, Progress, RunTerminated, run_sequence
from virtual_kc.kc.sequence_file import load_sequence, sequence_from_text

REPO = Path(__file__).resolve().parents[1]


def nrmse(a, ref):
    return np.sqrt(((a - ref) ** 2).mean(axis=0)) / np.sqrt((ref ** 2).mean(axis=0))


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """The paper's load cases through the CLI, with every sink (CSV, MCAP bag, Rerun, report)."""
    out = tmp_path_factory.mktemp("cli") / "paper"
    rc = main(["run", "--sequence", "paper_load_cases", "--out", str(out)])
    return rc, out


def test_paper_load_cases_reproduce_tables_6_and_7(paper_run, capsys):
    rc, out = paper_run
    assert rc == 0
    rows = read_csv(out / "results.csv")
    assert [r["label"].split("_")[0] for r in rows] == [f"N{i}" for i in range(1, 11)]
    got = np.array([[float(r[c]) for c in CHANNELS] for r in rows])
    e7, e6 = nrmse(got, TABLE7), nrmse(got, TABLE6)
    msg = "nRMSE % vs Table 7: " + " ".join(f"{c} {100 * v:.2f}" for c, v in zip(CHANNELS, e7)) + \
          " | vs Table 6: " + " ".join(f"{c} {100 * v:.2f}" for c, v in zip(CHANNELS, e6))
    print(msg)
    assert np.all(e7 <= 0.02), msg
    assert np.all(e6 <= 0.05), msg


def test_paper_sequence_applies_the_paper_loads(paper_run):
    """The YAML transcription against tests/paper_data.py (typed in separately)."""
    rows = read_csv(paper_run[1] / "results.csv")
    for r, (n, case) in zip(rows, sorted(LOAD_CASES.items())):
        fx, fy, fz, mx, my, mz, point, rack = case
        assert [float(r[k]) for k in ("Fx_N", "Fy_N", "Fz_N", "My_Nm", "Mz_Nm", "rack_mm")] == \
            [fx, fy, fz, my, mz, rack], n
        assert mx == 0
        want = "contact_patch" if tuple(point) == (0, 750, 0) else "[" + ", ".join(f"{v:g}" for v in point) + "]"
        assert r["load_at"] == want


def test_run_folder_holds_every_file(paper_run):
    out = paper_run[1]
    for name in ("results.csv", "summary.json", "report.html", "model.yaml", "sequence.yaml", "run.rrd",
                 "bag/bag_0.mcap", "bag/metadata.yaml"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert not list(out.glob("*.partial")) and not list(out.glob("*.tmp"))
    assert list((out / "plots").glob("*.png"))
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "complete" and s["steps"]["all_converged"] and s["expectation_met"]
    assert s["sequence"]["name"] == "paper_load_cases" and s["model"]["name"] == "paper_double_wishbone_linear"
    assert len(s["solver"]["per_step"]) == 10 and all(p["converged"] for p in s["solver"]["per_step"])
    assert "virtual_kc run copy of" in (out / "model.yaml").read_text().splitlines()[0]
    assert "1004.544" in (out / "sequence.yaml").read_text()


def test_report_is_one_self_contained_page(paper_run):
    page = (paper_run[1] / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and page.rstrip().endswith("</html>")
    assert not re.search(r"""(src|href)\s*=\s*['"](?!data:)""", page)  # nothing loaded from elsewhere
    assert page.count("data:image/png;base64,") >= 2  # the plots and the 3D drawing
    assert "Geometry at the peak load" in page and "paper_double_wishbone_linear" in page
    assert "UAFc" in page and "N8_cornering_braking" in page


def test_export_rebuilds_the_run_from_its_recording(paper_run, tmp_path):
    out = paper_run[1]
    assert main(["export", str(out), "--out", str(tmp_path)]) == 0
    assert (tmp_path / "results.csv").read_bytes() == (out / "results.csv").read_bytes()
    assert (tmp_path / "summary.json").read_bytes() == (out / "summary.json").read_bytes()


def test_summary_is_rebuilt_from_the_rows_and_meta(tmp_path):
    seq = load_sequence("lateral")
    out = run_sequence(seq, out_dir=tmp_path / "r", mcap=False, rerun=None, plots=False)
    assert out.exit_code == 0 and out.ok and out.solved == out.planned == seq.n_steps
    text = (tmp_path / "r" / "summary.json").read_text()
    meta = json.loads(json.dumps(out.meta))
    assert dump_summary(summary_from_rows(read_csv(tmp_path / "r" / "results.csv"), meta)) == text
    g = out.summary["gradients"]["lateral_steer_deg_per_kN"]
    assert g["unit"] == "deg/kN" and g["window"]["half_width"] == 1000.0 and g["r2"] > 0.999


def test_default_run_folder_is_new_every_time(tmp_path):
    seq = load_sequence("steer").thinned(2)
    a = run_sequence(seq, runs_root=tmp_path, mcap=False, rerun=None, plots=False)
    b = run_sequence(seq, runs_root=tmp_path, mcap=False, rerun=None, plots=False)
    assert a.run_dir != b.run_dir
    assert re.fullmatch(r"steer-\d{8}-\d{6}(-\d+)?", a.run_dir.name), a.run_dir.name
    assert a.run_dir.parent == tmp_path == b.run_dir.parent


def test_never_overwrites_unless_forced(tmp_path, capsys):
    out = tmp_path / "r"
    args = ["run", "--sequence", "aligning_torque", "--out", str(out), "--no-mcap", "--no-rerun", "--no-plots"]
    assert main(args) == 0
    (out / "my_notes.txt").write_text("keep me")
    before = (out / "results.csv").read_bytes()
    capsys.readouterr()
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("virtual-kc: error: ") and "exists" in err
    assert (out / "results.csv").read_bytes() == before
    assert main(args + ["--force"]) == 0
    assert (out / "my_notes.txt").read_text() == "keep me"
    with pytest.raises(OutputExistsError):
        run_sequence("aligning_torque", out_dir=out, mcap=False, rerun=None, plots=False)


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["run", "--sequence", "no_such_sequence", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("virtual-kc: error: ") and "Traceback" not in err
    assert "no such test sequence" in err and not (tmp_path / "x").exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nphases:\n  - name: a\n    sweep: {Fy_N: {from: 0, to: 1, steps: 0}}\n")
    assert main(["run", "--sequence", str(bad), "--out", str(tmp_path / "y")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{bad}:4: phases[0].sweep.Fy_N.steps: found the step count 0" in err
    assert main(["run", "--sequence", str(bad), "--out", str(tmp_path / "y"), "--debug"]) == 2
    assert "Traceback" in capsys.readouterr().err


def test_overload_exits_1_with_a_clear_failure_report(tmp_path, capsys):
    out = tmp_path / "over"
    assert main(["run", "--sequence", "overload", "--out", str(out), "--no-mcap", "--no-rerun", "--no-plots"]) == 1
    text = capsys.readouterr().out
    assert "FAILED step 18 overload/up/018" in text and "did not converge" in text
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "stopped at a failed step" and s["expectation_met"] and not s["steps"]["all_converged"]
    f = s["steps"]["failures"][0]
    assert f["label"] == "overload/up/018" and 0 < f["load_fraction"] < 1
    rows = read_csv(out / "results.csv")
    assert len(rows) == 19 and rows[-1]["converged"] == "false" and rows[-2]["converged"] == "true"


def test_on_failure_continue(tmp_path):
    seq = sequence_from_text("""
name: t
base: {Fz_N: 4709}
phases:
  - {name: big, sweep: {Fy_N: {from: -1000, to: -60000, steps: 2}}}
  - {name: after, steps: [{Fy_N: -2000}]}
""")
    out = run_sequence(seq, out_dir=tmp_path / "c", on_failure="continue", mcap=False, rerun=None, plots=False)
    assert out.exit_code == 1 and out.solved == 3 and out.converged == 2 and out.failed == ["big/up/001"]
    assert out.summary["status"] == "complete with failed steps"


class _Boom:
    """A sink that interrupts the run at its third step, like Ctrl-C would."""

    def __init__(self, exc):
        self.exc, self.n, self.closed = exc, 0, False

    def __enter__(self):
        return self

    def __exit__(self, *a):
        self.closed = True

    def write(self, step):
        self.n += 1
        if self.n == 3:
            raise self.exc


@pytest.mark.parametrize("side", [False, True], ids=["here", "side_process"])
@pytest.mark.parametrize("exc", [KeyboardInterrupt, RunTerminated])
def test_interrupted_run_closes_every_file(tmp_path, exc, side):
    boom = _Boom(exc())
    out = tmp_path / "i"
    with pytest.raises(exc):
        run_sequence("lateral", out_dir=out, extra_sinks=[boom], mcap=True, rerun="file", plots=False,
                      side_processes=side)
    assert boom.closed
    rows = read_csv(out / "results.csv")
    assert len(rows) == 3 and not (out / "results.csv.partial").exists()
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["steps"]["solved"] == 3 and s["steps"]["planned"] == 34
    assert (out / "bag" / "metadata.yaml").is_file() and (out / "run.rrd").stat().st_size > 0


def test_outcome_timeline_has_every_phase_in_order(tmp_path):
    from virtual_kc.apps.run import TIMELINE

    out = run_sequence("bounce", out_dir=tmp_path / "t", mcap=False, rerun=None, plots=False, progress=False)
    assert list(out.timeline) == list(TIMELINE)
    values = list(out.timeline.values())
    assert values == sorted(values) and values[-1] - values[0] < 120


def test_side_process_gives_the_same_run_folder(tmp_path, monkeypatch):
    """run_sequence(side_processes=True) (the rig, virtual-kc run): the Rerun file, the PNGs and
    (with no ROS publish context: virtual-kc run) the MCAP recording come from a child process;
    the rows, gradients, every PNG and the recording are the same as without it."""
    import hashlib

    import virtual_kc.apps.run as run_module
    remote = []  # the MCAP sinks built in the side process
    build = run_module._remote_mcap_sink
    monkeypatch.setattr(run_module, "_remote_mcap_sink", lambda *a: remote.append(build(*a)) or remote[-1])
    monkeypatch.setattr(run_module, "REMOTE_MCAP_MIN_STEPS", 1)  # a long run's placement, on 34 steps
    runs = {}
    for side in (False, True):
        out = tmp_path / str(side)
        runs[side] = (out, run_sequence("lateral", out_dir=out, mcap=True, rerun="file", progress=False,
                                        side_processes=side))
    assert [type(r).__name__ for r in remote] == ["RemoteSink"]  # the second run's, there
    (a, ra), (b, rb) = runs[False], runs[True]
    assert ra.ok and rb.ok
    strip = lambda rows: [{k: v for k, v in r.items() if k != "solve_ms"} for r in rows]  # noqa: E731
    assert strip(read_csv(a / "results.csv")) == strip(read_csv(b / "results.csv"))
    assert ra.summary["gradients"] == rb.summary["gradients"]
    assert not [n for n in rb.notes if "failed" in n]
    pngs = sorted(p.name for p in (a / "plots").glob("*.png"))
    assert pngs and pngs == sorted(p.name for p in (b / "plots").glob("*.png"))
    for name in pngs:
        assert hashlib.sha256((a / "plots" / name).read_bytes()).digest() == \
            hashlib.sha256((b / "plots" / name).read_bytes()).digest(), name
    drawing = lambda d: (d / "report.html").read_text().split("data:image/png;base64,")[1].split('"')[0]  # noqa: E731
    assert drawing(a) == drawing(b)  # the embedded 3D drawing
    assert (b / "run.rrd").stat().st_size > 0.5 * (a / "run.rrd").stat().st_size
    _assert_same_recording(a / "bag", b / "bag")


def _assert_same_recording(a, b):
    """Two recordings of the same run: the same messages (topics, types, QoS, order, spacing in
    time; the same poses and channels bit for bit, the same status rows but for solve_ms), the
    same attachments and metadata (but for the wall-clock times)."""
    from virtual_kc.sinks.mcap_reader import deserialize, iter_messages, read_attachments, read_metadata

    ma, mb = list(iter_messages(a)), list(iter_messages(b))
    assert [(m.topic, m.msgtype, m.qos) for m in ma] == [(m.topic, m.msgtype, m.qos) for m in mb]
    assert [m.log_time_ns - ma[0].log_time_ns for m in ma] == [m.log_time_ns - mb[0].log_time_ns for m in mb]
    n_pose = 0
    for x, y in zip(ma, mb):
        if x.topic.endswith("/wheel/pose"):
            px, py = deserialize(x.msgtype, x.data).pose, deserialize(y.msgtype, y.data).pose
            assert (px.position, px.orientation) == (py.position, py.orientation)
            n_pose += 1
        elif x.topic.endswith("/wheel/channels"):
            jx, jy = deserialize(x.msgtype, x.data), deserialize(y.msgtype, y.data)
            assert (list(jx.name), list(jx.position)) == (list(jy.name), list(jy.position))
        elif x.topic.endswith("/status"):
            kv = lambda m: [(s.name, s.level, [(v.key, v.value) for v in s.values if v.key != "solve_ms"])  # noqa: E731
                            for s in deserialize(m.msgtype, m.data).status]
            assert kv(x) == kv(y)
    assert n_pose > 10
    assert [(r.name, r.media_type, r.data) for r in read_attachments(a)] == \
        [(r.name, r.media_type, r.data) for r in read_attachments(b)]
    clock = ("recording_start_ns", "recording_start", "recording_end_ns")

    def meta(p):
        out = []
        for name, d in read_metadata(p):
            if name == "virtual_kc/run_meta":  # the run's folder and start time are its own
                m = json.loads(d["json"])
                m["run"] = {k: v for k, v in m["run"].items() if k not in ("dir", "started")}
                d = {"json": m}
            if name != "rosbag2":
                out.append((name, {k: v for k, v in d.items() if k not in clock}))
        return out
    assert meta(a) == meta(b)


def _wait_for_lines(p, partial, n, timeout_s=60.0):
    """Wait until the running ``p`` has written ``n`` lines to ``partial`` (its results.csv.partial)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout_s:
        if partial.exists() and partial.read_text().count("\n") >= n:
            break
        if p.poll() is not None:
            break
        time.sleep(0.05)
    assert p.poll() is None, "the run ended first: " + p.stderr.read()


def _spawn(args, cwd):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.Popen([sys.executable, "-m", "virtual_kc.cli", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signals_give_exit_codes_and_valid_files(tmp_path, sig, code):
    out = tmp_path / "s"
    p = _spawn(["run", "--sequence", "sensitivity", "--out", str(out), "--no-plots"], tmp_path)
    partial = out / "results.csv.partial"
    try:
        _wait_for_lines(p, partial, 4)
        p.send_signal(sig)
        stdout, stderr = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
    assert p.returncode == code, stderr
    assert stderr.count("\n") == 1 and stderr.startswith("virtual-kc: error: ") and "Traceback" not in stderr
    with open(out / "results.csv", newline="") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    assert 3 <= len(body) < 270 and all(len(r) == len(header) for r in body)
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["steps"]["solved"] == len(body)
    assert (out / "bag" / "metadata.yaml").is_file()
    # the bag (recorded in the side process: the sequence has over 200 steps) holds the very
    # steps of the CSV, and says how the run ended
    from virtual_kc.sinks.mcap_reader import iter_messages, read_metadata
    poses = [m for m in iter_messages(out / "bag") if m.topic == "/virtual_kc/wheel/pose"]
    assert len(poses) == len(body)
    run = dict(read_metadata(out / "bag"))["virtual_kc/run"]
    assert run["steps_written"] == str(len(body)) and run["outcome"] in ("KeyboardInterrupt", "RunTerminated")


@pytest.mark.slow
def test_sigkill_of_a_long_run_leaves_a_finished_bag_of_the_csv_steps(tmp_path):
    """A long ``virtual-kc run`` (200 steps or more) records its bag in the side process: when the
    main process is killed outright, the side process still records every step it was sent and
    finishes the file, which then holds the steps of ``results.csv.partial``: all of them, or
    all but the last when the kill came after that step's CSV row was written and before the
    step was sent (the main process writes the row first)."""
    from virtual_kc.sinks.mcap_reader import deserialize, is_finished, iter_messages, read_metadata
    from benchmarks.long_run import write_sequence
    seq = write_sequence(tmp_path, 3000)  # the long-run benchmark's lateral sweep
    out = tmp_path / "k"
    p = _spawn(["run", "--sequence", str(seq), "--out", str(out), "--no-plots"], tmp_path)  # Rerun: a side process
    partial = out / "results.csv.partial"
    try:
        _wait_for_lines(p, partial, 301)  # the header and 300 rows (a kill at once leaves 300, asserted below)
        p.kill()
        p.wait(timeout=10)
    finally:
        if p.poll() is None:
            p.kill()
    metadata = out / "bag" / "metadata.yaml"
    deadline = time.monotonic() + 30
    while not metadata.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert metadata.is_file(), "the side process did not finish the bag"
    mcap = next((out / "bag").glob("*.mcap"))
    assert is_finished(mcap)
    with open(partial, newline="") as f:
        rows = list(csv.reader(f))[1:]
    poses = [m for m in iter_messages(out / "bag") if m.topic == "/virtual_kc/wheel/pose"]
    assert 300 <= len(rows) < 3000 and len(rows) - len(poses) in (0, 1)
    run = dict(read_metadata(out / "bag"))["virtual_kc/run"]
    assert run["steps_written"] == str(len(poses))
    assert run["outcome"] == "ParentProcessEnded"  # not a Ctrl-C: the run's process was killed
    # the bag's steps are the CSV's first ones: its row statuses carry their labels
    labels = [deserialize(m.msgtype, m.data).status[1].message
              for m in iter_messages(out / "bag", ["/virtual_kc/status"])]
    assert labels == [r[1] for r in rows[:len(poses)]]




def test_progress_bar_only_when_asked(tmp_path):
    import io
    buf = io.StringIO()
    bar = Progress(4, True, buf)
    steps = list(__import__("virtual_kc.kc.runner", fromlist=["iter_steps"]).iter_steps(
        None, load_sequence("steer").thinned(2)))
    for s in steps:
        bar.update(s)
    bar.close()
    assert "[" in buf.getvalue() and "steer/up/001" in buf.getvalue()
    quiet = io.StringIO()
    Progress(4, False, quiet).update(steps[0])
    assert quiet.getvalue() == ""


def test_no_progress_output_when_stderr_is_not_a_terminal(tmp_path, capfd):
    assert main(["run", "--sequence", "steer", "--out", str(tmp_path / "q"), "--no-mcap", "--no-rerun",
                 "--no-plots"]) == 0
    captured = capfd.readouterr()
    assert captured.err == "" and "steer on paper_double_wishbone_linear: 50/50 steps converged" in captured.out
    assert "toe_per_rack_deg_per_mm = " in captured.out


def test_validate(tmp_path, capsys):
    assert main(["validate", "lateral", "double_wishbone.yaml", "sensitivity"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("OK: sequence lateral") and "34 steps" in lines[0]
    assert lines[1].startswith("OK: model paper_double_wishbone_linear")
    assert lines[2].startswith("OK: sequence sensitivity") and "270 steps" in lines[2]
    bad = tmp_path / "bad_model.yaml"
    bad.write_text("name: x\nunits: {length: m, force: N, angle: deg}\n")
    assert main(["validate", str(bad), "--kind", "model"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("virtual-kc: error: ") and str(bad) in err


def test_no_command_prints_help_and_exits_2(capsys):
    assert main([]) == 2
    assert "run" in capsys.readouterr().err


def test_only_the_executable_freezes_its_start_up_objects(tmp_path):
    """``freeze_start_up_objects`` (the ``virtual-kc`` and ``rig`` executables, whose process
    ends with the run) moves what exists out of the collector's passes; ``main(argv)`` called
    from Python (this test, a notebook) leaves the caller's objects alone."""
    import gc

    before = gc.get_freeze_count()  # Python 3.12 starts with a few hundred
    assert main(["run", "--sequence", "lateral", "--out", str(tmp_path / "r"), "--no-mcap", "--no-rerun",
                 "--no-plots", "--progress", "off"]) == 0
    assert gc.get_freeze_count() == before
    code = ("import gc; from virtual_kc.apps.run import freeze_start_up_objects; "
            "b = gc.get_freeze_count(); freeze_start_up_objects(); assert gc.get_freeze_count() > b + 10000")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)
