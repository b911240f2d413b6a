"""CSV sink: ``results.csv``, one row per step, written as the run goes.

The rows are :func:`virtual_kc.kc.rows.row_of` (exact float text, units in the headers) and the
writer is :class:`virtual_kc.kc.rows.CsvRowWriter`, the same one :func:`~virtual_kc.kc.rows.write_csv`
uses, so a file rebuilt from recorded rows is byte-identical. While the run goes the file is
``results.csv.partial`` (flushed after every row, so it only ever holds complete rows); ``close()``
renames it to ``results.csv``. ``close()`` is idempotent and runs on errors and Ctrl-C.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..kc.rows import CsvRowWriter, row_of


class CsvSink:
    def __init__(self, path):
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self._f = None
        self._w = None
        self.rows_written = 0
        self._closed = False

    def __enter__(self):
        self.open()
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def open(self):
        if self._f is not None:
            raise RuntimeError("CsvSink is already open")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.partial, "w", encoding="utf-8", newline="")
        self._w = CsvRowWriter(self._f)

    def write(self, step):
        if self._f is None:
            raise RuntimeError("CsvSink is not open")
        self._w.write(row_of(step))
        self._f.flush()
        self.rows_written += 1

    def close(self):
        f, self._f = self._f, None
        if f is None:
            return
        try:
            f.flush()
            os.fsync(f.fileno())
        finally:
            f.close()
        os.replace(self.partial, self.path)
        self._closed = True


__all__ = ["CsvSink"]
