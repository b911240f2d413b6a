"""Every example command of the README and docs/*.md (issue 26, item 8): extracted from their
fenced shell blocks (```sh, bash, shell, console), each checked in one well-defined way, so that
no command the docs show goes stale.

How each command is checked (:func:`_kind`):

``run``
    a ``virtual-kc`` command without placeholders: run as written by the installed executable,
    in a fresh working folder (its ``runs/`` there), exit code 0.
``synopsis``
    a usage line (``[--out DIR]``, ``a|b``, or an upper-case placeholder such as ``RUNDIR``,
    ``STUDY.yaml``): every ``--option`` it names is in that command's ``--help``.
``rig``
    ``rig ...`` and ``ros2 run virtual_kc rig ...``: they need a ROS graph and wait for
    subscribers or run until Ctrl-C (tests/test_rig_node.py and test_live_rig.py run the rig
    itself); here their arguments must parse with the rig's own parser, and every ``-p NAME:=``
    must be a rig parameter.
``topic``
    ``ros2 topic echo TOPIC`` needs a ROS install (the venv has no ``ros2`` command line): the
    topic must be one the rig publishes.
``make``
    every target must be a Makefile target and every ``VAR=`` a variable the Makefile reads
    (``make test`` is what this suite is; ``make bench`` takes 14 minutes).
``example``
    ``python examples/X.py ...`` (benches against a running rig): every option it passes is in
    the script's ``--help``.
``python -m benchmarks``
    run as written (it only prints a stored results file).
``install``
    the from-source install steps (``source /opt/ros/...``, ``git clone``, ``rosdep``, ``colcon``,
    ``pip install``, ``mkdir``, ``cd``): need a ROS 2 install and the network;
    tests/test_install_layout.py builds and checks the colcon install instead. Skipped here.

A command that fits none of these fails the test: a new kind of example needs its check here.
"""
from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
DOCS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
SHELL_LANGS = ("sh", "bash", "shell", "console")
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```", re.M | re.S)
PLACEHOLDER = re.compile(r"^(?:[A-Z][A-Z0-9_]*(?:\.yaml|/\w+)?|<[^>]+>)$")  # DIR, STUDY.yaml, RUNDIR/bag, <x>
BIN = Path(sys.executable).parent
INSTALL_WORDS = ("source", "git", "rosdep", "colcon", "pip", "mkdir", "cd")


def doc_commands() -> list:
    """``(file, line, command)`` of every command in the shell blocks, continuation lines (an
    indented line under a command) joined to their command, comments kept out."""
    out = []
    for path in DOCS:
        text = path.read_text(encoding="utf-8")
        for m in FENCE.finditer(text):
            if m.group(1) not in SHELL_LANGS:
                continue
            first = text[:m.start(2)].count("\n") + 1
            BLOCK_OF_LINE[path.name, first] = (path.name, first)
            commented = False  # the previous line ended with a comment: it was complete
            for k, raw in enumerate(m.group(2).splitlines()):
                line = raw.split("  #")[0].split(" # ")[0].rstrip()
                if not line.strip() or line.lstrip().startswith("#"):
                    continue
                if raw[:1].isspace() and out and out[-1][0] == path.name:
                    f, n, prev = out[-1]
                    if commented:  # more options of the same command: a usage line of its own
                        out.append((f, first + k, " ".join(prev.split()[:2]) + " " + line.strip()))
                    else:
                        out[-1] = (f, n, prev + " " + line.strip())
                else:
                    out.append((path.name, first + k, line.strip()))
                commented = line != raw.rstrip()
    return out


BLOCK_OF_LINE = {}  # (file, first line of a shell block) -> its id
COMMANDS = doc_commands()


def _block(c) -> tuple:
    """The shell block a command stands in: (file, the block's first line)."""
    f, n, _ = c
    return max((b for b in BLOCK_OF_LINE if b[0] == f and b[1] <= n), key=lambda b: b[1])



def _words(cmd: str) -> list:
    w = shlex.split(re.sub(r"\$\([^)]*\)", "CMD", cmd), comments=True)  # a $(...) substitution: one word
    if w and w[-1] == "&":
        w = w[:-1]
    return w


def _kind(cmd: str) -> str:
    w = _words(cmd)
    if not w:
        return "empty"
    if w[0] in INSTALL_WORDS:
        return "install"
    if w[0] == "make":
        return "make"
    if w[:3] == ["ros2", "run", "virtual_kc"] and w[3:4] == ["rig"] or w[0] == "rig":
        return "rig"
    if w[:3] == ["ros2", "topic", "echo"]:
        return "topic"
    if w[0] in ("python", "python3") and len(w) > 1 and w[1].startswith("examples/"):
        return "example"
    if w[0].endswith("python") and w[1:3] == ["-m", "benchmarks"]:
        return "benchmarks"
    if w[0] == "virtual-kc":
        synopsis = any(t.startswith("[") or t.endswith("]") or "|" in t or PLACEHOLDER.match(t) for t in w[1:])
        return "synopsis" if synopsis else "run"
    return "unknown"


RUN_BLOCKS = {}  # block -> its run-kind commands, in order: a block's commands build on each other
for _c in COMMANDS:
    if _kind(_c[2]) == "run":
        RUN_BLOCKS.setdefault(_block(_c), []).append(_c)


def _id(c):
    return f"{c[0]}:{c[1]}"


def test_the_docs_have_commands_of_every_kind_and_none_unknown():
    kinds = {}
    for f, n, cmd in COMMANDS:
        kinds.setdefault(_kind(cmd), []).append(f"{f}:{n}: {cmd}")
    assert "unknown" not in kinds, "a doc command no check covers: " + "; ".join(kinds["unknown"])
    assert {"run", "synopsis", "rig", "topic", "make", "example", "install"} <= set(kinds), sorted(kinds)
    assert len(kinds["run"]) >= 8


def _help(words) -> str:
    r = subprocess.run([str(BIN / words[0]), *words[1:], "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return r.stdout


def _options(words) -> list:
    return [re.split(r"[=\]]", t.strip("["))[0] for t in words if t.strip("[").startswith("--")]


@pytest.mark.slow
@pytest.mark.parametrize("block", sorted(RUN_BLOCKS), ids=lambda b: f"{b[0]}:{b[1]}")
def test_the_virtual_kc_commands_of_a_docs_block_run(block, tmp_path):
    """The ``virtual-kc`` commands of one shell block, in order, in one fresh folder (a block's
    commands build on each other: a run folder, then its comparison) that has the repository's
    ``examples/`` as the docs' commands, written from the repository's root, expect."""
    (tmp_path / "examples").symlink_to(REPO / "examples", target_is_directory=True)
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    for f, n, cmd in RUN_BLOCKS[block]:
        w = _words(cmd)
        r = subprocess.run([str(BIN / w[0]), *w[1:]], cwd=tmp_path, env=env, stdin=subprocess.DEVNULL,
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, f"{f}:{n}: {cmd}\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
        if w[1] == "study":  # docs/studies.md: how to read the dataset with what the venv has
            _read_study_dataset(next(tmp_path.glob("runs/study-*")))


def _read_study_dataset(folder: Path):
    """The Parquet reading docs/studies.md gives for the venv, run as written in the folder."""
    text = (REPO / "docs" / "studies.md").read_text(encoding="utf-8")
    m = re.search(r"`(pyarrow\.parquet\.read_table\(\"variants\"\)\.to_pylist\(\))`", text)
    assert m, "docs/studies.md: no pyarrow reading of the dataset"
    code = f"import os, pyarrow.parquet; os.chdir({str(folder)!r}); rows = {m.group(1)}; print(len(rows))"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and int(r.stdout) > 0, r.stderr
    if "pandas" in text:  # named only as what is not in the venv
        assert "pandas is not in the venv" in text
        with pytest.raises(ImportError):
            __import__("pandas")


@pytest.mark.parametrize("doc", [c for c in COMMANDS if _kind(c[2]) == "synopsis"], ids=_id)
def test_a_usage_line_of_the_docs_names_real_options(doc):
    f, n, cmd = doc
    w = _words(cmd)
    sub = [w[0], w[1]]
    text = _help(sub)
    for opt in _options(w[2:]):
        assert re.search(rf"(^|[\s,\[]){re.escape(opt)}\b", text), f"{f}:{n}: {opt} is not an option of {' '.join(sub)}"


@pytest.mark.parametrize("doc", [c for c in COMMANDS if _kind(c[2]) == "rig"], ids=_id)
def test_a_rig_command_of_the_docs_parses(doc):
    from virtual_kc.ros import strip_ros_args
    from virtual_kc.ros.rig import PARAMETERS, build_parser
    f, n, cmd = doc
    w = _words(cmd)
    args = w[4:] if w[0] == "ros2" else w[1:]
    if any("[" in t for t in args):  # a usage line: its options must be the rig's
        text = build_parser().format_help()
        for opt in _options(args):
            assert opt in text, f"{f}:{n}: {opt}"
        return
    build_parser().parse_args(strip_ros_args(args))  # SystemExit(2) on an unknown option
    for i, t in enumerate(args):
        if t == "-p":
            name = args[i + 1].split(":=")[0]
            assert name in PARAMETERS, f"{f}:{n}: -p {name} is not a rig parameter"


def test_a_topic_the_docs_echo_is_one_the_rig_publishes():
    from virtual_kc.model.loading import load_model
    from virtual_kc.sinks.ros_messages import layout_of_model
    from virtual_kc.sinks.ros_topics import topic_specs
    topics = {"/virtual_kc/" + s.name for s in topic_specs(**layout_of_model(load_model("double_wishbone.yaml")))}
    echoed = [(f, n, _words(c)[3]) for f, n, c in COMMANDS if _kind(c) == "topic"]
    assert echoed
    for f, n, t in echoed:
        assert t in topics, f"{f}:{n}: {t} is not a topic of the rig ({sorted(topics)})"
    # `ros2` is not in the venv: where the docs show it, the text before the block says so
    for f, n, cmd in COMMANDS:
        if _words(cmd)[0] == "ros2" and _kind(cmd) != "install":
            path = REPO / f if f == "README.md" else REPO / "docs" / f
            before = " ".join("\n".join(path.read_text(encoding="utf-8").splitlines()[max(0, n - 12):n]).split())
            assert "ROS 2" in before and "install" in before and ("venv" in before or "colcon" in before), \
                f"{f}:{n}: {cmd}: say that it needs a ROS 2 install"


def test_the_axle_roll_centre_channels_the_docs_name_are_there():
    """docs/geometry_metrics.md on the axle roll centre names the channels it is reported in."""
    from virtual_kc.model.loading import load_model
    from virtual_kc import LoadCase, solve
    text = (REPO / "docs" / "geometry_metrics.md").read_text(encoding="utf-8")
    para = text[text.index("**Roll centre**"):text.index("**Anti-features**")]
    assert "not wired" not in para
    named = re.findall(r"`(axle_roll_centre_\w+)`", para)
    assert named
    ch = solve(load_model("double_wishbone_axle.yaml"), LoadCase.zero()).channels
    for c in named:
        assert c in ch and abs(ch[c]) < 1e4, c


def test_make_commands_of_the_docs_name_real_targets_and_variables():
    mk = (REPO / "Makefile").read_text(encoding="utf-8")
    targets = set(re.findall(r"^([A-Za-z][\w-]*):", mk, re.M))
    variables = set(re.findall(r"^([A-Z]+)\s*[?:]?=", mk, re.M))
    seen = 0
    for f, n, cmd in COMMANDS:
        if _kind(cmd) != "make":
            continue
        for t in _words(cmd)[1:]:
            seen += 1
            if "=" in t:
                assert t.split("=")[0] in variables, f"{f}:{n}: make variable {t}"
            else:
                assert t in targets, f"{f}:{n}: make target {t}"
    assert seen >= 5


@pytest.mark.parametrize("doc", [c for c in COMMANDS if _kind(c[2]) == "example"], ids=_id)
def test_an_example_script_of_the_docs_takes_the_options_shown(doc):
    f, n, cmd = doc
    w = _words(cmd)
    script = REPO / w[1]
    assert script.is_file(), f"{f}:{n}: {w[1]}"
    r = subprocess.run([sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    for opt in _options(w[2:]):
        assert opt in r.stdout, f"{f}:{n}: {opt} is not an option of {w[1]}"


@pytest.mark.parametrize("doc", [c for c in COMMANDS if _kind(c[2]) == "benchmarks"], ids=_id)
def test_a_benchmarks_command_of_the_docs_runs(doc):
    f, n, cmd = doc
    w = _words(cmd)
    r = subprocess.run([sys.executable, *w[1:]], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip(), f"{f}:{n}: {r.stderr[-2000:]}"


def test_run_help_names_the_files_the_run_writes(tmp_path):
    """``--no-mcap`` names the bag's real file (a run without it writes bag/bag_0.mcap)."""
    text = _help(["virtual-kc", "run"])
    assert "bag/bag_0.mcap" in " ".join(text.split()) and "run.mcap" not in text
    r = subprocess.run([str(BIN / "virtual-kc"), "run", "-s", "lateral", "--out", str(tmp_path / "r"), "--no-rerun",
                        "--no-plots"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "r" / "bag" / "bag_0.mcap").is_file()


def test_version_is_the_package_version():
    import xml.etree.ElementTree as ET
    want = ET.parse(REPO / "package.xml").getroot().findtext("version")
    r = subprocess.run([str(BIN / "virtual-kc"), "--version"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0 and r.stdout.strip() == f"virtual-kc {want}"
    from importlib.metadata import version
    assert version("virtual_kc") == want  # setup.py's, made from package.xml
