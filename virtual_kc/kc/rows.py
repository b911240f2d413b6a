"""The rows of ``results.csv`` and the ``summary.json`` built from them.

One row per step, every value an exact string: floats are written with ``repr`` (the shortest
text that reads back to the same float), so ``float(row[k])`` gives back the solver's number and
nothing is lost. Columns carry their unit in the header (``dToe_deg``, ``UAFc.Fx_N``, ...).

Everything downstream is a pure function of the rows and of the run metadata (:func:`virtual_kc.kc.run_meta.run_meta`,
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
Mx_Nmm My_Nmm Mz_Nmm``, see :mod:`virtual_kc.analysis.compliance`), and last ``warnings``: the step's
validity warnings joined by ``"; "``, empty when it has none (:mod:`virtual_kc.analysis.validity`).
"""
from __future__ import annotations

import csv
import functools
import io
import json
import math
import os
from array import array
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .gradients import fit_one
from ..analysis.validity import kinds_of_text, warnings_text

FORMAT = "virtual_kc.summary/1"
WHEEL_COLUMNS = ("dX_mm", "dY_mm", "dZ_mm", "dCamber_deg", "dSWA_deg", "dToe_deg", "dTrack_mm", "dWheelbase_mm")
SOLVER_COLUMNS = ("converged", "iterations", "substeps", "residual_N", "residual_Nmm", "solve_ms",
                  "equilibrium_error", "load_fraction", "message")
COMPLIANCE_ROWS = ("dX_mm", "dY_mm", "dZ_mm", "rx_deg", "ry_deg", "rz_deg")
COMPLIANCE_COLS = ("Fx_N", "Fy_N", "Fz_N", "Mx_Nmm", "My_Nmm", "Mz_Nmm")
COMPLIANCE_COLUMNS = tuple(f"C_{r}_per_{c}" for r in COMPLIANCE_ROWS for c in COMPLIANCE_COLS)
BUSHING_COMPONENTS = ("Fx_N", "Fy_N", "Fz_N", "Mx_Nmm", "My_Nmm", "Mz_Nmm")
WARNINGS_COLUMN = "warnings"  # the last column: the step's validity warnings (virtual_kc.analysis.validity)
WARNINGS_LISTED = 10  # summary.json lists the first this many steps with warnings
# Lengths that are infinite where the geometry says so (parallel arms: an instant centre at
# infinity). The step stream carries them as +-virtual_kc.analysis.metrics.MAX_LENGTH_mm (1 km), so every
# sink publishes the step; the files written for people say infinite: an empty cell in
# results.csv, null in summary.json (listed in design_geometry.infinite), "∞" in the report.
INFINITE_CHANNELS = ("fv_swing_arm_mm", "fv_ic_height_mm", "sv_swing_arm_mm", "sv_ic_height_mm",
                     "roll_centre_height_mm", "axle_roll_centre_height_mm")
INFINITE_mm = 1.0e6  # = virtual_kc.analysis.metrics.MAX_LENGTH_mm (not imported: rows stays light)


def is_infinite(name: str, value) -> bool:
    """True when ``value`` of the channel ``name`` stands for an infinite length (see above)."""
    return name.rsplit(".", 1)[-1] in INFINITE_CHANNELS and abs(float(value)) >= INFINITE_mm


@functools.lru_cache(maxsize=16)
def _infinite_columns(keys: tuple) -> tuple:
    return tuple(k for k in keys if k.rsplit(".", 1)[-1] in INFINITE_CHANNELS)


def fmt(v) -> str:
    """Exact text of a number: ``repr`` of the float. A non-finite value (a compliance entry of a
    failed step, say) is an empty cell: nothing non-finite is ever written or recorded."""
    v = float(v)
    return repr(v) if math.isfinite(v) else ""


def parse(s: str) -> float:
    """The number of a cell; an empty cell (no value) reads as NaN."""
    return float(s) if s != "" else math.nan


_LAST_ROW = (None, None)  # (step, row): the row of the step last converted


def row_of(step) -> dict:
    """The CSV row of one :class:`~virtual_kc.kc.stream.StepRecord`, as strings (see module doc).

    Several sinks ask for the row of the same step (CSV, MCAP, ROS); the last step's row is
    remembered and a copy of it returned, so it is formatted once per step."""
    global _LAST_ROW
    row = cached_row(step)
    if row is None:
        row = _row_of(step)
        _LAST_ROW = (step, row)
    return dict(row)


