"""YAML loading that remembers where every value came from.

:func:`load_yaml` returns plain Python data whose mappings are :class:`LineDict` (a dict that also
knows the line of each key) and whose sequences are :class:`LineList`. :class:`Field` wraps a value
with its file, line and dotted path, so validation errors can name all three.
"""
from __future__ import annotations

import contextlib
import difflib
import gc
import math
import re
from pathlib import Path
from typing import Any, Iterable

import yaml

from ..errors import ConfigError


class LineDict(dict):
    """A dict that records the 1-based line of each key (``key_lines``) and of itself (``line``)."""

    line: int | None = None

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.key_lines: dict = {}


class LineList(list):
    """A list that records its own line and the line of each item."""

    line: int | None = None

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.item_lines: list = []


#: Config files (models, sequences) larger than this are refused before they are read. Up to it,
#: with libyaml, a file is parsed in under ~1.5 s of CPU (a duplicate key: where it is met);
#: docs/first_run_and_config_loading.md has the figures.
MAX_CONFIG_BYTES = 5 * 1024 * 1024

#: A YAML syntax error found by libyaml in a text up to this size is parsed again by the
#: pure-Python parser, so that its message is word for word the one a Python-only install gives.
#: Above it, libyaml's own wording (the same line) is kept: the Python parser needs ~3 s per MB.
PYTHON_REPARSE_BYTES = 256 * 1024


_INT_TAG, _FLOAT_TAG, _STR_TAG = "tag:yaml.org,2002:int", "tag:yaml.org,2002:float", "tag:yaml.org,2002:str"
# Plain scalars whose implicit tag is certain without PyYAML's list of regular expressions (which
# costs ~10 us a scalar: most of the time of a large file once libyaml parses it). Anything else
# (0x1f, 1_000, 1e5, .inf, ~, yes, 2024-01-01, 1:30, ...) goes through PyYAML's resolver.
_PLAIN_INT = re.compile(r"[-+]?(?:0|[1-9][0-9]*)\Z")
_PLAIN_FLOAT = re.compile(r"(?:[-+]?[0-9]+\.[0-9]*|\.[0-9]+)\Z")  # YAML 1.1: no sign before ".5"
_PLAIN_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_YAML11_WORDS = frozenset("y Y yes Yes YES n N no No NO true True TRUE false False FALSE on On ON off Off OFF "
                          "null Null NULL".split())


class _QuickResolver:
    """``resolve`` of PyYAML's Resolver, the same tags, remembered per value within one file."""

    def resolve(self, kind, value, implicit):
        if kind is yaml.ScalarNode and implicit[0]:
            tags = self.__dict__.setdefault("_tags", {})
            tag = tags.get(value)
            if tag is None:
                if _PLAIN_INT.match(value):
                    tag = _INT_TAG
                elif _PLAIN_FLOAT.match(value):
                    tag = _FLOAT_TAG
                elif _PLAIN_WORD.match(value) and value not in _YAML11_WORDS:
                    tag = _STR_TAG
                else:
                    tag = super().resolve(kind, value, implicit)
                tags[value] = tag
            return tag
        return super().resolve(kind, value, implicit)


class _Loader(_QuickResolver, yaml.SafeLoader):
    """The pure-Python loader: the reference for every message."""


#: libyaml's parser (C) with the same constructors and resolvers; None without libyaml.
_CLoader = None
if getattr(yaml, "__with_libyaml__", False):
    class _CLoader(_QuickResolver, yaml.CSafeLoader):  # noqa: F811 - only where libyaml exists
        """libyaml's scanner, parser and composer (C, ~20x faster) with our Python constructors."""


def _construct_mapping(loader, node, deep=False):
    n_own = sum(1 for k, _ in node.value if k.tag != "tag:yaml.org,2002:merge")
    loader.flatten_mapping(node)  # puts the pairs of merged mappings (<<: *anchor) first
    n_merged = len(node.value) - n_own
    out = LineDict()
    out.line = node.start_mark.line + 1
    own = set()
    for i, (key_node, value_node) in enumerate(node.value):
        key = loader.construct_object(key_node, deep=True)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(
                None, None, f"unhashable key {key!r}", key_node.start_mark)
        if i >= n_merged:  # a key written in this mapping may override a merged one, not repeat itself
            if key in own:
                raise _DuplicateKey(key, key_node.start_mark.line + 1)
            own.add(key)
        try:
            out[key] = loader.construct_object(value_node, deep=True)
        except _DuplicateKey as e:  # in a mapping below this key: the path grows outwards
            e.path.insert(0, key)
            raise
        out.key_lines[key] = key_node.start_mark.line + 1
    return out


