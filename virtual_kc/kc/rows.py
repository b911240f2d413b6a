"""The rows of ``results.csv`` and the ``summary.json`` built from them.

One row per step, every value an exact string: floats are written with ``repr`` (the shortest
text that reads back to the same float), so ``float(row[k])`` gives back the solver's number and
nothing is lost. Columns carry their unit in the header (``dToe_deg``, ``UAFc.Fx_N``, ...).

Everything downstream is a pure function of the rows and of the run metadata (:func:`run_meta`,
JSON): :func:`write_csv` writes ``results.csv``, :func:`summary_from_rows` builds the summary
(gradients, solver statistics) and :func:`dump_summary` serialises it. A log that carries the row
strings (e.g. the MCAP status topic) and the metadata can therefore rebuild ``results.csv`` and
``summary.json`` byte for byte::

    rows = [row_of(step) for step in steps]           # while running
    write_csv("results.csv", rows)                    # later, from the rows only
    text = dump_summary(summary_from_rows(rows, meta))

Column order: ``step, label, phase, direction, load_at``, the inputs (sequence order), the wheel
channels ``dX_mm dY_mm dZ_mm dCamber_deg dSWA_deg dToe_deg dTrack_mm dWheelbase_mm``, the other
channels (spring rod forces and deformations, ``pad_force_N``, ``rack_force_N``), every bushing's
reaction on its side A in its local frame (``<bushing>.Fx_N .. .Mz_Nmm``), the solver statistics
``converged iterations substeps residual_N residual_Nmm solve_ms equilibrium_error load_fraction
message``, and, when the run has them, the 36 wheel-centre compliance entries
``C_<row>_per_<col>`` (rows ``dX_mm dY_mm dZ_mm rx_deg ry_deg rz_deg``, columns ``Fx_N Fy_N Fz_N
Mx_Nmm My_Nmm Mz_Nmm``, see :mod:`virtual_kc.kc.compliance`).
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from pathlib import Path

from .gradients import fit_all

FORMAT = "virtual_kc.summary/1"
WHEEL_COLUMNS = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg", "dTrack_mm", "dWheelbase_mm")
SOLVER_COLUMNS = ("converged", "iterations", "substeps", "residual_N", "residual_Nmm", "solve_ms",
                  "equilibrium_error", "load_fraction", "message")
COMPLIANCE_ROWS = ("dX_mm", "dY_mm", "dZ_mm", "rx_deg", "ry_deg", "rz_deg")
COMPLIANCE_COLS = ("Fx_N", "Fy_N", "Fz_N", "Mx_Nmm", "My_Nmm", "Mz_Nmm")
COMPLIANCE_COLUMNS = tuple(f"C_{r}_per_{c}" for r in COMPLIANCE_ROWS for c in COMPLIANCE_COLS)
BUSHING_COMPONENTS = ("Fx_N", "Fy_N", "Fz_N", "Mx_Nmm", "My_Nmm", "Mz_Nmm")


def fmt(v) -> str:
    """Exact text of a number: ``repr`` of the float. A non-finite value (a compliance entry of a
    failed step, say) is an empty cell: nothing non-finite is ever written or recorded."""
    v = float(v)
    return repr(v) if math.isfinite(v) else ""


def parse(s: str) -> float:
    """The number of a cell; an empty cell (no value) reads as NaN."""
    return float(s) if s != "" else math.nan


def row_of(step) -> dict:
    """The CSV row of one :class:`~virtual_kc.kc.stream.StepRecord`, as strings (see module doc)."""
    extra = getattr(step, "extra", None) or {}
    row = {"step": str(int(step.index)), "label": str(step.label), "phase": str(step.phase),
           "direction": str(extra.get("direction", "")), "load_at": str(extra.get("load_at", ""))}
    for k, v in step.inputs.items():
        row[k] = fmt(v)
    ch = step.channels
    for k in WHEEL_COLUMNS:
        row[k] = fmt(ch.get(k, math.nan))
    for k, v in ch.items():
        if k not in row:
            row[k] = fmt(v)
    for name, b in step.bushings.items():
        vals = list(b.force_local_N) + list(b.moment_local_Nmm)
        for comp, v in zip(BUSHING_COMPONENTS, vals):
            row[f"{name}.{comp}"] = fmt(v)
    row["converged"] = "true" if step.converged else "false"
    row["iterations"] = str(int(step.iterations))
    row["substeps"] = str(int(step.substeps))
    row["residual_N"] = fmt(step.residual_N)
    row["residual_Nmm"] = fmt(step.residual_Nmm)
    row["solve_ms"] = fmt(step.solve_ms)
    row["equilibrium_error"] = fmt(step.equilibrium_error)
    row["load_fraction"] = fmt(step.load_fraction)
    row["message"] = str(step.message)
    C = step.compliance_6x6
    if C is not None:
        for i, r in enumerate(COMPLIANCE_ROWS):
            for j, c in enumerate(COMPLIANCE_COLS):
                row[f"C_{r}_per_{c}"] = fmt(C[i][j])
    return row


# ------------------------------------------------------------------------------------------------
# CSV
# ------------------------------------------------------------------------------------------------
class CsvRowWriter:
    """Writes rows to a text stream: the header from the first row, then one line per row.

    Every row must have the first row's columns (a missing value is written empty; an extra
    column is an error, it would not fit the header).
    """

    def __init__(self, stream):
        self.stream = stream
        self.columns = None
        self._w = None

    def write(self, row: dict) -> None:
        if self.columns is None:
            self.columns = list(row)
            self._w = csv.DictWriter(self.stream, fieldnames=self.columns, lineterminator="\n", restval="",
                                     extrasaction="raise")
            self._w.writeheader()
        extra = [k for k in row if k not in self._w.fieldnames]
        if extra:
            raise ValueError(f"row {row.get('step')} has columns the header does not: {', '.join(extra[:5])}")
        buf = io.StringIO()  # one write() per row: a reader of the partial file never sees half a row
        csv.DictWriter(buf, fieldnames=self.columns, lineterminator="\n", restval="").writerow(row)
        self.stream.write(buf.getvalue())


def csv_text(rows) -> str:
    buf = io.StringIO()
    w = CsvRowWriter(buf)
    for r in rows:
        w.write(r)
    return buf.getvalue()


def write_csv(path, rows) -> Path:
    """Write ``results.csv`` from rows (atomically: a temporary name, then renamed)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".partial")
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        f.write(csv_text(rows))
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def read_csv(path) -> list:
    """Rows of a ``results.csv`` as dicts of strings (the inverse of :func:`write_csv`)."""
    with open(path, encoding="utf-8", newline="") as f:
        return [dict(r) for r in csv.DictReader(f)]


