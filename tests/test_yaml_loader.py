"""The YAML loader of virtual_kc/model/yamlio.py: built straight from the parser's events (libyaml's
where PyYAML has it), it must give exactly what PyYAML's composer and constructor give with the
same resolver and constructors: the same values and types, the same lines of every mapping, key,
list and item, and the same errors. Anything unusual (anchors, aliases, tags, merge keys, several
documents) is left to PyYAML's full loader, so it is the same by construction; it is checked too.
"""
from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from virtual_kc.errors import ConfigError
from virtual_kc.model import yamlio

REPO = Path(__file__).resolve().parents[1]
FILES = sorted((REPO / "config").glob("*.yaml")) + sorted((REPO / "test_sequences").glob("*.yaml")) + sorted(
    p for p in (REPO / "tests" / "bad_inputs").glob("*.yaml") if p.name != "expected.yaml")
LOADERS = [yamlio._Loader] + ([yamlio._CLoader] if yamlio._CLoader is not None else [])

SNIPPETS = {
    "scalars": "a: 1\nb: -2\nc: +3\nd: 0\ne: 1.5\nf: .5\ng: 1.\nh: 1e5\ni: 1.0e+5\nj: 0x1f\nk: 017\nl: 1_000\n"
               "m: .inf\nn: -.Inf\no: .nan\np: ~\nq: null\nr: yes\ns: No\nt: on\nu: true\nv: text\nw: 'quoted'\n"
               "x: \"12\"\ny: 2024-01-02\nz: 1:30\naa: 09\nab: -0\nac: 3.14159\nad: _x\nae: y\naf: 'yes'\n",
    "nested": "top:\n  - [1, 2, [3, 4]]\n  - {a: {b: [5]}}\n  - []\n  - {}\n  -\n  - - deep\n    - er\nother: {}\n",
    "keys": "1: one\ntrue: t\n~: n\n1.5: f\n'1': s\n",
    "block text": "a: |\n  line 1\n  line 2\nb: >\n  folded\n  text\n",
    "one scalar": "# comment\n\nfile.yaml\n",
    "one list": "- a\n- b\n",
    "empty": "",
    "only comments": "# nothing\n# here\n",
    "document markers": "---\na: 1\n...\n",
    "anchors": "base: &b {x: 1, y: 2}\nother: *b\nmerged:\n  <<: *b\n  y: 3\n",
    "tags": "a: !!str 12\nb: !!float 1\nc: !!int '7'\n",
    "two documents": "a: 1\n---\nb: 2\n",
    "complex key": "? [a, b]\n: 1\n",
    "quoted merge key": "'<<': 1\nb: 2\n",
    "python tag": "a: !!python/object:os.system ls\n",
    "duplicate": "a:\n  b: 1\n  c:\n    - {d: 1, d: 2}\n",
    "duplicate top": "a: 1\nb: 2\na: 3\n",
    "syntax": "a: [1, 2\nb: 3\n",
    "timestamp bad": "a: 2024-13-45\n",
}


def _same(a, b, where="") -> None:
    assert type(a) is type(b), (where, type(a), type(b))
    if isinstance(a, float) and math.isnan(a):
        assert math.isnan(b), where
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        assert getattr(a, "line", None) == getattr(b, "line", None), where
        assert getattr(a, "key_lines", None) == getattr(b, "key_lines", None), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        assert getattr(a, "line", None) == getattr(b, "line", None), where
        assert getattr(a, "item_lines", None) == getattr(b, "item_lines", None), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    else:
        assert a == b, (where, a, b)


def _outcome(fn):
    try:
        return "ok", fn()
    except yamlio._DuplicateKey as e:
        return "duplicate", (e.line, e.field())
    except Exception as e:  # noqa: BLE001 - the same exception, whatever it is
        return type(e).__name__, str(e)