def _construct_sequence(loader, node, deep=False):
    out = LineList()
    for i, child in enumerate(node.value):
        try:
            out.append(loader.construct_object(child, deep=True))
        except _DuplicateKey as e:
            e.path.insert(0, i)
            raise
    out.line = node.start_mark.line + 1
    out.item_lines = [child.start_mark.line + 1 for child in node.value]
    return out


class _DuplicateKey(Exception):
    """A key written twice in one mapping; ``path``: the keys and list indices from the top level
    down to it (the constructors of the enclosing mappings and lists prepend theirs)."""

    def __init__(self, key, line):
        self.key, self.line = key, line
        self.path = [key]

    def field(self) -> str:
        """The dotted field path, written as :class:`Field` writes it (``bushings.A.at``,
        ``phases[1].base.Fz_N``)."""
        out = ""
        for k in self.path:
            out = child_path(out, k)
        return out


def child_path(path: str, key) -> str:
    """The path of ``key`` (a mapping key, or a list index if an int) below ``path``."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    return f"{path}.{key}" if path else str(key)


for _cls in (_Loader, _CLoader):
    if _cls is None:
        continue
    _cls.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)
    _cls.add_constructor(yaml.resolver.BaseResolver.DEFAULT_SEQUENCE_TAG, _construct_sequence)
    # YAML 1.2 floats: PyYAML (YAML 1.1) reads 1e5 and 1.0e5 as text; only 1.0e+5 was a number.
    _cls.add_implicit_resolver(
        "tag:yaml.org,2002:float",
        re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9_]+)[eE][-+]?[0-9]+$"),
        list("-+0123456789."))


def _too_large(file: str, n_bytes: int) -> ConfigError:
    return ConfigError(file, None, "<file>", f"a file of {n_bytes / 1e6:.1f} MB ({n_bytes} bytes)",
                       f"a config file of at most {MAX_CONFIG_BYTES} bytes ({MAX_CONFIG_BYTES / 2 ** 20:g} MiB)")


def _utf8_size(text: str) -> int:
    # a character is 1 to 4 bytes: count them only where the answer could be above the limit
    return len(text) if 4 * len(text) <= MAX_CONFIG_BYTES else len(text.encode("utf-8", "surrogatepass"))


def parse_yaml_text(text: str, file: str) -> Any:
    """Parse YAML text; syntax errors and duplicate keys become :class:`ConfigError`.

    A text above :data:`MAX_CONFIG_BYTES` (UTF-8) is refused unparsed. libyaml's parser is used
    where PyYAML has it, else the pure-Python one (~3 s per MB of a valid file); the messages are
    the same either way (see :data:`PYTHON_REPARSE_BYTES`)."""
    size = _utf8_size(text)
    if size > MAX_CONFIG_BYTES:
        raise _too_large(file, size)
    loader = _CLoader if _CLoader is not None else _Loader
    try:
        return _parse(text, file, loader)
    except ConfigError as e:
        if loader is _Loader or e.field != "<yaml>" or size > PYTHON_REPARSE_BYTES:
            raise
    return _parse(text, file, _Loader)  # a syntax error: in the reference parser's words


class _Unusual(Exception):
    """An anchor, alias, explicit tag, merge key, non-scalar key, several documents or a scalar
    other than text, number, boolean and null: :func:`_stream_load` leaves the file to PyYAML's
    composer and constructor."""


_PLAIN_TAGS = frozenset(("tag:yaml.org,2002:str", "tag:yaml.org,2002:int", "tag:yaml.org,2002:float",
                         "tag:yaml.org,2002:bool", "tag:yaml.org,2002:null"))


def _stream_load(text: str, loader_cls) -> Any:
    """What ``yaml.load(text, Loader=loader_cls)`` returns, built straight from the parser's
    events: no node tree (most of the time of a large file), and a duplicate key is raised
    where it is met, without parsing the rest of the file first. Scalars are resolved and
    constructed by the loader's own resolver and constructors. Raises :class:`_Unusual` for what
    only the full loader handles."""
    from yaml.events import (MappingEndEvent, MappingStartEvent, ScalarEvent, SequenceEndEvent, SequenceStartEvent,
                             StreamEndEvent)

    loader = loader_cls(text)
    try:
        get = loader.get_event
        get()  # StreamStart
        if isinstance(get(), StreamEndEvent):
            return None  # no document: an empty file, or only comments
        scalars = {}  # plain scalar text -> its value (text, numbers, booleans, null are immutable)
        resolve, scalar_node = loader.resolve, yaml.ScalarNode
        # the collection being filled: cur (None before the top level), is_map, key (the key
        # waiting for its value, _NO_KEY if none) and path_key (cur's key or index in its parent);
        # stack: the enclosing ones, saved as such tuples
        cur, is_map, key, path_key = None, False, _NO_KEY, None
        stack = []
        while True:
            ev = get()
            t = type(ev)
            if t is ScalarEvent:
                if ev.anchor is not None or (ev.tag is not None and ev.tag != "!"):
                    raise _Unusual()
                if not ev.style:  # plain (libyaml's events say '', PyYAML's None)
                    v = scalars.get(ev.value, _NO_KEY)
                    if v is _NO_KEY:
                        v = scalars[ev.value] = _construct_scalar(loader, resolve, scalar_node, ev)
                else:  # quoted, literal, folded: text
                    v = _construct_scalar(loader, resolve, scalar_node, ev)
                if is_map:
                    if key is _NO_KEY:  # v is a key (key_lines: the keys written so far)
                        if v in cur.key_lines:
                            e = _DuplicateKey(v, ev.start_mark.line + 1)
                            e.path = [f[3] for f in stack[1:]] + ([path_key] if stack else []) + [v]
                            raise e
                        cur.key_lines[v] = ev.start_mark.line + 1
                        key = v
                    else:
                        cur[key] = v
                        key = _NO_KEY
                elif cur is not None:
                    cur.append(v)
                    cur.item_lines.append(ev.start_mark.line + 1)
                else:
                    root = v  # the document is one scalar
                    break
            elif t is MappingStartEvent or t is SequenceStartEvent:
                if ev.anchor is not None or (ev.tag is not None and ev.tag != "!"):
                    raise _Unusual()
                new = LineDict() if t is MappingStartEvent else LineList()
                new.line = ev.start_mark.line + 1
                if cur is not None:
                    if is_map:
                        if key is _NO_KEY:
                            raise _Unusual()  # a mapping or a list as a key
                        cur[key] = new
                        new_key = key
                    else:
                        new_key = len(cur)
                        cur.append(new)
                        cur.item_lines.append(new.line)
                    stack.append((cur, is_map, _NO_KEY, path_key))
                    path_key = new_key
                cur, is_map, key = new, t is MappingStartEvent, _NO_KEY
            elif t is MappingEndEvent or t is SequenceEndEvent:
                if not stack:
                    root = cur
                    break
                cur, is_map, key, path_key = stack.pop()
            else:  # an alias (or, never inside a document, anything else)
                raise _Unusual()
        if not isinstance(get(), yaml.events.DocumentEndEvent) or not isinstance(get(), StreamEndEvent):
            raise _Unusual()  # a second document: the full loader says so, in its words
        return root
    finally:
        loader.dispose()


_NO_KEY = object()


_PLAIN = re.compile(r"(?:([-+]?(?:0|[1-9][0-9]*))|([-+]?[0-9]+\.[0-9]*|\.[0-9]+)|([A-Za-z_][A-Za-z0-9_]*))\Z")


def _construct_scalar(loader, resolve, scalar_node, ev):
    if not ev.style:  # the plain scalars whose tag and value are certain (see _QuickResolver)
        m = _PLAIN.match(ev.value)
        if m is not None:
            kind = m.lastindex
            if kind == 1:
                return int(ev.value)
            if kind == 2:
                return float(ev.value)
            if ev.value not in _YAML11_WORDS:
                return ev.value
    tag = resolve(scalar_node, ev.value, ev.implicit)
    if tag not in _PLAIN_TAGS or (tag == "tag:yaml.org,2002:str" and ev.value == "<<"):
        raise _Unusual()
    if tag == "tag:yaml.org,2002:str":
        return ev.value
    return loader.construct_object(scalar_node(tag, ev.value, ev.start_mark, ev.end_mark, ev.style))


@contextlib.contextmanager
def _gc_paused():
    """No cyclic garbage collection while a file's data are built: they are all kept, and the
    collector's passes over a growing heap of young objects cost ~30 % of a large file's time."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _parse(text: str, file: str, loader) -> Any:
    try:
        with _gc_paused():
            try:
                data = _stream_load(text, loader)
            except _Unusual:
                data = yaml.load(text, Loader=loader)  # noqa: S506 - SafeLoader subclasses
    except _DuplicateKey as e:
        raise ConfigError(file, e.line, e.field(), f"the key {e.key!r} a second time",
                          "each name once in its mapping") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None) or getattr(e, "context_mark", None)
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        context, cmark = getattr(e, "context", None), getattr(e, "context_mark", None)
        if context and cmark is not None and mark is not None and cmark.line != mark.line:
            # e.g. an unclosed bracket or quote: also name the line where it was opened, and blame
            # that line when the problem is only noticed at the end of the file
            context = context.replace("while parsing ", "in ").replace("while scanning ", "in ")
            problem += f"; {context} started at line {cmark.line + 1}"
            if "end of stream" in problem:
                mark = cmark
        line = mark.line + 1 if mark is not None else None
        raise ConfigError(file, line, "<yaml>", f"a YAML syntax error ({problem})",
                          "valid YAML") from None
    if data is None:
        raise ConfigError(file, 1, "<top level>", "an empty file", "a YAML mapping")
    return data


