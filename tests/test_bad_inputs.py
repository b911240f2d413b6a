"""The bad-input corpus (tests/bad_inputs/): every broken model file or test sequence must fail
with ONE ConfigError (never another exception) whose message names the file, the offending YAML
line, the field path and says what was found and what was expected. The CLI turns it into exit
status 2 and one line on stderr, with the traceback only under --debug.

tests/bad_inputs/README.md describes the corpus; expected.yaml holds the expectation of each case.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from virtual_kc.errors import ConfigError
from virtual_kc.kc.sequence_file import load_sequence, sequence_from_text
from virtual_kc.model.loading import load_model, model_from_text

REPO = Path(__file__).resolve().parents[1]
CORPUS = REPO / "tests" / "bad_inputs"
MARKER = "# <-- error"
EXPECTED = yaml.safe_load((CORPUS / "expected.yaml").read_text(encoding="utf-8"))
CASES = sorted(EXPECTED)
MESSAGE = re.compile(r"^(?P<file>.+?)(?::(?P<line>\d+))?: (?P<field>\S.*?): found (?P<found>.+); expected (?P<exp>.+)$")


def _load(kind: str, path: Path):
    """What `virtual-kc validate --kind KIND` does with a file."""
    if kind == "model":
        return load_model(str(path))
    seq = load_sequence(str(path))
    model = seq.load_model()
    seq.check_model(model)
    return seq


def _expected_line(name: str):
    exp = EXPECTED[name]
    if "line" in exp:
        return exp["line"]
    text = (CORPUS / name).read_text(encoding="utf-8")
    marked = [i for i, ln in enumerate(text.splitlines(), 1) if MARKER in ln]
    assert len(marked) == 1, f"{name}: mark the offending line with {MARKER!r} or give line: in expected.yaml"
    return marked[0]


def _error(name: str) -> ConfigError:
    exp = EXPECTED[name]
    with pytest.raises(ConfigError) as info:  # any other exception fails the test as it is
        _load(exp["kind"], CORPUS / name)
    return info.value


# ------------------------------------------------------------------------------------------------
# The corpus itself
# ------------------------------------------------------------------------------------------------
def test_corpus_is_complete_and_large_enough():
    files = sorted(p.name for p in CORPUS.glob("*.yaml") if p.name != "expected.yaml")
    assert files == CASES, "every corpus file needs an entry in expected.yaml, and every entry a file"
    kinds = [EXPECTED[n]["kind"] for n in CASES]
    assert set(kinds) <= {"model", "sequence"}
    assert kinds.count("model") >= 40 and kinds.count("sequence") >= 20
    for n in CASES:
        assert set(EXPECTED[n]) <= {"kind", "field", "fragment", "line", "file", "known_gap"}, n
        assert EXPECTED[n]["fragment"].strip(), n


# ------------------------------------------------------------------------------------------------
# Every case: a ConfigError that names file, field and what is wrong
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", CASES)
def test_bad_input_raises_config_error(name):
    exp = EXPECTED[name]
    e = _error(name)
    msg = str(e)
    assert "\n" not in msg, "one line, so the CLI can print it as is"
    m = MESSAGE.match(msg)
    assert m, f"not 'file:line: field: found X; expected Y': {msg}"
    # the file: the case itself, or the file the error is really in (a sequence's model)
    want_file = CORPUS / exp.get("file", name)
    assert Path(e.file).resolve() == want_file.resolve(), msg
    assert m["file"] == e.file
    assert e.field == exp["field"] and m["field"] == exp["field"], msg
    assert exp["fragment"] in msg, msg
    assert e.found and e.expected, msg


def _line_params():
    out = []
    for n in CASES:
        gap = EXPECTED[n].get("known_gap")
        out.append(pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=gap)) if gap else n)
    return out


@pytest.mark.parametrize("name", _line_params())
def test_bad_input_names_the_offending_line(name):
    e = _error(name)
    line = _expected_line(name)
    assert e.line == line, f"{e} (expected line {line})"
    assert str(e).startswith(f"{e.file}:{line}: "), str(e)


@pytest.mark.parametrize("name", [n for n in CASES if EXPECTED[n]["kind"] == "model"])
def test_model_from_text_agrees_with_load_model(name):
    """The fuzz tests use model_from_text: it must report exactly what load_model reports."""
    path = CORPUS / name
    with pytest.raises(ConfigError) as a:
        load_model(str(path))
    with pytest.raises(ConfigError) as b:
        model_from_text(path.read_text(encoding="utf-8"), a.value.file)
    assert str(a.value) == str(b.value)


# ------------------------------------------------------------------------------------------------
# What the loader must accept (regressions of loader fixes made for this corpus)
# ------------------------------------------------------------------------------------------------
DW = (REPO / "config" / "double_wishbone.yaml").read_text(encoding="utf-8")


def test_yaml_1_2_exponent_floats_are_numbers():
    # PyYAML alone reads 1e5 and 1.0e5 as text (YAML 1.1 needs 1.0e+5)
    text = DW.replace("rate: 5000}", "rate: 5e3}").replace("    ry: 30000\n    rz: 30000\n  wheel_side:",
                                                          "    ry: 3.0e4\n    rz: 3E4\n  wheel_side:")
    assert text.count("5e3") == 1 and text.count("3.0e4") == 1
    m = model_from_text(text, "exp.yaml")
    ref = model_from_text(DW, "dw.yaml")
    assert m.spring_rod("trackrod").axial(1.0) == ref.spring_rod("trackrod").axial(1.0) == 5000.0
    assert [c(1.0) for c in m.bushing("UAFc").curves] == [c(1.0) for c in ref.bushing("UAFc").curves]
    s = sequence_from_text("name: s\nphases:\n  - name: p\n    sweep: {Fy_N: {from: -4e3, to: 4.0e3, steps: 3}}\n",
                           "s.yaml")
    assert [st.inputs["Fy_N"] for st in s.steps()] == [-4000.0, 0.0, 4000.0]


def test_yaml_merge_keys_may_be_overridden():
    text = DW.replace("  chassis_side:\n", "  chassis_side: &cs\n").replace(
        "  wheel_side:\n    x: 1000\n    y: 2000\n    z: 3000\n", "  wheel_side:\n    <<: *cs\n")
    assert "<<: *cs" in text
    m = model_from_text(text, "merge.yaml")
    ref = model_from_text(DW, "dw.yaml")
    for b in ("UAW", "LAW", "UAFc"):
        assert [c(1.0) for c in m.bushing(b).curves] == [c(1.0) for c in ref.bushing(b).curves]
    # a key written twice in the same mapping is still a duplicate, merged or not
    dup = text.replace("    <<: *cs\n    rx: 150\n", "    <<: *cs\n    rx: 150\n    rx: 160\n")
    with pytest.raises(ConfigError, match=r"merge\.yaml:\d+: bushing_types\.wheel_side\.rx: found the key 'rx' a second time"):
        model_from_text(dup, "merge.yaml")


def test_huge_rack_axis_is_normalised_not_zeroed():
    m = model_from_text(DW.replace("rack: {axis: [0, 1, 0]}", "rack: {axis: [0, 1.0e+300, 0]}"), "r.yaml")
    assert list(m.rack_axis) == [0.0, 1.0, 0.0]


# ------------------------------------------------------------------------------------------------
# The command line: exit status 2, one line on stderr, a traceback only with --debug
# ------------------------------------------------------------------------------------------------
def _cli(*args, cwd=None):
    exe = Path(sys.executable).with_name("virtual-kc")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "virtual_kc.cli"]
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    return subprocess.run(cmd + list(args), capture_output=True, text=True, timeout=120, cwd=cwd or REPO, env=env)


def _check_one_line(r, name):
    assert r.returncode == 2, (r.returncode, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr
    assert lines[0].startswith("virtual-kc: error: "), lines[0]
    assert name in lines[0]
    return lines[0]


@pytest.mark.parametrize("name", ["typo_stifness.yaml", "seq_steps_zero.yaml"])
def test_cli_validate_bad_file(name):
    kind = EXPECTED[name]["kind"]
    line = _check_one_line(_cli("validate", str(CORPUS / name)), name)
    assert f"{name}:{_expected_line(name)}: {EXPECTED[name]['field']}: found " in line
    assert EXPECTED[name]["fragment"] in line
    debug = _cli("validate", "--kind", kind, "--debug", str(CORPUS / name))
    assert debug.returncode == 2
    assert "Traceback" in debug.stderr and "ConfigError" in debug.stderr


def test_cli_run_bad_sequence(tmp_path):
    name = "seq_unknown_input.yaml"
    out = tmp_path / "run"
    line = _check_one_line(_cli("run", "--sequence", str(CORPUS / name), "--out", str(out), cwd=tmp_path), name)
    assert EXPECTED[name]["fragment"] in line
    assert not out.exists() or not any(out.iterdir()), "a bad sequence writes no run folder content"
    debug = _cli("run", "--sequence", str(CORPUS / name), "--out", str(out), "--debug", cwd=tmp_path)
    assert debug.returncode == 2 and "Traceback" in debug.stderr


@pytest.mark.parametrize("kind", ["model", "sequence"])
def test_cli_validate_whole_corpus(kind):
    """One process per kind over the whole corpus: one error line per file, each naming its file."""
    names = [n for n in CASES if EXPECTED[n]["kind"] == kind]
    r = _cli("validate", "--kind", kind, *[str(CORPUS / n) for n in names])
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == len(names), r.stderr
    assert r.stdout.strip() == ""
    for n, ln in zip(names, lines):
        assert ln.startswith("virtual-kc: error: "), ln
        assert EXPECTED[n].get("file", n) in ln and EXPECTED[n]["fragment"] in ln, (n, ln)


def test_missing_model_file_lists_the_bundled_models(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_model(str(tmp_path / "no_such_model.yaml"))
    e = info.value
    assert (e.line, e.field, e.found) == (None, "<file>", "no such model file")
    assert "double_wishbone.yaml" in e.expected and str(e).startswith(f"{tmp_path / 'no_such_model.yaml'}: <file>: ")


# ------------------------------------------------------------------------------------------------
# Large files: libyaml's parser, the same messages as the pure-Python one, a size limit
# ------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", CASES)
def test_pure_python_parser_gives_the_same_message(name, monkeypatch):
    """With libyaml (the default where PyYAML has it) and without it, word for word."""
    from virtual_kc.model import yamlio

    first = _error(name)
    monkeypatch.setattr(yamlio, "_CLoader", None)
    assert str(_error(name)) == str(first)


def _big_duplicate_model(path: Path, size: int) -> int:
    """config/double_wishbone.yaml with its hardpoint line TRw repeated until the file has about
    ``size`` bytes; returns the line of the first repetition."""
    line = "  TRw:  [100, 660, 450]    # trackrod, upright end\n"
    assert DW.count(line) == 1
    i = DW.index(line) + len(line)
    n = (size - len(DW)) // len(line)
    path.write_text(DW[:i] + line * n + DW[i:], encoding="utf-8")
    return DW[:i].count("\n") + 1


def test_five_megabyte_duplicate_key_is_named_with_its_line(tmp_path):
    from virtual_kc.model.yamlio import MAX_CONFIG_BYTES

    path = tmp_path / "big_duplicate.yaml"
    line = _big_duplicate_model(path, 5_000_000)
    assert 4_900_000 < path.stat().st_size <= min(5_000_000, MAX_CONFIG_BYTES)
    with pytest.raises(ConfigError) as info:
        load_model(str(path))
    e = info.value
    assert (e.file, e.line, e.field) == (str(path), line, "hardpoints.TRw"), str(e)
    assert "found the key 'TRw' a second time" in str(e)


def test_file_above_the_size_limit_is_refused_unread(tmp_path, monkeypatch):
    from virtual_kc.model import yamlio

    path = tmp_path / "too_big.yaml"
    with path.open("wb") as f:  # sparse: no 5 MB written; a valid model file up to the limit
        f.write(DW.encode())
        f.truncate(yamlio.MAX_CONFIG_BYTES + 1)
    monkeypatch.setattr(yamlio.Path, "read_text", lambda *a, **k: pytest.fail("the file was read"))
    with pytest.raises(ConfigError) as info:
        load_model(str(path))
    e = info.value
    assert (e.line, e.field) == (None, "<file>"), str(e)
    assert f"({yamlio.MAX_CONFIG_BYTES + 1} bytes)" in e.found and f"at most {yamlio.MAX_CONFIG_BYTES} bytes" in e.expected
    # the same limit for text given directly (model_from_text, sequence_from_text)
    with pytest.raises(ConfigError, match=r"big\.yaml: <file>: found a file of 5\.2 MB"):
        model_from_text(DW + "#" * yamlio.MAX_CONFIG_BYTES, "big.yaml")
    with pytest.raises(ConfigError, match=r"found a file of"):  # multi-byte characters count as bytes
        sequence_from_text("name: x\n# " + "\u00e9" * (yamlio.MAX_CONFIG_BYTES // 2), "s.yaml")


def test_table_of_too_many_points_is_refused_at_its_line(tmp_path):
    from virtual_kc.model.curves import MAX_TABLE_POINTS

    mp = (REPO / "config" / "macpherson.yaml").read_text(encoding="utf-8")
    old = "points: [[-6, -9000], [-3, -3600], [0, 0], [3, 3600], [6, 9000]]}"
    assert mp.count(old) == 1
    n = MAX_TABLE_POINTS + 1
    pts = ", ".join(f"[{(k - n // 2) / 100:.2f}, {(k - n // 2) * 15:d}]" for k in range(n))
    path = tmp_path / "long_table.yaml"
    path.write_text(mp.replace(old, f"points: [{pts}]}}"), encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_model(str(path))
    e = info.value
    assert e.line == mp[: mp.index(old)].count("\n") + 1, str(e)
    assert e.field == "bushing_types.top_mount.z.points" and f"a table of {n} points" in str(e), str(e)
    assert f"at most {MAX_TABLE_POINTS} points" in str(e)
