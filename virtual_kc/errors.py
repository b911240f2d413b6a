"""Errors of virtual_kc that users are meant to read.

A :class:`ConfigError` always names the file, the YAML line, the field path, what was found and
what was expected, in one line, so that the CLI can print it without a traceback.
"""
from __future__ import annotations

import re

_BREAK = re.compile(r"\s*[\r\n\v\f\x1c-\x1e\x85\u2028\u2029]+\s*")


def _one_line(text) -> str:
    """``text`` with every line break (and the blanks around it) made one space."""
    return _BREAK.sub(" ", str(text)).strip()


class VirtualKCError(Exception):
    """Base class of the errors virtual_kc raises on purpose."""


class ConfigError(VirtualKCError, ValueError):
    """A configuration or sequence file is wrong.

    Attributes: ``file`` (path as given), ``line`` (1-based YAML line or None), ``field`` (dotted
    field path, e.g. ``bushings.UAFc.stiffness.x``), ``found`` and ``expected`` (short texts).
    """

    def __init__(self, file, line, field, found, expected):
        self.file = str(file) if file is not None else "<config>"
        self.line = line
        self.field = field or "<top level>"
        self.found = found
        self.expected = expected
        where = self.file if line is None else f"{self.file}:{line}"
        # One line whatever the texts hold (a multi-line YAML value swapped into a field, say).
        super().__init__(_one_line(f"{where}: {self.field}: found {found}; expected {expected}"))


class SolverError(VirtualKCError):
    """The solver could not produce a trustworthy answer (raised only where a value cannot be returned)."""