# ------------------------------------------------------------------------------------------------
# Summary
# ------------------------------------------------------------------------------------------------
def _clean(o):
    """JSON-safe: NaN and infinities become None, tuples lists."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {str(k): _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    return o


def summary_from_rows(rows, meta: dict) -> dict:
    """The run summary: a pure function of the CSV rows and the run metadata (:func:`run_meta`).

    Holds the sequence and model identification from ``meta``, the run status, step counts, the
    per-step solver statistics (converged, iterations, substeps, residuals, solve wall time) and
    every gradient the sequence reports, with its unit, fit window, R² and number of points.
    """
    rows = list(rows)
    n = len(rows)
    conv = [r for r in rows if r.get("converged") == "true"]
    failed = [r for r in rows if r.get("converged") != "true"]
    planned = meta.get("planned_steps")
    on_failure = meta.get("on_failure", "stop")
    if failed and on_failure == "stop" and rows[-1].get("converged") != "true":
        status = "stopped at a failed step"
    elif planned is not None and n < planned:
        status = "interrupted"
    elif failed:
        status = "complete with failed steps"
    else:
        status = "complete"
    per_step = [{"step": int(r["step"]), "label": r["label"], "converged": r.get("converged") == "true",
                 "iterations": int(r["iterations"]), "substeps": int(r["substeps"]),
                 "residual_N": float(r["residual_N"]), "residual_Nmm": float(r["residual_Nmm"]),
                 "solve_ms": float(r["solve_ms"])} for r in rows]
    ms = [p["solve_ms"] for p in per_step]
    solver = {
        "per_step": per_step,
        "total_solve_ms": math.fsum(ms) if ms else 0.0,
        "max_solve_ms": max(ms) if ms else None,
        "max_iterations": max((p["iterations"] for p in per_step), default=None),
        "max_residual_N": max((p["residual_N"] for p in per_step if p["converged"]), default=None),
        "max_residual_Nmm": max((p["residual_Nmm"] for p in per_step if p["converged"]), default=None),
    }
    expect = (meta.get("sequence") or {}).get("expect", "convergence")
    summary = {
        "format": FORMAT,
        "sequence": meta.get("sequence"),
        "model": meta.get("model"),
        "run": meta.get("run"),
        "notes": list(meta.get("notes", [])),
        "status": status,
        "expectation_met": (not failed) if expect == "convergence" else bool(failed),
        "steps": {
            "planned": planned, "solved": n, "converged": len(conv), "failed": len(failed),
            "all_converged": n > 0 and not failed and (planned is None or n == planned),
            "failures": [{"step": int(r["step"]), "label": r["label"], "message": r.get("message", ""),
                          "load_fraction": float(r["load_fraction"]) if r.get("load_fraction") else None}
                         for r in failed],
        },
        "solver": solver,
        "gradients": fit_all(meta.get("gradients", []), rows),
    }
    return _clean(summary)


def dump_summary(d: dict) -> str:
    """``summary.json`` text: JSON, sorted keys, indent 2, one trailing newline."""
    return json.dumps(_clean(d), sort_keys=True, indent=2, allow_nan=False) + "\n"


def write_summary(path, d: dict) -> Path:
    """Write ``summary.json`` atomically (temporary name, then renamed)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(dump_summary(d), encoding="utf-8")
    os.replace(tmp, path)
    return path


