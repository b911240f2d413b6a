"""Sinks for tests of virtual_kc.sinks.side_process (imported by the side process by name)."""
import json
from pathlib import Path


class LabelFile:
    """Writes each step's label and index, one JSON line per step, flushed; a last line on close."""

    def __init__(self, path):
        self.path = Path(path)
        self._f = None
        self.steps = 0
        self.closed_with = None

    def __enter__(self):
        self._f = open(self.path, "w", encoding="utf-8")
        return self

    def write(self, step):
        self._f.write(json.dumps({"index": step.index, "label": step.label}) + "\n")
        self._f.flush()
        self.steps += 1

    def __exit__(self, exc_type, exc, tb):
        self.closed_with = None if exc_type is None else exc_type.__name__
        self._f.write(json.dumps({"closed": self.closed_with}) + "\n")
        self._f.close()
        return False


class FailingSink(LabelFile):
    """Raises on the ``fail_at``-th write (0-based)."""

    def __init__(self, path, fail_at):
        super().__init__(path)
        self.fail_at = fail_at

    def write(self, step):
        if self.steps == self.fail_at:
            raise ValueError(f"no room for step {step.index}")
        super().write(step)


def boom(what):
    raise KeyError(what)
