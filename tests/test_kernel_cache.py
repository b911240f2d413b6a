"""numba's cache of the solver kernel (virtual_kc/solver/kernel_cache.py) and what a run says
while the kernel compiles. No test here compiles the kernel (~30 s): a fresh cache is an empty
NUMBA_CACHE_DIR that is only looked at; the colcon build of tests/test_install_layout.py checks
that an install compiled at build time loads every kernel without compiling.
"""
from __future__ import annotations

import io
import json
import os
import subprocess
import sys

import pytest

from virtual_kc import cli
from virtual_kc.apps import run as run_mod
from virtual_kc.apps.run import Progress
from virtual_kc.apps import kernel_cache
from virtual_kc.solver import kernel

pytestmark = pytest.mark.skipif(not kernel.AVAILABLE, reason="numba is not installed")


def _fresh_process(code: str, cache_dir) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir))
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=env)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_an_empty_cache_is_reported_as_compile(tmp_path):
    out = _fresh_process("import json; from virtual_kc.apps import kernel_cache as kc; "
                         "print(json.dumps([kc.state(), kc.compile_note(), kc.cache_dir()]))", tmp_path / "nc")
    state, note, where = out
    assert state == "compile" and note == kernel_cache.COMPILE_NOTE
    assert "compiling the solver kernel, once" in note
    # numba's user-provided location: <NUMBA_CACHE_DIR>/<folder>_<sha1 of the folder's path>
    assert where.startswith(str(tmp_path / "nc" / "solver_")), where


def test_a_loaded_kernel_needs_no_note():
    from virtual_kc import LoadCase, load_model, solve

    m = load_model("double_wishbone.yaml")
    assert solve(m, LoadCase.at_wheel(m, (0.0, 0.0, 4709.0))).converged
    # this process compiled or loaded every entry point a run uses? newton at least; and the
    # others once a run used them (the warm-up calls them all)
    kernel_cache.warm_up()
    assert kernel_cache.state() == "loaded" and kernel_cache.compile_note() is None
    stats = kernel_cache.compile_stats()
    assert set(kernel_cache.ENTRY_POINTS) <= set(stats)
    for name in kernel_cache.ENTRY_POINTS:
        assert stats[name]["signatures"] >= 1, (name, stats[name])


def test_progress_note_is_drawn_and_then_covered():
    buf = io.StringIO()
    bar = Progress(3, True, buf)
    bar.note(kernel_cache.COMPILE_NOTE)
    assert buf.getvalue().startswith("\r[") and kernel_cache.COMPILE_NOTE in buf.getvalue()
    note_len = len(buf.getvalue()) - 1

    class Step:
        label, converged = "static", True

    bar.update(Step())
    last = buf.getvalue().rsplit("\r", 1)[1]
    assert "1/3 static" in last and len(last) >= note_len, "the note's tail would stay on the line"
    quiet = io.StringIO()
    Progress(3, False, quiet).note("x")
    assert quiet.getvalue() == ""


def test_virtual_kc_run_says_it_compiles_on_the_progress_line(tmp_path, monkeypatch, capfd):
    monkeypatch.setattr(kernel_cache, "state", lambda: "compile")
    assert cli.main(["run", "--sequence", "steer", "--out", str(tmp_path / "r"), "--no-mcap", "--no-rerun",
                     "--no-plots", "--progress", "on"]) == 0
    err = capfd.readouterr().err
    assert kernel_cache.COMPILE_NOTE in err
    assert err.index(kernel_cache.COMPILE_NOTE) < err.index("1/50"), "said before the first step"


def test_no_note_with_a_warm_kernel_or_the_numpy_solver(monkeypatch):
    monkeypatch.setattr(kernel_cache, "state", lambda: "cached")
    assert run_mod.kernel_compile_note() is None
    monkeypatch.setattr(kernel_cache, "state", lambda: "compile")
    from virtual_kc.solver.newton import SolverOptions

    assert run_mod.kernel_compile_note(SolverOptions(compiled=False)) is None
    assert run_mod.kernel_compile_note(SolverOptions()) == kernel_cache.COMPILE_NOTE