def run_meta(model, sequence, *, run_dir=None, on_failure="stop", started=None, notes=(), options=None) -> dict:
    """The run metadata (JSON-ready) that, with the rows, determines ``summary.json``.

    Fixed when the run starts, so a recorder can store it next to the rows. ``model`` is the
    base model (before sequence parameters), ``sequence`` a loaded Sequence.
    """
    from .. import __version__
    from .gradients import resolve
    side = model.side_sign
    phases = []
    for ph in sequence.phases:
        phases.append({"name": ph.name, "swept": list(ph.swept_inputs), "for_each": [n for n, _ in ph.for_each],
                       "explicit": not ph.sweeps, "up_down": ph.up_down, "from_rest": ph.from_rest,
                       "description": ph.description})
    meta = {
        "sequence": {"name": sequence.name, "file": sequence.file, "description": sequence.description,
                     "expect": sequence.expect, "inputs": list(sequence.inputs), "phases": phases,
                     "base": {n: sequence.base_value(n) for n in sequence.inputs},
                     "parameters": {p.name: {"kind": p.kind, **{k: (list(v) if isinstance(v, tuple) else v)
                                                               for k, v in p.options.items()}}
                                    for p in sequence.parameters.values()}},
        "model": {"name": model.name, "file": model.file, "side": model.side, "side_sign": side,
                  "n_unknowns": int(model.n_unknowns)},
        "run": {"dir": str(run_dir) if run_dir is not None else None, "started": started,
                "on_failure": on_failure, "virtual_kc": __version__, "solver_options": options or {}},
        "planned_steps": sequence.n_steps,
        "on_failure": on_failure,
        "gradients": [resolve(r, sequence, side) for r in sequence.reports],
        "notes": list(notes),
    }
    return _clean(meta)


__all__ = ["row_of", "fmt", "parse", "CsvRowWriter", "csv_text", "write_csv", "read_csv", "summary_from_rows",
           "dump_summary", "write_summary", "run_meta", "WHEEL_COLUMNS", "SOLVER_COLUMNS", "COMPLIANCE_COLUMNS"]
