"""Property-based fuzzing of the model and sequence loaders (hypothesis).

Random mutations of the bundled files (config/*.yaml, test_sequences/*.yaml): keys deleted or
misspelt, values of the wrong type, numbers replaced by NaN, inf, negative, huge or text, list items
dropped, subtrees swapped, duplicate keys, the text truncated or with random characters or bytes
inserted. The loaders must either succeed or raise ConfigError, never another exception, and
a ConfigError is one line naming the file and a line that exists. Two properties check the line
numbers exactly: a key written twice, and a number replaced by NaN or inf, are blamed on
their own line. (Against the loader before commit 589e6b1 the number property finds the OverflowError
of a huge YAML integer.)
"""
from __future__ import annotations

import copy
import math
import os
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from virtual_kc.errors import ConfigError
from virtual_kc.kc.sequence_file import sequence_from_text
from virtual_kc.model.loading import load_model, model_from_text
from virtual_kc.model.yamlio import child_path

REPO = Path(__file__).resolve().parents[1]
MODEL_FILES = sorted((REPO / "config").glob("*.yaml"))
SEQUENCE_FILES = sorted((REPO / "test_sequences").glob("*.yaml"))
TEXT = {p: p.read_text(encoding="utf-8") for p in MODEL_FILES + SEQUENCE_FILES}
# `make fuzz` (VKC_FUZZ_SCALE=10, random draws) explores; `make test` draws the same examples each run
SCALE = max(1, int(os.environ.get("VKC_FUZZ_SCALE", "1")))
FUZZ = settings(max_examples=150 * SCALE, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.filter_too_much])
FEW = settings(FUZZ, max_examples=60 * SCALE)

assert MODEL_FILES, "no bundled model files"


# ------------------------------------------------------------------------------------------------
# Running a loader
# ------------------------------------------------------------------------------------------------
def _check_error(e: ConfigError, file: str, text: str):
    msg = str(e)
    assert "\n" not in msg, msg
    assert msg.startswith(e.file), msg
    assert e.line is None or 1 <= e.line <= text.count("\n") + 2, msg
    assert " found " in msg and "; expected " in msg, msg


def _load_model(text: str, file: str = "fuzz_model.yaml"):
    try:
        m = model_from_text(text, file)
    except ConfigError as e:
        _check_error(e, file, text)
        return e
    assert m.n_unknowns >= 6
    return m


_MODELS = {}


def _model_cached(path):
    if path not in _MODELS:
        _MODELS[path] = load_model(path)
    return _MODELS[path]


def _load_sequence(text: str, file: str = "<fuzz sequence>"):
    """What `virtual-kc validate --kind sequence` does (parse, expand, load and check the model)."""
    try:
        s = sequence_from_text(text, file)
        steps = s.steps()
        assert len(steps) >= 1
        if s.model_path is not None:
            s.check_model(_model_cached(s.model_path))
    except ConfigError as e:
        if e.file == file:
            _check_error(e, file, text)
        return e
    return s


# ------------------------------------------------------------------------------------------------
# Mutations
# ------------------------------------------------------------------------------------------------
WEIRD = st.one_of(
    st.sampled_from([math.nan, math.inf, -math.inf, -1, -1.0e300, 1.0e300, 10 ** 400, 0, 0.0, "", " ", "abc",
                     "1e5", None, True, False, [], {}, [1, 2, 3], [[0, 0]], {"type": "linear"}, {"a": 1},
                     "rigid", "ball_joint", "chassis", "rack", 1.5708, 3.14159, "double_wishbone.yaml",
                     "no_such_file.yaml", ".", "..", "/", "Fy_N", {"from": 0, "to": 1, "steps": 2}]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-10 ** 6, max_value=10 ** 6),
    st.text(max_size=6),
    st.lists(st.floats(-1e4, 1e4), max_size=4),
)


