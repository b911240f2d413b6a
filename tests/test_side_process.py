"""virtual_kc.sinks.side_process: sinks and render calls in a child process give the same files as
in this process, errors come back here, and a parent that dies loses nothing already written."""
from __future__ import annotations

import hashlib
import json
import os
import pickle
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from virtual_kc.report.plots import PlotData, write_plots
from virtual_kc.report.drawing import geometry_scene, magnification, render_geometry_png
from virtual_kc.kc.rows import row_of
from virtual_kc.kc.run_meta import run_meta
from virtual_kc.kc.runner import iter_steps, resolve_model
from virtual_kc.kc.sequence_file import load_sequence
from virtual_kc.sinks.csv_sink import CsvSink
from virtual_kc.sinks.side_process import SideProcess, SideProcessError
from subprocesses import kill_after_progress

HELPERS = Path(__file__).parent / "helpers"


@pytest.fixture(scope="module")
def lateral():
    seq = load_sequence("lateral.yaml")
    model = resolve_model(None, seq)
    return model, seq, list(iter_steps(model, seq))


@pytest.fixture
def helpers_on_path(monkeypatch):
    """The side process finds the test sinks (it inherits this environment)."""
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(
        [str(HELPERS)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))


def _sha(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_remote_csv_sink_writes_the_same_file(tmp_path, lateral):
    _, _, steps = lateral
    with CsvSink(tmp_path / "here.csv") as sink:
        for s in steps:
            sink.write(s)
    with SideProcess(("virtual_kc.sinks.csv_sink",)) as side:
        remote = side.sink("virtual_kc.sinks.csv_sink:CsvSink", path=tmp_path / "there.csv",
                           result_attributes=("rows_written",))
        with remote:
            for s in steps:
                remote.write(s)
        assert remote.rows_written == len(steps) == 34
    assert (tmp_path / "there.csv").read_bytes() == (tmp_path / "here.csv").read_bytes()
    assert side.peak_rss_kb > 0  # reported when it exits


def _csv_here_and_sends(tmp_path, steps, monkeypatch) -> list:
    """``here.csv`` written in this process; the list that every request sent from now on goes to."""
    import virtual_kc.sinks.side_process as sp

    with CsvSink(tmp_path / "here.csv") as sink:
        for s in steps:
            sink.write(s)
    sent = []
    send = sp._send
    monkeypatch.setattr(sp, "_send", lambda f, msg: (sent.append(msg), send(f, msg))[1])
    return sent


def test_two_sinks_of_one_side_process_get_each_step_sent_once(tmp_path, lateral, monkeypatch):
    """The second sink of a child that gets the step the first just got is told to write the one
    the child has: the step crosses the pipe once, and both files are the same as here; a step
    that is a different object (even if equal) is sent again."""
    _, _, steps = lateral
    sent = _csv_here_and_sends(tmp_path, steps, monkeypatch)
    with SideProcess(("virtual_kc.sinks.csv_sink",)) as side:
        a = side.sink("virtual_kc.sinks.csv_sink:CsvSink", path=tmp_path / "a.csv")
        b = side.sink("virtual_kc.sinks.csv_sink:CsvSink", path=tmp_path / "b.csv")
        with a, b:
            for s in steps:
                a.write(s)
                b.write(s)
            copy = pickle.loads(pickle.dumps(steps[-1]))  # equal, but another object
            b.write(copy)
    kinds = [m[0] for m in sent]
    assert kinds.count("write") == len(steps) + 1 and kinds.count("write_last") == len(steps)
    here = (tmp_path / "here.csv").read_bytes()
    assert (tmp_path / "a.csv").read_bytes() == here
    lines = (tmp_path / "b.csv").read_bytes().splitlines(keepends=True)
    assert b"".join(lines[:-1]) == here and lines[-1] == lines[-2]


def test_a_sink_with_row_gets_the_row_made_here_with_the_step(tmp_path, lateral, monkeypatch):
    """``with_row``: the CSV row this process made for a step (the run's CSV sink writes first)
    goes with the step, its keys once; the child's ``row_of`` gives that row instead of formatting
    the floats again. A row marked here shows it came from here; a step whose row was not made
    here is formatted there, so the files are still the same as one written here."""
    import virtual_kc.kc.rows as rows
    from virtual_kc.kc.rows import remember_row

    # the row remembered below ("made here") is this test's only: undone when it ends
    monkeypatch.setattr(rows, "_LAST_ROW", rows._LAST_ROW)
    _, _, steps = lateral
    sent = _csv_here_and_sends(tmp_path, steps, monkeypatch)
    with SideProcess(("virtual_kc.sinks.csv_sink",)) as side:
        with side.sink("virtual_kc.sinks.csv_sink:CsvSink", path=tmp_path / "a.csv", with_row=True) as a:
            for k, s in enumerate(steps):
                if k % 2:  # made here (every other step; the rest go without a row)
                    row_of(s)
                a.write(s)
        with side.sink("virtual_kc.sinks.csv_sink:CsvSink", path=tmp_path / "b.csv", with_row=True) as b:
            row = row_of(steps[0])
            remember_row(steps[0], {**row, "label": "made here"})
            b.write(steps[0])
    writes = [m for m in sent if m[0] == "write"]
    with_rows = [m for m in writes if len(m) > 4]
    assert len(with_rows) == len(steps) // 2 + 1
    assert [m[4] is not None for m in with_rows] == [True] + [False] * (len(steps) // 2 - 1) + [False]
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "here.csv").read_bytes()
    assert "made here" in (tmp_path / "b.csv").read_text().splitlines()[1]


def _unbatched(sent) -> list:
    """The requests of the sends recorded by ``_csv_here_and_sends``, a batch's one by one."""
    out = []
    for m in sent:
        out += m[2] if m[0] == "batch" else [m]
    return out


def test_a_lazy_sinks_writes_go_together_and_in_order_with_the_others(tmp_path, lateral, monkeypatch):
    """``lazy=True`` (the Rerun file): its writes wait here and go with the next request of any
    sink of the child, or 16 together; a sink that is not lazy gets each write sent at once,
    after the lazy ones before it. The files are those written here, and the child takes every
    request in the order it was made."""
    from virtual_kc.sinks.side_process import SideProcess as SP

    _, _, steps = lateral  # 34 steps
    sent = _csv_here_and_sends(tmp_path, steps, monkeypatch)
    with SideProcess(("virtual_kc.sinks.csv_sink",)) as side:
        lazy = side.sink("virtual_kc.sinks.csv_sink:CsvSink", path=tmp_path / "lazy.csv", lazy=True)
        with lazy:
            for s in steps:
                lazy.write(s)
        n_alone = len(sent)
        eager = side.sink("virtual_kc.sinks.csv_sink:CsvSink", path=tmp_path / "eager.csv")
        lazy2 = side.sink("virtual_kc.sinks.csv_sink:CsvSink", path=tmp_path / "lazy2.csv", lazy=True)
        with lazy2, eager:
            for s in steps:
                lazy2.write(s)  # waits...
                eager.write(s)  # ...and goes with this one
    here = (tmp_path / "here.csv").read_bytes()
    for name in ("lazy.csv", "lazy2.csv", "eager.csv"):
        assert (tmp_path / name).read_bytes() == here, name
    # alone: 34 writes in at most 34 / 16 + 2 sends (a batch also goes after 20 ms), with the
    # sink's "new" and "enter", and its "exit"
    writes_alone = [m for m in _unbatched(sent[:n_alone]) if m[0] == "write"]
    assert len(writes_alone) == len(steps)
    assert sum(1 for m in sent[:n_alone] if m[0] in ("write", "batch")) <= len(steps) // SP.BATCH_REQUESTS + 3
    # beside an eager sink: one send a step, the lazy write inside it, first
    later = sent[n_alone:]
    per_step = [m for m in later if m[0] == "batch" and any(r[0] == "write_last" for r in m[2])]
    assert len(per_step) == len(steps)
    assert all([r[0] for r in m[2]] == ["write", "write_last"] for m in per_step)
    ids = [r[1] for r in _unbatched(sent)]
    assert ids == sorted(ids)  # every request in the order it was made


def test_a_lazy_write_left_waiting_goes_when_checked(tmp_path, lateral):
    """A lazy write with nothing after it goes at the next ``check()`` once BATCH_S old (every
    write checks first): a run whose steps come slowly still draws each one soon."""
    _, _, steps = lateral
    path = tmp_path / "slow.csv"
    with SideProcess(("virtual_kc.sinks.csv_sink",)) as side:
        with side.sink("virtual_kc.sinks.csv_sink:CsvSink", path=path, lazy=True) as sink:
            sink.write(steps[0])
            partial = Path(str(path) + ".partial")
            deadline = time.monotonic() + 20
            while time.monotonic() < deadline:
                side.check()
                if partial.exists() and len(partial.read_text().splitlines()) == 2:
                    break  # the header and the step
                time.sleep(0.01)
            else:
                pytest.fail("the lazy write was never sent")


def test_a_lazy_sinks_error_is_raised_here_too(tmp_path, lateral, helpers_on_path):
    _, _, steps = lateral
    out = tmp_path / "labels.jsonl"
    with SideProcess(("sinks_for_tests",)) as side:
        sink = side.sink("sinks_for_tests:FailingSink", path=out, fail_at=3, lazy=True)
        with pytest.raises(SideProcessError, match="ValueError: no room for step 3"):
            with sink:
                for s in steps[:5]:
                    sink.write(s)
                deadline = time.monotonic() + 20
                while time.monotonic() < deadline:
                    sink._side.check()
                    time.sleep(0.01)
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert [d["index"] for d in lines[:-1]] == [0, 1, 2]


def test_an_error_in_the_side_process_is_raised_here(tmp_path, lateral, helpers_on_path):
    _, _, steps = lateral
    out = tmp_path / "labels.jsonl"
    with SideProcess(("sinks_for_tests",)) as side:
        sink = side.sink("sinks_for_tests:FailingSink", path=out, fail_at=3)
        with pytest.raises(SideProcessError, match="ValueError: no room for step 3"):
            with sink:
                for s in steps[:5]:
                    sink.write(s)
                deadline = time.monotonic() + 20
                while time.monotonic() < deadline:  # raised by the next request (check() is the
                    sink._side.check()              # first thing every write does)
                    time.sleep(0.01)
        with pytest.raises(SideProcessError, match="KeyError: 'x'"):
            side.submit("sinks_for_tests:boom", "x").result()
        assert side.submit("os.path:join", "a", "b").result() == os.path.join("a", "b")  # still serves
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert [d["index"] for d in lines[:-1]] == [0, 1, 2]  # no more steps after the failed one
    # closed with the parent's exception (an unknown type arrives as a RuntimeError)
    assert lines[-1] == {"closed": "RuntimeError"}


def test_plots_and_drawing_rendered_there_are_byte_identical(tmp_path, lateral):
    model, seq, steps = lateral
    meta = run_meta(model, seq, run_dir=str(tmp_path), on_failure="stop", started="now", notes=[])
    data = PlotData(meta)
    for s in steps:
        data.add({k: str(v) for k, v in row_of(s).items()})
    here = write_plots(data, meta, tmp_path / "here")
    peak = steps[len(steps) // 2]
    scene = geometry_scene(model, peak, magnification(model, peak))
    png_here = render_geometry_png(scene, "title")
    with SideProcess(("virtual_kc.report.run_report",)) as side:
        plots = side.submit("virtual_kc.report.run_report:write_plots", data, meta, tmp_path / "there")
        drawing = side.submit("virtual_kc.report.run_report:render_geometry_png", scene, "title")
        there = plots.result()
        png_there = drawing.result()
    assert len(here) == len(there) >= 1
    assert [Path(p).name for p in here] == [Path(p).name for p in there]
    assert [_sha(p) for p in here] == [_sha(p) for p in there]
    assert png_there == png_here


def test_parent_killed_side_process_closes_its_sinks_and_exits(tmp_path, lateral, helpers_on_path):
    _, _, steps = lateral
    (tmp_path / "steps.pickle").write_bytes(pickle.dumps(steps[:10]))
    out = tmp_path / "labels.jsonl"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(HELPERS), str(Path(__file__).parent)]
                                        + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    parent = subprocess.Popen([sys.executable, str(HELPERS / "side_process_parent.py"),
                               str(tmp_path / "steps.pickle"), str(out)],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    first = parent.stdout.readline()
    assert first.startswith("PID "), first + parent.stderr.read()
    child = int(first.split()[1])
    assert kill_after_progress(parent, "WROTE", 10, timeout_s=60) == 10
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        if _zombie(child):
            break
        time.sleep(0.05)
    else:
        os.kill(child, signal.SIGKILL)
        pytest.fail("the side process outlived its parent by 10 s")
    lines = [json.loads(x) for x in out.read_text().splitlines()]
    assert [d["index"] for d in lines[:-1]] == list(range(10))  # every step it was given
    assert lines[-1] == {"closed": "ParentProcessEnded"}  # closed as interrupted, saying why


def _zombie(pid) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"
    except OSError:
        return False


def _same(a, b):
    """Bit for bit: arrays of the same dtype, shape and bytes; dataclasses field by field."""
    import dataclasses

    import numpy as np
    if isinstance(a, np.ndarray):
        return (isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape
                and a.tobytes() == b.tobytes())
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(_same(getattr(a, f.name), getattr(b, f.name))
                                          for f in dataclasses.fields(a))
    if isinstance(a, dict):
        return type(b) is dict and list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and (a == b or (a != a and b != b))


@pytest.mark.parametrize("sequence", ["lateral.yaml", "roll.yaml"])
def test_a_pickled_step_comes_back_bit_for_bit(sequence):
    """What the side process gets (a StepRecord is pickled as one float buffer plus its
    structure): every field, every element state and hardpoint, the same bits; the arrays
    writable, as the solver's; a failed step (NaN compliance) too."""
    import dataclasses

    import numpy as np
    seq = load_sequence(sequence)
    model = resolve_model(None, seq)
    steps = list(iter_steps(model, seq))[:6]
    bad = dataclasses.replace(steps[1], converged=False, compliance_6x6=np.full_like(steps[1].compliance_6x6,
                                                                                    np.nan))
    for step in steps + [bad]:
        back = pickle.loads(pickle.dumps(step, protocol=pickle.HIGHEST_PROTOCOL))
        assert _same(step, back)
        assert back.bushings and back.hardpoints_mm and back.wheels
        assert all(b.force_local_N.flags.writeable for b in back.bushings.values())
    assert row_of(back) == row_of(bad)


def test_packed_steps_come_back_bit_for_bit_with_their_layout_sent_once():
    """What a side process gets since the StepPacker: a step's layout once (again only when it
    changes: a single corner's steps, then an axle's, then the single corner's again), then its
    arrays and floats as buffers: every field, element state and hardpoint comes back with the
    same bits and types, arrays writable; a failed step (NaN compliance, a non-float channel,
    an element state of another shape) too; a step without its layout is refused."""
    import dataclasses

    import numpy as np

    from virtual_kc.kc.stream import StepPacker, StepUnpacker

    runs = []
    for name in ("lateral.yaml", "roll.yaml"):
        seq = load_sequence(name)
        runs.append(list(iter_steps(resolve_model(None, seq), seq))[:4])
    single, axle = runs
    bad = dataclasses.replace(single[1], converged=False,
                              compliance_6x6=np.full_like(single[1].compliance_6x6, np.nan),
                              channels={**single[1].channels, "odd": np.float64(1.5), "count": 3})
    first = next(iter(single[2].bushings.values()))
    odd_state = dataclasses.replace(first, force_local_N=np.zeros(4))
    odd = dataclasses.replace(single[2], bushings={**single[2].bushings, first.name: odd_state})
    packer, unpacker = StepPacker(), StepUnpacker()
    layouts = []
    for step in single + axle + [bad, odd] + single:
        packed = packer.pack(step)
        message = packer.message(packed)
        layouts.append(message[0] is not None)
        back = unpacker.unpack(pickle.loads(pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL)))
        packer.sent(packed)
        assert _same(step, back)
        assert all(b.force_local_N.flags.writeable for b in back.bushings.values())
        assert all(type(v) is type(step.channels[k]) for k, v in back.channels.items())
    assert layouts == [True, False, False, False, True, False, False, False, True, True, True, False, False, False]
    with pytest.raises(ValueError, match="without its layout"):
        StepUnpacker().unpack(packer.message(packer.pack(single[0])))