def document_line(data, text: str = "") -> int:
    """The line where the YAML document's top-level value starts: a mapping or list knows it; a
    scalar does not, so it is the first line of ``text`` that is not blank, a comment or a
    document marker (1 when there is no text)."""
    line = getattr(data, "line", None)
    if line:
        return line
    for i, raw in enumerate(text.splitlines(), 1):
        t = raw.strip()
        if t and not t.startswith("#") and t not in ("---", "...") and not t.startswith("%"):
            return i
    return 1


def load_yaml(path) -> tuple[Any, str]:
    """Read and parse a YAML file. Returns (data, text). A file above :data:`MAX_CONFIG_BYTES`
    is refused before it is read."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_CONFIG_BYTES and p.is_file():
            raise _too_large(str(path), size)
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(str(path), None, "<file>", "no such file", "an existing YAML file") from None
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(str(path), None, "<file>", f"an unreadable file ({e})", "a UTF-8 text file") from None
    return parse_yaml_text(text, str(path)), text


def type_name(v) -> str:
    if v is None:
        return "nothing (null)"
    if isinstance(v, bool):
        return f"the boolean {v}"
    if isinstance(v, (int, float)):
        return f"the number {v!r}"
    if isinstance(v, str):
        return f"the text {v!r}"
    if isinstance(v, list):
        return f"a list of {len(v)} items"
    if isinstance(v, dict):
        return "a mapping"
    return type(v).__name__


def did_you_mean(name, choices) -> str:
    """`` (did you mean 'X'?)`` for the choice nearest to a misspelt ``name``, or "": a choice
    that differs only in case first (``TRw_l`` -> ``TRw_L``), else the closest by
    :func:`difflib.get_close_matches`."""
    choices = [str(c) for c in choices]
    low = str(name).lower()
    hit = [c for c in choices if c.lower() == low and c != str(name)]
    if not hit:
        hit = difflib.get_close_matches(str(name), choices, n=1)
    if not hit:  # case aside
        lows = {c.lower(): c for c in choices}
        near = difflib.get_close_matches(low, list(lows), n=1)
        hit = [lows[near[0]]] if near else []
    return f" (did you mean {hit[0]!r}?)" if hit else ""


class Field:
    """A value from a YAML file together with its file, line and dotted path.

    Accessors validate and raise :class:`ConfigError` naming where the value came from.
    """

    __slots__ = ("value", "file", "line", "path")

    def __init__(self, value, file, line, path=""):
        self.value = value
        self.file = file
        self.line = line
        self.path = path

    # -- navigation -------------------------------------------------------------------------
    def error(self, found, expected) -> ConfigError:
        return ConfigError(self.file, self.line, self.path, found, expected)

    def _child_path(self, key) -> str:
        return child_path(self.path, key)

    def mapping(self, expected="a mapping") -> "Field":
        if not isinstance(self.value, dict):
            raise self.error(type_name(self.value), expected)
        return self

    def has(self, key) -> bool:
        return isinstance(self.value, dict) and key in self.value

    def get(self, key, default=..., expected="a value") -> "Field":
        """Child field ``key``; a missing required key is an error unless ``default`` is given."""
        self.mapping()
        if key in self.value:
            lines = getattr(self.value, "key_lines", {})
            return Field(self.value[key], self.file, lines.get(key, self.line), self._child_path(key))
        if default is ...:
            raise ConfigError(self.file, self.line, self._child_path(key), "nothing (the field is missing)",
                              expected)
        return Field(default, self.file, self.line, self._child_path(key))

    def items(self):
        self.mapping()
        lines = getattr(self.value, "key_lines", {})
        for k, v in self.value.items():
            yield k, Field(v, self.file, lines.get(k, self.line), self._child_path(k))

    def list(self, expected="a list", min_len=0) -> list["Field"]:
        if not isinstance(self.value, list):
            raise self.error(type_name(self.value), expected)
        if len(self.value) < min_len:
            raise self.error(f"a list of {len(self.value)} items", expected)
        lines = getattr(self.value, "item_lines", [])
        return [Field(v, self.file, lines[i] if i < len(lines) else self.line, self._child_path(i))
                for i, v in enumerate(self.value)]

    def check_keys(self, allowed: Iterable[str], required: Iterable[str] = ()):
        """Reject unknown keys (with a did-you-mean hint) and missing required ones."""
        self.mapping()
        allowed = list(allowed)
        for k in self.value:
            if k not in allowed:
                hint = difflib.get_close_matches(str(k), [str(a) for a in allowed], n=1)
                line = getattr(self.value, "key_lines", {}).get(k, self.line)
                exp = f"one of {', '.join(allowed)}" + (f" (did you mean {hint[0]!r}?)" if hint else "")
                raise ConfigError(self.file, line, self._child_path(k), f"an unknown field {k!r}", exp)
        for r in required:
            if r not in self.value:
                raise ConfigError(self.file, self.line, self._child_path(r), "nothing (the field is missing)",
                                  f"the required field {r!r}")
        return self

    # -- scalar accessors ---------------------------------------------------------------------
    def number(self, expected="a finite number", *, positive=False, nonnegative=False,
               max_abs=None, integer=False) -> float:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.error(type_name(v), expected)
        try:
            finite = math.isfinite(v)
        except OverflowError:  # an integer with hundreds of digits
            raise self.error("a whole number too large for a float", expected) from None
        if not finite:
            raise self.error(f"the non-finite number {v!r}", expected)
        if integer and (not isinstance(v, int)):
            raise self.error(type_name(v), expected)
        if positive and not v > 0:
            raise self.error(f"the number {v!r}", expected)
        if nonnegative and v < 0:
            raise self.error(f"the number {v!r}", expected)
        if max_abs is not None and abs(v) > max_abs:
            raise self.error(f"the number {v!r}, beyond the plausible limit {max_abs:g}", expected)
        return int(v) if integer else float(v)

    def integer(self, expected="a whole number", *, minimum=None) -> int:
        v = self.value
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.error(type_name(v), expected)
        if minimum is not None and v < minimum:
            raise self.error(f"the number {v!r}", expected)
        return int(v)

    def text(self, expected="a text", choices=None) -> str:
        v = self.value
        if not isinstance(v, str) or not v.strip():
            raise self.error(type_name(v), expected)
        if choices is not None and v not in choices:
            hint = difflib.get_close_matches(v, list(choices), n=1)
            exp = f"one of {', '.join(choices)}" + (f" (did you mean {hint[0]!r}?)" if hint else "")
            raise self.error(f"the text {v!r}", exp)
        return v

    def boolean(self, expected="true or false") -> bool:
        if not isinstance(self.value, bool):
            raise self.error(type_name(self.value), expected)
        return self.value

    def vector(self, n=3, expected=None, max_abs=None) -> tuple[float, ...]:
        expected = expected or f"a list of {n} finite numbers"
        items = self.list(expected)
        if len(items) != n:
            raise self.error(f"a list of {len(items)} items", expected)
        return tuple(it.number(expected, max_abs=max_abs) for it in items)
