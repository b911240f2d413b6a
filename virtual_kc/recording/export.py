"""``virtual-kc export RUN.mcap|BAGDIR|RUNDIR [--out DIR] [--force] [--inputs]``

Rebuilds ``results.csv`` and ``summary.json`` from a recording alone, byte for byte as the run
wrote them:

* the rows are the ``virtual_kc/row`` DiagnosticStatus of each ``status`` message: its KeyValues
  are exactly ``virtual_kc.kc.rows.row_of(step)`` (the CSV strings, config units), one per step
  in step order;
* the run metadata is the MCAP metadata record ``virtual_kc/run_meta`` (JSON of
  ``virtual_kc.kc.run_meta.run_meta``);
* ``results.csv`` = ``write_csv(rows)``, ``summary.json`` = ``dump_summary(summary_from_rows(rows,
  meta))``, the functions the run pipeline uses.

An unfinished recording (writer killed) is read as far as it goes. ``--inputs`` also writes the
attachments ``model.yaml`` and ``sequence.yaml`` (the resolved YAML the run used).
Exit codes: 0 done, 2 bad input (no such file, not a virtual_kc recording, files exist).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from ..model.sources import is_corner_name

PROG = "virtual-kc export"

__all__ = ["main", "rows_from_recording", "meta_from_recording", "export"]


class ExportError(ValueError):
    """The recording cannot be exported (the message says why)."""


def build_parser(prog: str = PROG) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=prog, description="Rebuild results.csv and summary.json of a "
                                "run from its MCAP recording alone.")
    p.add_argument("path", metavar="RUN.mcap", help="the .mcap file, its bag directory, or the "
                   "run folder that holds bag/")
    p.add_argument("--out", metavar="DIR", default=".", help="where to write (default: the "
                   "current directory)")
    p.add_argument("--force", action="store_true", help="overwrite existing files")
    p.add_argument("--inputs", action="store_true", help="also write model.yaml (an axle's corner files in corners/) and sequence.yaml")
    return p


def _recording(path) -> Path:
    p = Path(path)
    if not p.exists():
        raise ExportError(f"{path}: no such file or directory")
    if p.is_dir() and (p / "bag").is_dir() and not list(p.glob("*.mcap")):
        return p / "bag"
    return p


def rows_from_recording(path) -> list[dict]:
    """The CSV rows carried by the ``status`` topic, in step order (one per step)."""
    from virtual_kc.sinks.mcap_reader import deserialize, iter_messages
    from virtual_kc.sinks.ros_topics import ROW_STATUS

    rows: dict[int, dict] = {}
    order: list[int] = []
    for m in iter_messages(_recording(path), recover=True):
        if not m.topic.endswith("/status") or m.msgtype != "diagnostic_msgs/msg/DiagnosticArray":
            continue
        for st in deserialize(m.msgtype, m.data).status:
            if st.name != ROW_STATUS:
                continue
            row = {kv.key: kv.value for kv in st.values}
            key = int(row.get("step", len(order)))
            if key not in rows:
                order.append(key)
            rows[key] = row
    return [rows[k] for k in sorted(order)]


def meta_from_recording(path) -> dict | None:
    """The run metadata (``virtual_kc/run_meta``), or None when the recording has none."""
    from virtual_kc.sinks.mcap_reader import read_metadata
    from virtual_kc.sinks.mcap_sink import RUN_META_NAME

    meta = None
    for name, data in read_metadata(_recording(path), recover=True):
        if name == RUN_META_NAME and "json" in data:
            meta = json.loads(data["json"])
    return meta


def export(path, out, *, force: bool = False, inputs: bool = False) -> list[Path]:
    """Write results.csv and summary.json (and with ``inputs`` the YAMLs) into ``out``."""
    from virtual_kc.kc.rows import summary_from_rows, write_csv, write_summary
    from virtual_kc.sinks.mcap_reader import read_attachments

    rec = _recording(path)
    rows = rows_from_recording(rec)
    if not rows:
        raise ExportError(f"{path}: no virtual_kc/row status in the recording: not a virtual_kc "
                          "run, or it ended before its first step")
    meta = meta_from_recording(rec)
    if meta is None:
        raise ExportError(f"{path}: no virtual_kc/run_meta metadata record: cannot rebuild "
                          "summary.json")
    out = Path(out)
    targets = [out / "results.csv", out / "summary.json"]
    attachments = {}
    if inputs:
        attachments = {a.name: a.data for a in read_attachments(rec, recover=True)
                       if a.name in ("model.yaml", "sequence.yaml") or is_corner_name(a.name)}
        targets += [out / n for n in attachments]
    existing = [str(t) for t in targets if t.exists()]
    if existing and not force:
        raise ExportError(f"{', '.join(existing)} exist(s); use --force to overwrite")
    out.mkdir(parents=True, exist_ok=True)
    written = [write_csv(out / "results.csv", rows),
               write_summary(out / "summary.json", summary_from_rows(rows, meta))]
    for name, data in attachments.items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)  # corners/ of an axle
        (out / name).write_bytes(data)
        written.append(out / name)
    return written


def main(argv=None, prog: str = PROG) -> int:
    args = build_parser(prog).parse_args(sys.argv[1:] if argv is None else list(argv))
    try:
        written = export(args.path, args.out, force=args.force, inputs=args.inputs)
    except (ExportError, OSError) as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    for p in written:
        print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