def _paths(d, pre=()):
    if isinstance(d, dict):
        for k, v in d.items():
            yield pre + (k,)
            yield from _paths(v, pre + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield pre + (i,)
            yield from _paths(v, pre + (i,))


def _get(d, path):
    for k in path:
        d = d[k]
    return d


def _larger_and_nudged(value):
    """(value * 1e20, value + 1e-7), for any number in the tree. An int beyond the float range (a
    10 ** 400 that an earlier mutation put there) stays an exact int: int * float and int + float
    raise OverflowError for it."""
    if isinstance(value, int) and abs(value) > 1e300:
        return value * 10 ** 20, value + 1
    return value * 1e20, value + 1e-7


def _mutate(data, draw):
    paths = list(_paths(data))
    if not paths:
        return data
    path = draw(st.sampled_from(paths))
    parent, key = _get(data, path[:-1]), path[-1]
    value = parent[key]
    op = draw(st.sampled_from(["delete", "replace", "number", "rename", "swap", "drop_items"]))
    if op == "delete":
        del parent[key]
    elif op == "replace":
        parent[key] = copy.deepcopy(draw(WEIRD))
    elif op == "number":
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            parent[key] = draw(st.sampled_from([math.nan, math.inf, -math.inf, -value, *_larger_and_nudged(value),
                                                str(value), f"{value} mm", 10 ** 400, -1e300]))
        else:
            parent[key] = draw(st.sampled_from([math.nan, -1.0, 1.0e300]))
    elif op == "rename" and isinstance(parent, dict):
        new = draw(st.sampled_from([f"{key}x", str(key)[:-1] or "x", str(key).upper(), f"_{key}"]))
        parent[new] = parent.pop(key)
    elif op == "swap":
        parent[key] = copy.deepcopy(_get(data, draw(st.sampled_from(paths))))
    elif op == "drop_items" and isinstance(value, list) and value:
        keep = draw(st.lists(st.booleans(), min_size=len(value), max_size=len(value)))
        parent[key] = [v for v, k in zip(value, keep) if k]
    return data


def _mutated_text(data_draw, path: Path) -> str:
    data = yaml.safe_load(TEXT[path])
    for _ in range(data_draw(st.integers(1, 3))):
        data = _mutate(data, data_draw)
    return yaml.safe_dump(data, allow_unicode=True, sort_keys=False)


def _text_mutation(draw, text: str) -> str:
    op = draw(st.sampled_from(["truncate", "insert", "delete_line", "dup_line", "replace_char"]))
    if op == "truncate":
        return text[:draw(st.integers(0, len(text)))]
    if op == "insert":
        at = draw(st.integers(0, len(text)))
        junk = draw(st.one_of(st.text(min_size=1, max_size=5),
                              st.sampled_from(["\t", "\x00", "\x1b", "\ufeff", "{", "[", "]", "}", ":", "- ", "&a",
                                               "*a", "!!python/object:os.system", "'", '"', "%YAML 1.1\n", "---\n",
                                               "\n  ", "<<: *x\n", "? "])))
        return text[:at] + junk + text[at:]
    lines = text.splitlines(keepends=True)
    if not lines:
        return draw(st.text(max_size=20))
    i = draw(st.integers(0, len(lines) - 1))
    if op == "delete_line":
        return "".join(lines[:i] + lines[i + 1:])
    if op == "dup_line":
        j = draw(st.integers(0, len(lines)))
        return "".join(lines[:j] + [lines[i]] + lines[j:])
    at = draw(st.integers(0, len(text) - 1))  # text is not empty: it has lines
    return text[:at] + draw(st.characters(codec="utf-8")) + text[at + 1:]


# ------------------------------------------------------------------------------------------------
# Exact line numbers: a duplicate key, and a number replaced by .nan
# ------------------------------------------------------------------------------------------------
def _block_keys(text: str):
    """(line index, field path) of block-mapping keys whose line can be copied as is: the value is on
    the same line and ends there, or is a block collection below it. The path is the ConfigError's
    field (``hardpoints.TRw``, ``phases[1].name``)."""
    out = []
    lines = text.splitlines()

    def walk(node, path=""):
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                if (not node.flow_style and isinstance(k, yaml.ScalarNode)
                        and not lines[k.start_mark.line][:k.start_mark.column].strip()  # not "- key: ..."
                        and k.start_mark.line == k.end_mark.line
                        and ((isinstance(v, yaml.ScalarNode) and v.style is None and v.end_mark.line == k.start_mark.line)
                             or (isinstance(v, (yaml.MappingNode, yaml.SequenceNode)) and not v.flow_style)
                             or (v.start_mark.line == v.end_mark.line == k.start_mark.line))):
                    out.append((k.start_mark.line, child_path(path, k.value)))
                walk(v, child_path(path, k.value))
        elif isinstance(node, yaml.SequenceNode):
            for i, v in enumerate(node.value):
                walk(v, child_path(path, i))

    walk(yaml.compose(text))
    return out


def _numbers(text: str):
    """(line index, start, end) of every plain int or float scalar."""
    out = []

    def walk(node):
        if isinstance(node, yaml.ScalarNode):
            if node.style is None and node.tag in ("tag:yaml.org,2002:int", "tag:yaml.org,2002:float"):
                out.append((node.start_mark.line, node.start_mark.index, node.end_mark.index))
        elif isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                walk(v)
        elif isinstance(node, yaml.SequenceNode):
            for v in node.value:
                walk(v)

    walk(yaml.compose(text))
    return out


def _duplicate_a_key(draw, path: Path):
    """(text with one key line written twice, the copy's 1-based line, the key's field path)."""
    text = TEXT[path]
    keys = _block_keys(text)
    line, field = draw(st.sampled_from(keys))
    lines = text.splitlines(keepends=True)
    if not lines[line].endswith("\n"):
        lines[line] += "\n"
    return "".join(lines[: line + 1] + [lines[line]] + lines[line + 1:]), line + 2, field


NON_FINITE = [".nan", ".NaN", ".inf", "-.inf", "+.Inf"]
ODD_NUMBERS = ["1" + "0" * 400, "-1" + "0" * 400, "1.0e+300", "-1.0e+300", "1.0e-300", "1e5", "-1e-5", "0", "-0.0",
               "-1", "1.0e+15", "123456789012345678901234567890", "0x7fffffff", "1_000", "12abc", "'12'", "1,5",
               "~", "[]", "{}", "true"]


def _replace_a_number(draw, path: Path, by):
    text = TEXT[path]
    line, a, b = draw(st.sampled_from(_numbers(text)))
    return text[:a] + by + text[b:], line + 1


# ------------------------------------------------------------------------------------------------
# Model files
# ------------------------------------------------------------------------------------------------
def test_bundled_files_load():
    for p in MODEL_FILES:
        assert not isinstance(_load_model(TEXT[p], str(p)), ConfigError)
    for p in SEQUENCE_FILES:
        assert not isinstance(_load_sequence(TEXT[p], str(p)), ConfigError), p


@FUZZ
@given(st.data())
def test_model_data_mutations(data):
    path = data.draw(st.sampled_from(MODEL_FILES))
    _load_model(_mutated_text(data.draw, path))


@FUZZ
@given(st.data())
def test_model_text_mutations(data):
    path = data.draw(st.sampled_from(MODEL_FILES))
    text = TEXT[path]
    for _ in range(data.draw(st.integers(1, 2))):
        text = _text_mutation(data.draw, text)
    _load_model(text)


@FEW
@given(st.data())
def test_model_duplicate_key_names_its_line(data):
    path = data.draw(st.sampled_from(MODEL_FILES))
    text, line, field = _duplicate_a_key(data.draw, path)
    e = _load_model(text, "dup.yaml")
    assert isinstance(e, ConfigError), f"a duplicate {field!r} at line {line} was accepted"
    assert (e.line, e.field) == (line, field) and "a second time" in str(e), str(e)


@FUZZ
@given(st.data())
def test_model_number_replaced(data):
    """Any number replaced by a NaN or an infinity is an error on its own line; by an odd number
    (huge, tiny, negative, hex, text...) it loads or is a ConfigError."""
    path = data.draw(st.sampled_from(MODEL_FILES))
    by = data.draw(st.sampled_from(NON_FINITE + ODD_NUMBERS))
    text, line = _replace_a_number(data.draw, path, by)
    e = _load_model(text, "num.yaml")
    if by in NON_FINITE:
        assert isinstance(e, ConfigError), f"{by} at line {line} was accepted"
        assert e.line == line and "non-finite number" in str(e), str(e)


@FEW
@given(data=st.data())
def test_model_file_with_random_bytes(tmp_path_factory, data):
    path = data.draw(st.sampled_from(MODEL_FILES))
    raw = path.read_bytes()
    at = data.draw(st.integers(0, len(raw)))
    raw = raw[:at] + data.draw(st.binary(min_size=1, max_size=6)) + raw[at:]
    f = tmp_path_factory.mktemp("bytes") / "bytes.yaml"
    f.write_bytes(raw)
    try:
        load_model(str(f))
    except ConfigError as e:
        assert "\n" not in str(e) and Path(e.file).name == "bytes.yaml", str(e)


# ------------------------------------------------------------------------------------------------
# Test sequences
# ------------------------------------------------------------------------------------------------
needs_sequences = pytest.mark.skipif(not SEQUENCE_FILES, reason="no bundled test sequences")


@needs_sequences
@FUZZ
@given(st.data())
def test_sequence_data_mutations(data):
    path = data.draw(st.sampled_from(SEQUENCE_FILES))
    _load_sequence(_mutated_text(data.draw, path))


@needs_sequences
@FUZZ
@given(st.data())
def test_sequence_text_mutations(data):
    path = data.draw(st.sampled_from(SEQUENCE_FILES))
    text = TEXT[path]
    for _ in range(data.draw(st.integers(1, 2))):
        text = _text_mutation(data.draw, text)
    _load_sequence(text)


@needs_sequences
@FEW
@given(st.data())
def test_sequence_duplicate_key_names_its_line(data):
    path = data.draw(st.sampled_from(SEQUENCE_FILES))
    text, line, field = _duplicate_a_key(data.draw, path)
    e = _load_sequence(text, "dup_seq.yaml")
    assert isinstance(e, ConfigError), f"a duplicate {field!r} at line {line} was accepted"
    assert (e.line, e.field) == (line, field) and "a second time" in str(e), str(e)


@needs_sequences
@FUZZ
@given(st.data())
def test_sequence_number_replaced(data):
    path = data.draw(st.sampled_from(SEQUENCE_FILES))
    by = data.draw(st.sampled_from(NON_FINITE + ODD_NUMBERS))
    text, line = _replace_a_number(data.draw, path, by)
    e = _load_sequence(text, "num_seq.yaml")
    if by in NON_FINITE:
        assert isinstance(e, ConfigError), f"{by} at line {line} was accepted"
        assert e.line == line, str(e)


def test_number_mutation_of_a_huge_int_stays_a_number():
    """The mutation helper itself: a 10 ** 400 drawn by an earlier mutation (Python 3.12 drew it
    into test_model_data_mutations) is scaled and nudged exactly, not an OverflowError."""
    big, nudged = _larger_and_nudged(10 ** 400)
    assert big == 10 ** 420 and nudged - 10 ** 400 == 1
    assert _larger_and_nudged(-2.5) == (-2.5e20, -2.5 + 1e-7)


@needs_sequences
def test_a_multi_line_value_in_an_error_stays_one_line():
    """What CI's fuzzing found: the folded, multi-line ``description`` swapped into ``applies_to``
    made the model check's error two lines (the pattern list is quoted in ``expected``)."""
    path = REPO / "test_sequences" / "paper_load_cases.yaml"  # (the axle sequences have requires: now)
    d = yaml.safe_load(TEXT[path])
    d["applies_to"][0], d["description"] = d["description"], "a description"
    assert d["applies_to"][0].endswith("\n")
    e = _load_sequence(yaml.safe_dump(d, sort_keys=False))
    assert isinstance(e, ConfigError) and e.field == "applies_to", e
    assert "each from the design state." in str(e) and "\n" not in str(e)
