"""Tables of a measured K&C test as a rig's software exports them: CSV, Parquet, MATLAB ``.mat``.

:func:`read_table` gives the columns in file order, each a float64 array, and nothing else:
names, units and signs are the channel map's business (:mod:`.channel_map`). Every problem is a
:class:`~virtual_kc.errors.ConfigError` naming the file, the column and, for a bad value, the
sample (1-based data row, as a spreadsheet shows it below the header).

- **CSV**: one header line of column names, then one sample per line; ``,`` or ``;`` or a tab
  (detected from the header); blank lines and lines starting with ``#`` are skipped.
- **Parquet** (pyarrow): every numeric column.
- **MATLAB** (scipy.io.loadmat): each variable a numeric vector (one channel), or a struct whose
  fields are channels (one level, e.g. ``data.FrontLHwheelForceYN``), or a struct with a
  ``data``/``values`` field (the vector) beside ``name``/``unit`` fields, as some rig exports
  write each channel. Struct fields are named ``<struct>.<field>`` unless the file holds one
  struct only (then just ``<field>``).
"""
from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from ..errors import ConfigError

FORMATS = (".csv", ".txt", ".parquet", ".pq", ".mat")


def read_table(path) -> dict:
    """{column name: float64 array} of a measured test file, in file order (see the module doc)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(str(p), None, "<file>", "no such file", "a measured test file (" + ", ".join(FORMATS) + ")")
    suffix = p.suffix.lower()
    if suffix in (".csv", ".txt"):
        cols = _read_csv(p)
    elif suffix in (".parquet", ".pq"):
        cols = _read_parquet(p)
    elif suffix == ".mat":
        cols = _read_mat(p)
    else:
        raise ConfigError(str(p), None, "<file>", f"the file type {p.suffix or '(none)'!r}",
                          "a measured test as " + ", ".join(FORMATS))
    if not cols:
        raise ConfigError(str(p), None, "<file>", "no columns", "at least one numeric column")
    lengths = {k: len(v) for k, v in cols.items()}
    n = max(lengths.values())
    for k, m in lengths.items():
        if m != n:
            raise ConfigError(str(p), None, k, f"a column of {m} samples beside columns of {n}",
                              "every column with the same number of samples")
    if n == 0:
        raise ConfigError(str(p), None, "<file>", "no samples", "at least one sample")
    return cols


def _read_csv(p: Path) -> dict:
    text = p.read_text(encoding="utf-8-sig")
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines()) if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ConfigError(str(p), None, "<file>", "an empty file", "a header line and samples")
    head_line, head = lines[0]
    delim = max((",", ";", "\t"), key=head.count)
    names = [h.strip() for h in next(csv.reader(io.StringIO(head), delimiter=delim))]
    for k, nm in enumerate(names):
        if not nm:
            raise ConfigError(str(p), head_line, f"column {k + 1}", "an empty column name", "a name for every column")
        if names.index(nm) != k:
            raise ConfigError(str(p), head_line, nm, "the column name twice", "distinct column names")
    data = {nm: [] for nm in names}
    for s, (line_no, ln) in enumerate(lines[1:]):
        cells = next(csv.reader(io.StringIO(ln), delimiter=delim))
        if len(cells) != len(names):
            raise ConfigError(str(p), line_no, f"sample {s + 1}", f"{len(cells)} cells",
                              f"{len(names)} cells, one per column of the header")
        for nm, c in zip(names, cells):
            c = c.strip()
            try:
                data[nm].append(float(c) if c else math.nan)
            except ValueError:
                raise ConfigError(str(p), line_no, nm, f"the text {c!r} at sample {s + 1}", "a number") from None
    return {k: np.asarray(v, dtype=float) for k, v in data.items()}


def _read_parquet(p: Path) -> dict:
    import pyarrow.parquet as pq
    try:
        t = pq.read_table(p)
    except Exception as e:  # pyarrow raises its own ArrowInvalid and OSError
        raise ConfigError(str(p), None, "<file>", f"a file Parquet cannot read ({e})", "a Parquet table") from None
    out = {}
    for name in t.column_names:
        col = t.column(name)
        try:
            out[name] = np.asarray(col.to_numpy(zero_copy_only=False), dtype=float)
        except (TypeError, ValueError):
            raise ConfigError(str(p), None, name, f"a column of type {col.type}", "a numeric column") from None
    return out


def _read_mat(p: Path) -> dict:
    import scipy.io
    try:
        raw = scipy.io.loadmat(p, squeeze_me=True, struct_as_record=False)
    except Exception as e:  # scipy raises ValueError, MatReadError, ...
        raise ConfigError(str(p), None, "<file>", f"a file scipy.io.loadmat cannot read ({e})",
                          "a MATLAB .mat file (v5 to v7.2)") from None
    vars_ = {k: v for k, v in raw.items() if not k.startswith("__")}
    structs = [k for k, v in vars_.items() if _is_struct(v)]
    out = {}
    for k, v in vars_.items():
        if _is_struct(v):
            ch = _struct_channel(v)
            if ch is not None:  # a channel written as a struct {name, data, unit}
                out[str(getattr(v, "name", k)) if isinstance(getattr(v, "name", None), str) else k] = ch
                continue
            prefix = "" if len(structs) == 1 and len(vars_) == 1 else f"{k}."
            for f in v._fieldnames:
                fv = getattr(v, f)
                sub = _struct_channel(fv) if _is_struct(fv) else fv
                out[prefix + f] = _vector(p, prefix + f, sub)
        else:
            out[k] = _vector(p, k, v)
    return out


def _is_struct(v) -> bool:
    return hasattr(v, "_fieldnames")


def _struct_channel(v):
    for f in ("data", "values", "value"):
        if f in v._fieldnames:
            return getattr(v, f)
    return None


def _vector(p: Path, name: str, v) -> np.ndarray:
    a = np.asarray(v)
    if a.dtype.kind not in "biuf":
        raise ConfigError(str(p), None, name, f"a variable of type {a.dtype}", "a numeric vector (one channel)")
    a = np.atleast_1d(a.astype(float))
    if a.ndim != 1:
        if 1 in a.shape and a.ndim == 2:
            a = a.reshape(-1)
        else:
            raise ConfigError(str(p), None, name, f"an array of shape {a.shape}", "a vector (one channel)")
    return a


__all__ = ["read_table", "FORMATS"]