def cached_row(step) -> dict | None:
    """The row :func:`row_of` made last, if it is ``step``'s, else None (not a copy: read only)."""
    last, row = _LAST_ROW
    return row if last is step and row is not None else None


def remember_row(step, row: dict) -> None:
    """Make ``row`` the row :func:`row_of` gives for ``step``: a side process is sent the row its
    parent made for the CSV with the step, and does not format the same ~140 floats again."""
    global _LAST_ROW
    _LAST_ROW = (step, dict(row))


def _fmts(values) -> list:
    """:func:`fmt` of each value (one pass: a row has about 140 numbers)."""
    return [repr(v) if v - v == 0.0 else "" for v in map(float, values)]  # v - v: NaN unless finite


@functools.lru_cache(maxsize=16)
def _bushing_columns(names: tuple) -> tuple:
    return tuple(f"{name}.{comp}" for name in names for comp in BUSHING_COMPONENTS)


@functools.lru_cache(maxsize=16)
def _compliance_columns(prefixes: tuple) -> tuple:
    return tuple(f"{p}C_{r}_per_{c}" for p in prefixes for r in COMPLIANCE_ROWS for c in COMPLIANCE_COLS)


def _row_of(step) -> dict:
    extra = getattr(step, "extra", None) or {}
    row = {"step": str(int(step.index)), "label": str(step.label), "phase": str(step.phase),
           "direction": str(extra.get("direction", "")), "load_at": str(extra.get("load_at", ""))}
    inputs = step.inputs
    row.update(zip(inputs, _fmts(inputs.values())))
    ch = step.channels
    wheels = list(getattr(step, "wheels", None) or ())
    axle = len(wheels) > 1
    if not axle:  # a single corner: the wheel columns first, always (an axle's come per wheel)
        row.update(zip(WHEEL_COLUMNS, _fmts([ch.get(k, math.nan) for k in WHEEL_COLUMNS])))
    rest = [k for k in ch if k not in row]
    row.update(zip(rest, _fmts([ch[k] for k in rest])))
    for k in _infinite_columns(tuple(ch)):
        if abs(ch[k]) >= INFINITE_mm:
            row[k] = ""  # infinite (an instant centre at infinity): no number
    bushings = step.bushings
    vals = []
    for b in bushings.values():
        vals += np.asarray(b.force_local_N, dtype=float).tolist()
        vals += np.asarray(b.moment_local_Nmm, dtype=float).tolist()
    row.update(zip(_bushing_columns(tuple(bushings)), _fmts(vals)))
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
        # each wheel's own 6 x 6 block (an axle's cross terms are in summary.json's axle matrix)
        prefixes = tuple(f"{w}." for w in wheels) if axle else ("",)
        C = np.asarray(C, dtype=float)
        vals = [v for o in range(0, 6 * len(prefixes), 6) for v in C[o:o + 6, o:o + 6].ravel().tolist()]
        row.update(zip(_compliance_columns(prefixes), _fmts(vals)))
    row[WARNINGS_COLUMN] = warnings_text(getattr(step, "warnings", ()))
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
        self._known = None
        self._buf = io.StringIO()
        self._line = None

    def write(self, row: dict) -> None:
        if self.columns is None:
            self.columns = list(row)
            self._known = frozenset(self.columns)
            self._w = csv.DictWriter(self.stream, fieldnames=self.columns, lineterminator="\n", restval="",
                                     extrasaction="raise")
            self._w.writeheader()
            self._line = csv.writer(self._buf, lineterminator="\n")
        if not self._known.issuperset(row):
            extra = [k for k in row if k not in self._known]
            raise ValueError(f"row {row.get('step')} has columns the header does not: {', '.join(extra[:5])}")
        # one write() per row: a reader of the partial file never sees half a row
        values = [row.get(k, "") for k in self.columns]
        line = ",".join(values)
        # what csv.writer writes when no field needs quotes (none holds a comma, a quote or a
        # line break, and the row is not one empty field): the numbers and most labels
        if ('"' in line or "\n" in line or "\r" in line or line.count(",") != len(values) - 1
                or line == ""):
            buf = self._buf
            buf.seek(0)
            buf.truncate()
            self._line.writerow(values)
            line = buf.getvalue()
        else:
            line += "\n"
        self.stream.write(line)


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
def clean_json(o):
    """JSON-safe: NaN and infinities become None, tuples lists."""
    if isinstance(o, float):
        return o if math.isfinite(o) else None
    if isinstance(o, dict):
        return {str(k): clean_json(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [clean_json(v) for v in o]
    return o


PER_STEP_KEYS = ("step", "label", "converged", "iterations", "substeps", "residual_N", "residual_Nmm", "solve_ms")


class PerStep(Sequence):
    """The per-step solver statistics of a run (``summary["solver"]["per_step"]``), compact.

    A read-only sequence of dicts ``{step, label, converged, iterations, substeps, residual_N,
    residual_Nmm, solve_ms}`` (what summary.json lists), stored as typed arrays: about 60 bytes a
    step instead of a dict of strings per row, so a long run's summary stays small. It compares
    equal to the list of those dicts; :meth:`tolist` gives that list; :func:`dump_summary`
    serialises it exactly as it serialises the list.
    """

    __slots__ = ("_step", "_label", "_conv", "_it", "_sub", "_rn", "_rm", "_ms")

    def __init__(self, items=()):
        self._step, self._it, self._sub = array("q"), array("q"), array("q")
        self._rn, self._rm, self._ms = array("d"), array("d"), array("d")
        self._conv = bytearray()
        self._label = []
        for p in items:
            self.append(p)

    def append(self, p: dict) -> None:
        self._step.append(int(p["step"]))
        self._label.append(str(p["label"]))
        self._conv.append(1 if p["converged"] else 0)
        self._it.append(int(p["iterations"]))
        self._sub.append(int(p["substeps"]))
        for a, k in ((self._rn, "residual_N"), (self._rm, "residual_Nmm"), (self._ms, "solve_ms")):
            v = p[k]
            a.append(math.nan if v is None else float(v))

    def add_row(self, r: dict) -> None:
        """Append the statistics of one CSV row (strings)."""
        self._step.append(int(r["step"]))
        self._label.append(r["label"])
        self._conv.append(1 if r.get("converged") == "true" else 0)
        self._it.append(int(r["iterations"]))
        self._sub.append(int(r["substeps"]))
        self._rn.append(parse(r["residual_N"]))
        self._rm.append(parse(r["residual_Nmm"]))
        self._ms.append(parse(r["solve_ms"]))

    def __len__(self):
        return len(self._step)

    def _item(self, i) -> dict:
        return {"step": self._step[i], "label": self._label[i], "converged": bool(self._conv[i]),
                "iterations": self._it[i], "substeps": self._sub[i], "residual_N": _finite(self._rn[i]),
                "residual_Nmm": _finite(self._rm[i]), "solve_ms": _finite(self._ms[i])}

    def __getitem__(self, i):
        if isinstance(i, slice):
            return [self._item(j) for j in range(*i.indices(len(self)))]
        n = len(self)
        if i < 0:
            i += n
        if not 0 <= i < n:
            raise IndexError("per_step index out of range")
        return self._item(i)

    def __iter__(self):
        for i in range(len(self)):
            yield self._item(i)

    def __eq__(self, other):
        if isinstance(other, (PerStep, list, tuple)):
            return len(self) == len(other) and all(a == b for a, b in zip(self, other))
        return NotImplemented

    __hash__ = None

    def __repr__(self):
        return f"PerStep({len(self)} steps)"

    def tolist(self) -> list:
        return list(self)

    # the statistics summary_from_rows derives from the per-step values
    def total_solve_ms(self):
        return math.fsum(self._ms) if len(self) else 0.0

    def max_solve_ms(self):
        return max(self._ms) if len(self) else None

    def max_iterations(self):
        return max(self._it) if len(self) else None

    def max_residual(self, which):
        a = self._rn if which == "N" else self._rm
        return max((a[i] for i in range(len(self)) if self._conv[i]), default=None)

    def json_items(self, indent: str):
        """The JSON text of each item, as ``json.dumps(item, sort_keys=True, indent=2)`` indented by ``indent``."""
        i2 = indent + "  "
        enc = json.encoder.encode_basestring_ascii
        for i in range(len(self)):
            yield (f"{indent}{{\n"
                   f"{i2}\"converged\": {'true' if self._conv[i] else 'false'},\n"
                   f"{i2}\"iterations\": {int.__repr__(self._it[i])},\n"
                   f"{i2}\"label\": {enc(self._label[i])},\n"
                   f"{i2}\"residual_N\": {_json_float(self._rn[i])},\n"
                   f"{i2}\"residual_Nmm\": {_json_float(self._rm[i])},\n"
                   f"{i2}\"solve_ms\": {_json_float(self._ms[i])},\n"
                   f"{i2}\"step\": {int.__repr__(self._step[i])},\n"
                   f"{i2}\"substeps\": {int.__repr__(self._sub[i])}\n"
                   f"{indent}}}")


def _at_fixed(r, fixed) -> bool:
    """The other inputs at their base values (the test the gradient fit applies to its rows)."""
    for n, v in fixed.items():
        if n in r and abs(float(r[n]) - v) > 1e-9 * max(1.0, abs(v)):
            return False
    return True


def _finite(v):
    return v if math.isfinite(v) else None


def _json_float(v) -> str:
    return float.__repr__(v) if math.isfinite(v) else "null"


class SummaryBuilder:
    """:func:`summary_from_rows`, one row at a time: ``add(row)`` for each row, then :meth:`summary`.

    Nothing per row is kept but the compact per-step statistics (:class:`PerStep`), the failed
    steps, and, for each gradient, the few numbers of the rows inside its fit window (as floats):
    memory stays flat on long runs, whatever the number of columns. The result is the same as
    :func:`summary_from_rows` over the same rows (it is how that function is computed).
    """

    def __init__(self, meta: dict):
        self.meta = meta
        self.specs = list(meta.get("gradients", []))
        self.per_step = PerStep()
        self.n = 0
        self.n_conv = 0
        self.failures = []
        self.last_converged = None
        ack = (meta.get("model") or {}).get("ackermann")
        if ack:
            from ..analysis.ackermann import Tracker
            self.ackermann = Tracker(ack)
        else:
            self.ackermann = None
        self.static = meta.get("static_load")  # the static step's dZ per wheel: see virtual_kc.kc.run_meta.static_load_meta
        self.static_row = None
        self.warned = 0  # steps with validity warnings
        self.warning_kinds = {}
        self.warned_steps = []  # the first WARNINGS_LISTED of them
        self._g = []
        for spec in self.specs:
            w = spec["window"]
            keys = [spec["input"], spec["regressor"], spec["channel"], *([spec["times"]] if spec.get("times") else []),
                    *spec["by"], *spec["fixed"]]
            keys = list(dict.fromkeys(keys))
            self._g.append({"spec": spec, "keys": keys, "lo": w["from"], "hi": w["to"],
                            "tol": 1e-9 * max(1.0, abs(w["half_width"])), "present": None, "values": array("d")})

    def add(self, r: dict) -> None:
        self.n += 1
        conv = r.get("converged") == "true"
        self.last_converged = conv
        self.per_step.add_row(r)
        text = r.get(WARNINGS_COLUMN, "")
        if text:
            self.warned += 1
            for k in kinds_of_text(text):
                self.warning_kinds[k] = self.warning_kinds.get(k, 0) + 1
            if len(self.warned_steps) < WARNINGS_LISTED:
                self.warned_steps.append({"step": int(r["step"]), "label": r["label"], "warnings": text})
        if not conv:
            self.failures.append({"step": int(r["step"]), "label": r["label"], "message": r.get("message", ""),
                                  "load_fraction": float(r["load_fraction"]) if r.get("load_fraction") else None})
            return
        self.n_conv += 1
        if self.static is not None and self.static_row is None and _at_base(r, self.static["base"]):
            self.static_row = {"step": int(r["step"]), "label": r["label"],
                               **{w["column"]: parse(r[w["column"]]) for w in self.static["wheels"]
                                  if w["column"] in r}}
        if self.ackermann is not None:
            self.ackermann.add(r)
        for g in self._g:
            spec = g["spec"]
            if spec["channel"] not in r or spec["regressor"] not in r:
                continue
            if not g["lo"] - g["tol"] <= float(r[spec["input"]]) <= g["hi"] + g["tol"]:
                continue
            if not _at_fixed(r, spec["fixed"]):
                continue
            if g["present"] is None:  # the columns of a run are the same in every row
                g["present"] = [k for k in g["keys"] if k in r]
            g["values"].extend(parse(r[k]) if k in r else math.nan for k in g["present"])

    def _window_rows(self, g):
        keys, vals = g["present"] or [], g["values"]
        k = len(keys)
        for i in range(0, len(vals), k) if k else ():
            row = dict(zip(keys, vals[i:i + k]))
            row["converged"] = "true"
            yield row

    def gradients(self) -> dict:
        return {g["spec"]["key"]: fit_one(g["spec"], list(self._window_rows(g))) for g in self._g}

    def summary(self) -> dict:
        meta = self.meta
        n, failed = self.n, self.failures
        planned = meta.get("planned_steps")
        on_failure = meta.get("on_failure", "stop")
        if failed and on_failure == "stop" and self.last_converged is False:
            status = "stopped at a failed step"
        elif planned is not None and n < planned:
            status = "interrupted"
        elif failed:
            status = "complete with failed steps"
        else:
            status = "complete"
        per = self.per_step
        solver = {
            "per_step": per,
            "total_solve_ms": per.total_solve_ms(),
            "max_solve_ms": per.max_solve_ms(),
            "max_iterations": per.max_iterations(),
            "max_residual_N": per.max_residual("N"),
            "max_residual_Nmm": per.max_residual("Nmm"),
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
                "planned": planned, "solved": n, "converged": self.n_conv, "failed": len(failed),
                "all_converged": n > 0 and not failed and (planned is None or n == planned),
                "failures": [dict(f) for f in failed],
            },
            "solver": solver,
            "gradients": self.gradients(),
            **({"ackermann": self.ackermann.result()} if self.ackermann is not None else {}),
            "warnings": {"steps": self.warned, "by_kind": dict(self.warning_kinds),
                         "first_steps": [dict(w) for w in self.warned_steps]},
            **({"static_load": static_load_summary(self.static, self.static_row)} if self.static else {}),
        }
        return clean_json(summary)


def _at_base(r: dict, base: dict) -> bool:
    """True when the row's inputs are all at their base values (the static step)."""
    for k, v in base.items():
        if k not in r:
            return False
        x = parse(r[k])
        if not abs(x - v) <= 1e-9 * max(1.0, abs(v)):
            return False
    return True


def static_load_summary(static: dict, row) -> dict:
    """``summary.json``'s ``static_load``: the load held, its source, the static step's wheel
    travel from design height per wheel, and the warning when one is beyond the limit."""
    loads = static["Fz_N"]
    out = {"Fz_N": dict(loads), "source": static["source"], "limit_mm": static["limit_mm"],
           **({"design_loads_N": dict(static["design_loads_N"])} if "design_loads_N" in static else {}),
           "step": None, "dZ_mm": {}, "warning": None}
    if row is None:
        return out
    out["step"] = row["label"]
    out["dZ_mm"] = {w["name"]: row[w["column"]] for w in static["wheels"] if w["column"] in row}
    far = [(n, dz) for n, dz in out["dZ_mm"].items() if abs(dz) > static["limit_mm"]]
    if far:
        what = ", ".join(f"{n} {abs(dz):.2f} mm in {'bump' if dz > 0 else 'rebound'}" for n, dz in far)
        load = " and ".join(f"{v:.6g} N" if n == "Fz_N" else f"{n} {v:.6g} N" for n, v in loads.items())
        text = f"the static load {load} puts {what}"
        if static["source"] != "design":
            text += f"; `{static['option']}` tests at design height"
        out["warning"] = text
    return out


def static_load_text(summary) -> str:
    """One line on the static load a run held ("" when it holds none): the load and its source."""
    sl = (summary or {}).get("static_load")
    if not sl:
        return ""
    load = ", ".join(f"{n} = {v:.6g} N" for n, v in sl["Fz_N"].items())
    why = {"design": "design: the load the spring preloads hold at zero wheel travel",
           "--set": "set on the command line (--set)", "sequence": "the sequence's base"}[sl["source"]]
    return f"static load {load} ({why})"


def summary_from_rows(rows, meta: dict) -> dict:
    """The run summary: a pure function of the CSV rows and the run metadata (:func:`virtual_kc.kc.run_meta.run_meta`).

    Holds the sequence and model identification from ``meta``, the run status, step counts, the
    per-step solver statistics (converged, iterations, substeps, residuals, solve wall time),
    every gradient the sequence reports, with its unit, fit window, R² and number of points, and
    the validity warnings: ``warnings.steps`` (how many steps have any), ``warnings.by_kind``
    (warnings per kind) and ``warnings.first_steps`` (the first 10 such steps with their text).
    ``rows`` may be any iterable (a generator over a CSV is read once and not kept);
    ``solver.per_step`` is a list here (:class:`SummaryBuilder` keeps it compact).
    """
    b = SummaryBuilder(meta)
    for r in rows:
        b.add(r)
    s = b.summary()
    s["solver"]["per_step"] = s["solver"]["per_step"].tolist()
    return s


def iter_csv(path):
    """The rows of a ``results.csv`` one at a time (dicts of strings), without keeping them."""
    with open(path, encoding="utf-8", newline="") as f:
        yield from csv.DictReader(f)


_PER_STEP_MARK = "\x00virtual_kc:per_step\x00"


def iter_summary_text(d: dict):
    """``summary.json`` text in pieces (their concatenation is :func:`dump_summary`): the per-step
    statistics are written one step at a time, never as one big string."""
    d = clean_json(d)
    per = (d.get("solver") or {}).get("per_step") if isinstance(d, dict) else None
    if per is None or isinstance(per, str):
        yield json.dumps(d, sort_keys=True, indent=2, allow_nan=False) + "\n"
        return
    d = dict(d)
    d["solver"] = dict(d["solver"], per_step=_PER_STEP_MARK)
    text = json.dumps(d, sort_keys=True, indent=2, allow_nan=False) + "\n"
    parts = text.split(json.dumps(_PER_STEP_MARK))
    if len(parts) != 2 or not isinstance(per, (PerStep, list, tuple)):
        d["solver"]["per_step"] = list(per)
        yield json.dumps(d, sort_keys=True, indent=2, allow_nan=False) + "\n"
        return
    head, tail = parts
    yield head
    if not len(per):
        yield "[]"
    else:
        indent = head[head.rindex("\n") + 1:]
        indent = indent[:len(indent) - len(indent.lstrip(" "))]
        inner = indent + "  "
        if isinstance(per, PerStep):
            items = per.json_items(inner)
        else:  # any list: each item exactly as json.dumps nests it
            items = (inner + json.dumps(p, sort_keys=True, indent=2, allow_nan=False).replace("\n", "\n" + inner)
                     for p in per)
        yield "[\n"
        first = True
        for item in items:
            yield item if first else ",\n" + item
            first = False
        yield "\n" + indent + "]"
    yield tail


def dump_summary(d: dict) -> str:
    """``summary.json`` text: JSON, sorted keys, indent 2, one trailing newline."""
    return "".join(iter_summary_text(d))


def write_text_parts(path, parts) -> Path:
    """Write the text ``parts`` (any iterable of str) to ``path`` atomically (``<name>.tmp``, then
    renamed), streamed in about 64 kB writes: the whole text is never held as one string."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        buf, size = [], 0
        for part in parts:
            buf.append(part)
            size += len(part)
            if size > 1 << 16:
                f.write("".join(buf))
                buf, size = [], 0
        f.write("".join(buf))
    os.replace(tmp, path)
    return path


def write_summary(path, d: dict) -> Path:
    """Write ``summary.json`` atomically, streamed: a long run's per-step statistics are never
    held as one string."""
    return write_text_parts(path, iter_summary_text(d))


__all__ = ["clean_json", "row_of", "cached_row", "remember_row", "fmt", "parse", "CsvRowWriter", "csv_text", "write_csv", "read_csv", "iter_csv",
           "summary_from_rows", "SummaryBuilder", "PerStep", "dump_summary", "iter_summary_text", "write_summary", "write_text_parts",
           "static_load_summary", "static_load_text", "WHEEL_COLUMNS", "SOLVER_COLUMNS",
           "COMPLIANCE_COLUMNS", "WARNINGS_COLUMN", "INFINITE_CHANNELS", "is_infinite"]
