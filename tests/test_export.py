"""Tests of ``virtual-kc export``: results.csv and summary.json rebuilt from the MCAP alone.

``test_export_of_a_real_run_is_byte_identical`` runs the bundled ``lateral`` sequence through the
run pipeline (``run_sequence``) and compares the exported files with the ones the run wrote.
``test_export_pipeline_functions`` does the same with the pipeline's parts (iter_steps, CsvSink,
McapSink, summary_from_rows), and also after the writer was killed.
"""
from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

from subprocesses import kill_after_progress
from virtual_kc.kc.rows import read_csv, summary_from_rows, write_summary
from virtual_kc.kc.run_meta import run_meta
from virtual_kc.kc.runner import iter_steps, resolve_model
from virtual_kc.kc.sequence_file import load_sequence
from virtual_kc.recording.export import main as export_main
from virtual_kc.sinks.csv_sink import CsvSink
from virtual_kc.sinks.mcap_sink import make_mcap_sink


def _run_parts(run_dir: Path, sequence: str = "lateral"):
    """What the run pipeline does, from its parts: CSV + MCAP sinks, then summary.json."""
    seq = load_sequence(sequence)
    model = resolve_model(None, seq)
    meta = run_meta(model, seq, run_dir=run_dir, started="2026-01-01T00:00:00+00:00")
    rows = []
    with CsvSink(run_dir / "results.csv") as csv_sink, \
            make_mcap_sink(run_dir, model, seq, meta=meta) as mcap_sink:
        for step in iter_steps(model, seq):
            csv_sink.write(step)
            mcap_sink.write(step)
            rows.append(step)
    write_summary(run_dir / "summary.json", summary_from_rows(read_csv(run_dir / "results.csv"), meta))
    return rows


def test_export_pipeline_functions(tmp_path, capsys):
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    steps = _run_parts(run_dir)
    out = tmp_path / "exported"
    assert export_main([str(run_dir / "bag"), "--out", str(out), "--inputs"]) == 0
    for name in ("results.csv", "summary.json"):
        assert (out / name).read_bytes() == (run_dir / name).read_bytes(), name
    assert len(read_csv(out / "results.csv")) == len(steps) == 34
    assert (out / "sequence.yaml").read_text() == load_sequence("lateral").text
    # the .mcap file itself and the run folder work too; existing files need --force
    assert export_main([str(run_dir / "bag" / "bag_0.mcap"), "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert export_main([str(run_dir), "--out", str(out), "--force"]) == 0
    assert (out / "summary.json").read_bytes() == (run_dir / "summary.json").read_bytes()


def test_export_errors(tmp_path, capsys):
    assert export_main([str(tmp_path / "missing.mcap"), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "no such file" in err


KILLED_RUN = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from virtual_kc.kc.run_meta import run_meta
    from virtual_kc.kc.runner import iter_steps, resolve_model
    from virtual_kc.kc.sequence_file import load_sequence
    from virtual_kc.sinks.csv_sink import CsvSink
    from virtual_kc.sinks.mcap_sink import make_mcap_sink
    run_dir = Path(sys.argv[1])
    seq = load_sequence("lateral")
    model = resolve_model(None, seq)
    meta = run_meta(model, seq, run_dir=run_dir, started="x")
    csv_sink = CsvSink(run_dir / "results.csv"); csv_sink.open()
    sink = make_mcap_sink(run_dir, model, seq, meta=meta); sink.open()
    for step in iter_steps(model, seq):
        csv_sink.write(step); sink.write(step)
        print("STEP", step.index, flush=True)
        time.sleep(0.05)
""")


def test_export_after_sigkill_matches_the_partial_csv(tmp_path):
    """A killed run: the export has exactly the first rows of results.csv.partial (complete
    rows), all but those of the last RUN_FLUSH_S."""
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", KILLED_RUN, str(run_dir)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    last = kill_after_progress(proc, "STEP", 5, 25)
    assert last >= 5, proc.stderr.read()
    out = tmp_path / "exported"
    assert export_main([str(run_dir / "bag"), "--out", str(out)]) == 0
    exported = read_csv(out / "results.csv")
    partial = read_csv(run_dir / "results.csv.partial")
    # the recorder closes its chunk every RUN_FLUSH_S (the steps here are 0.05 s apart): what a
    # SIGKILL loses is the steps of the open chunk, and the one the CSV may hold and it not yet
    from virtual_kc.sinks.mcap_sink import RUN_FLUSH_S
    lost = int(RUN_FLUSH_S / 0.05) + 2
    assert len(exported) >= last + 1 - lost
    assert exported == partial[:len(exported)] and len(partial) - len(exported) <= lost


def test_export_of_a_real_run_is_byte_identical(tmp_path):
    from virtual_kc.apps.run import run_sequence

    run_dir = tmp_path / "run"
    run_sequence(load_sequence("lateral"), out_dir=run_dir, rerun=None, progress=False)
    bag = run_dir / "bag"
    assert bag.is_dir(), sorted(p.name for p in run_dir.iterdir())
    out = tmp_path / "exported"
    proc = subprocess.run([sys.executable, "-m", "virtual_kc.cli", "export", str(bag), "--out",
                           str(out)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    for name in ("results.csv", "summary.json"):
        assert (out / name).read_bytes() == (run_dir / name).read_bytes(), name


def test_export_of_a_run_with_validity_warnings_is_byte_identical(tmp_path):
    """A step outside the model's validity (900 mm of rebound): its warnings column and the
    summary's warning count come back from the recording byte for byte."""
    from virtual_kc.apps.run import run_sequence

    seq = tmp_path / "rebound.yaml"
    seq.write_text(textwrap.dedent("""\
        name: rebound
        model: double_wishbone.yaml
        base: {wheel_travel_mm: 0}
        phases:
          - name: travel
            steps: [{label: design}, {label: rebound_900, wheel_travel_mm: -900}]
        """), encoding="utf-8")
    run_dir = tmp_path / "run"
    out = run_sequence(str(seq), out_dir=run_dir, rerun=None, progress=False, plots=False)
    assert out.exit_code == 0 and out.summary["warnings"]["steps"] == 1
    assert [bool(r["warnings"]) for r in read_csv(run_dir / "results.csv")] == [False, True]
    exported = tmp_path / "exported"
    assert export_main([str(run_dir / "bag"), "--out", str(exported)]) == 0
    for name in ("results.csv", "summary.json"):
        assert (exported / name).read_bytes() == (run_dir / name).read_bytes(), name


def test_csv_rows_are_what_the_csv_module_writes():
    """The row writer's own join (rows that need no quotes) against csv.DictWriter, on rows of
    random fields with commas, quotes, line breaks, blanks and empty fields."""
    import csv
    import io
    import random

    from virtual_kc.kc.rows import CsvRowWriter
    rnd = random.Random(17)
    pieces = ["a", ",", '"', "\n", "\r", " ", "", "1.5", "-0.25", "x\ty", "\\"]
    for _ in range(2000):
        ncol = rnd.randint(1, 4)
        rows = [{f"c{j}": "".join(rnd.choice(pieces) for _ in range(rnd.randint(0, 3))) for j in range(ncol)}
                for _ in range(3)]
        ours, theirs = io.StringIO(), io.StringIO()
        w = CsvRowWriter(ours)
        ref = csv.DictWriter(theirs, fieldnames=list(rows[0]), lineterminator="\n")
        ref.writeheader()
        for r in rows:
            w.write(r)
            ref.writerow(r)
        assert ours.getvalue() == theirs.getvalue(), rows