def _compare(text, loader):
    def fast():
        try:
            return yamlio._stream_load(text, loader)
        except yamlio._Unusual:
            return yaml.load(text, Loader=loader)  # noqa: S506 - what _parse does

    got = _outcome(fast)
    want = _outcome(lambda: yaml.load(text, Loader=loader))  # noqa: S506 - SafeLoader subclasses
    if got[0] == want[0] == "ok":
        _same(got[1], want[1])
    elif want[0] != "duplicate" and got[0] == "duplicate":
        # found while streaming, before a later syntax error the composer reports first
        assert "Error" in want[0], (got, want)
    else:
        assert got == want


@pytest.mark.parametrize("loader", LOADERS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_files_load_as_with_pyyaml(path, loader):
    _compare(path.read_text(encoding="utf-8"), loader)


@pytest.mark.parametrize("loader", LOADERS, ids=lambda c: c.__name__)
@pytest.mark.parametrize("name", sorted(SNIPPETS))
def test_snippets_load_as_with_pyyaml(name, loader):
    _compare(SNIPPETS[name], loader)


def test_unusual_documents_are_left_to_pyyaml():
    for name in ("anchors", "tags", "two documents", "complex key", "quoted merge key", "python tag"):
        with pytest.raises(yamlio._Unusual):
            yamlio._stream_load(SNIPPETS[name], yamlio._Loader)


def test_a_duplicate_is_found_without_parsing_the_rest():
    """The streaming loader stops at the duplicate: the syntax error after it is never reached."""
    text = "a:\n  b: 1\n  b: 2\nc: [unclosed\n"
    with pytest.raises(ConfigError) as info:
        yamlio.parse_yaml_text(text, "d.yaml")
    assert (info.value.line, info.value.field) == (3, "a.b")


ODD_SCALARS = ["0", "-0", "+0", "+.5", "-1.", "+1.e5", "007", "08", "09", "1_0", "1.", ".5", "-.5", "+1.5", "1.5e3", "1e3", "1E-3",
               "0x1F", "0o17", "0b101", "1:30", "1:30.5", ".inf", "-.inf", ".NaN", "~", "", "null", "Null", "NULL",
               "true", "True", "y", "Y", "n", "yes", "ON", "off", "abc", "_x", "x_1", "2024-01-02",
               "2001-12-14t21:59:43.10-05:00", "=", "<<", "1.0.0", "+", "-", ".", "1e", "12abc", "\u0663",
               "\uff11\uff12", "1.5 ", "Fz_N", "UAFc", "-1.0e+300", "123456789012345678901234567890"]


def _all_scalars():
    out = set(ODD_SCALARS)
    for p in FILES:
        try:
            for ev in yaml.parse(p.read_text(encoding="utf-8"), Loader=yaml.SafeLoader):
                if isinstance(ev, yaml.ScalarEvent) and ev.style is None:
                    out.add(ev.value)
        except yaml.YAMLError:
            pass
    return sorted(out)


def test_scalar_shortcuts_agree_with_pyyaml():
    """The tags of _QuickResolver and the values of the loader's plain-scalar fast path are
    PyYAML's own (its Resolver and SafeConstructor, with the YAML 1.2 float rule added)."""
    loader = yamlio._Loader("")
    ref_resolve = yaml.SafeLoader.resolve  # the plain Resolver.resolve, on the same resolvers
    values = _all_scalars()
    assert len(values) > 200
    for v in values:
        tag = ref_resolve(loader, yaml.ScalarNode, v, (True, False))
        assert loader.resolve(yaml.ScalarNode, v, (True, False)) == tag, v
        if tag in yamlio._PLAIN_TAGS and v != "<<":
            node = yaml.ScalarNode(tag, v)
            want = loader.construct_object(node)
            ev = yaml.ScalarEvent(None, None, (True, False), v, style=None)
            got = yamlio._construct_scalar(loader, loader.resolve, yaml.ScalarNode, ev)
            assert type(got) is type(want) and (got == want or (got != got and want != want)), (v, got, want)
