"""Build the package with the real colcon and check the installed ROS 2 layout.

A copy of the package goes into <tmp>/ws/src/virtual_kc, `colcon build --packages-select
virtual_kc` runs in <tmp>/ws, and the tests check what `ros2 run virtual_kc rig` and
get_package_share_directory("virtual_kc") rely on. colcon is the one of this interpreter's
environment (the venv of `make venv`), so the installed scripts get this interpreter's shebang.
"""
import os
import re
import shlex
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PKG = "virtual_kc"
COPIED = ["package.xml", "setup.py", "setup.cfg", "resource", "virtual_kc", "config",
          "test_sequences", "foxglove", "studies", "README.md"]
KINDS = ("config", "test_sequences", "studies")
EXECUTABLES = ("rig", "replay", "virtual-kc")


def _yaml_names(folder: Path):
    return sorted(p.name for p in folder.glob("*.yaml") if p.is_file()) if folder.is_dir() else []


@pytest.fixture(scope="module")
def ws(tmp_path_factory):
    """A colcon workspace with the package built; returns a dict of useful paths."""
    return _built_workspace(tmp_path_factory.mktemp("colcon"))


def _built_workspace(root, *build_args):
    """A copy of the package in ``root``/ws/src, built there by colcon with ``build_args``."""
    ws = root / "ws"
    src = ws / "src" / PKG
    src.mkdir(parents=True)
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info", ".pytest_cache")
    for name in COPIED:
        s = REPO / name
        if s.is_dir():
            shutil.copytree(s, src / name, ignore=ignore)
        elif s.is_file():
            shutil.copy2(s, src / name)
    # With no YAML in the repo yet, a throwaway file in the COPY proves the globbing works.
    throwaway = {}
    for kind in KINDS:
        (src / kind).mkdir(exist_ok=True)
        if not _yaml_names(src / kind):
            (src / kind / f"zz_layout_probe_{kind}.yaml").write_text("probe: true\n")
            throwaway[kind] = True

    colcon = Path(sys.executable).parent / "colcon"
    assert colcon.is_file(), f"colcon not found next to {sys.executable}; run `make venv`"
    env = dict(os.environ)
    # NUMBA_CACHE_DIR, VIRTUAL_KC_NO_KERNEL_CACHE: the build compiles the solver kernel into the
    # installed package's own numba cache (setup.py install_lib)
    for var in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH", "CMAKE_PREFIX_PATH", "COLCON_DEFAULTS_FILE",
                "NUMBA_CACHE_DIR", "VIRTUAL_KC_NO_KERNEL_CACHE"):
        env.pop(var, None)
    env["COLCON_HOME"] = str(root / "colcon_home")  # ignore the user's colcon defaults
    proc = subprocess.run(
        [str(colcon), "--log-base", "log", "build", "--packages-select", PKG, *build_args,
         "--event-handlers", "console_cohesion+", "summary+"],
        cwd=ws, env=env, stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=600)
    output = proc.stdout + proc.stderr
    assert proc.returncode == 0, f"colcon build failed (rc={proc.returncode}):\n{output}"
    return {"root": root, "ws": ws, "src": src, "install": ws / "install" / PKG,
            "output": output, "env": env, "throwaway": throwaway}


def _sourced(ws, command, cwd=None, timeout=60):
    """Run `command` in bash after sourcing the workspace's install/setup.bash."""
    setup = ws["ws"] / "install" / "setup.bash"
    script = f"source {shlex.quote(str(setup))} && {command}"
    return subprocess.run(["bash", "-c", script], cwd=cwd or ws["ws"], env=ws["env"],
                          stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=timeout)


def test_colcon_used_no_implicit_fallbacks(ws):
    # colcon-ros warns and installs these itself when setup.py forgets them
    assert "doesn't explicitly install" not in ws["output"], ws["output"]


def test_executables_in_lib_package_dir(ws):
    libdir = ws["install"] / "lib" / PKG
    for exe in EXECUTABLES:
        path = libdir / exe
        assert path.is_file(), f"{path} missing; lib/{PKG} has {sorted(os.listdir(libdir))}"
        assert os.access(path, os.X_OK), f"{path} not executable"
        shebang = path.read_text().splitlines()[0]
        assert shebang.startswith("#!") and "python" in shebang, shebang
    assert not (ws["install"] / "bin").exists(), "scripts must go to lib/virtual_kc (setup.cfg)"


def test_ament_index_marker_and_package_xml(ws):
    share = ws["install"] / "share"
    assert (share / "ament_index" / "resource_index" / "packages" / PKG).is_file()
    installed = share / PKG / "package.xml"
    assert installed.is_file()
    assert installed.read_bytes() == (REPO / "package.xml").read_bytes()


@pytest.mark.parametrize("kind", KINDS)
def test_yaml_files_installed(ws, kind):
    expected = _yaml_names(ws["src"] / kind)
    assert expected, "the copy always has at least one YAML"
    assert _yaml_names(ws["install"] / "share" / PKG / kind) == expected


def test_foxglove_layout_installed(ws):
    installed = ws["install"] / "share" / PKG / "foxglove" / "virtual_kc.json"
    assert installed.read_bytes() == (REPO / "foxglove" / "virtual_kc.json").read_bytes()


def test_python_package_installed(ws):
    found = list(ws["install"].glob(f"lib/python3*/*-packages/{PKG}/resources.py"))
    assert len(found) == 1, sorted(str(p) for p in ws["install"].rglob("resources.py"))
    # package data: the rig's Fast DDS profile (virtual_kc/ros/discovery.py), the same bytes
    xml = list(ws["install"].glob(f"lib/python3*/*-packages/{PKG}/ros/fastdds_participant.xml"))
    assert len(xml) == 1 and xml[0].read_bytes() == (REPO / PKG / "ros" / "fastdds_participant.xml").read_bytes()
    # and the K&C map FMU's C source, which export-fmu compiles (virtual_kc/maps/fmu.py)
    c = list(ws["install"].glob(f"lib/python3*/*-packages/{PKG}/maps/kc_fmu.c"))
    assert len(c) == 1 and c[0].read_bytes() == (REPO / PKG / "maps" / "kc_fmu.c").read_bytes()
    h = list(ws["install"].glob(f"lib/python3*/*-packages/{PKG}/maps/kc_solve.h"))
    assert len(h) == 1 and h[0].read_bytes() == (REPO / PKG / "maps" / "kc_solve.h").read_bytes()


def test_versions_agree(ws):
    """package.xml is the one source of the version: setup.py and virtual_kc/__init__.py write
    none of their own, the install's metadata carries it, and the installed package (where
    package.xml is not beside it) reports it."""
    xml_version = ET.parse(REPO / "package.xml").getroot().findtext("version")
    for f in (REPO / "setup.py", REPO / PKG / "__init__.py"):
        assert not re.search(r'(VERSION|__version__)\s*=\s*["\']', f.read_text()), f"{f}: a version of its own"
    meta = list(ws["install"].glob("lib/python3*/*-packages/*.egg-info/PKG-INFO"))
    assert meta and f"Version: {xml_version}" in meta[0].read_text()
    r = _sourced(ws, "cd / && python3 -c 'import virtual_kc; print(virtual_kc.__file__, virtual_kc.__version__)'")
    assert r.returncode == 0, r.stderr
    where, version = r.stdout.split()
    assert str(ws["install"]) in where and version == xml_version


def test_installed_rig_help(ws):
    rig = ws["install"] / "lib" / PKG / "rig"
    proc = _sourced(ws, f"{shlex.quote(str(rig))} --help")
    out = proc.stdout + proc.stderr
    if not (REPO / PKG / "ros" / "rig.py").is_file():
        out = f"(virtual_kc/ros/rig.py does not exist in the source tree yet)\n{out}"
    assert proc.returncode == 0, f"installed rig --help failed (rc={proc.returncode}):\n{out}"
    assert "usage:" in proc.stdout.lower(), out


@pytest.mark.parametrize("kind", KINDS)
def test_installed_resolver_uses_ament_index(ws, kind):
    name = _yaml_names(ws["src"] / kind)[0]
    bare = name[: -len(".yaml")]
    empty = ws["root"] / f"empty_cwd_{kind}"
    empty.mkdir()
    code = ("import virtual_kc, virtual_kc.resources as r; print(virtual_kc.__file__); "
            f"print(r.resolve_resource({bare!r}, {kind!r})); print(r.bundled_names({kind!r}))")
    proc = _sourced(ws, f"{shlex.quote(sys.executable)} -c {shlex.quote(code)}", cwd=empty)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    module_file, resolved, names = proc.stdout.strip().splitlines()[-3:]
    # the installed copy, not this checkout, and the file from the install's share directory
    assert Path(module_file).is_relative_to(ws["install"]), module_file
    assert Path(resolved) == ws["install"] / "share" / PKG / kind / name
    assert name in names


def test_installed_side_process_and_fastdds_profile(ws):
    """From the colcon install (an empty working directory): the run's side process starts with
    the installed package, serves calls, and the installed discovery module finds its profile."""
    empty = ws["root"] / "empty_cwd_side"
    empty.mkdir()
    code = ("from virtual_kc.sinks.side_process import SideProcess\n"
            "with SideProcess(('virtual_kc.report.run_report',)) as side:\n"
            "    print(side.submit('virtual_kc.resources:resolve_resource', 'bounce', 'test_sequences').result())\n"
            "    setup = side.submit('virtual_kc.ros.discovery:plan_discovery', {}).result()\n"
            "    print(setup.profile_applied, setup.grace_s)\n")
    proc = _sourced(ws, f"{shlex.quote(sys.executable)} -c {shlex.quote(code)}", cwd=empty)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    resolved, applied = proc.stdout.strip().splitlines()[-2:]
    assert Path(resolved) == ws["install"] / "share" / PKG / "test_sequences" / "bounce.yaml"
    assert applied.split()[0] == "True", proc.stdout + proc.stderr


def _first_run_kernel_use(ws) -> dict:
    """A whole lateral run, the first of a fresh process from an empty folder of the sourced
    workspace: numba's dispatcher statistics, where the cache is, and its state before."""
    empty = ws["root"] / "empty_cwd_kernel"
    empty.mkdir()
    code = ("import json, tempfile\n"
            "import virtual_kc.apps.kernel_cache as kc\n"
            "before = kc.state()\n"
            "from virtual_kc.apps.run import run_sequence\n"
            "run_sequence('lateral', out_dir=tempfile.mkdtemp(), mcap=False, rerun=None, plots=False, progress=False)\n"
            "print(json.dumps({'before': before, 'dir': kc.cache_dir(), 'stats': kc.compile_stats()}))\n")
    proc = _sourced(ws, f"{shlex.quote(sys.executable)} -c {shlex.quote(code)}", cwd=empty, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    import json

    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_installed_package_finds_its_compiled_kernel(ws):
    """colcon build compiled the solver kernel into the install (setup.py install_lib): the first
    solve of a fresh process, a whole lateral run, loads every kernel from numba's cache in the
    installed package and compiles none (numba's dispatcher statistics, not a timing)."""
    out = _first_run_kernel_use(ws)
    site = list(ws["install"].glob(f"lib/python3*/*-packages/{PKG}"))
    assert len(site) == 1 and Path(out["dir"]) == site[0] / "solver" / "__pycache__", out["dir"]
    assert out["before"] == "cached", out
    stats = out["stats"]
    assert sum(k["cache_misses"] for k in stats.values()) == 0, f"compiled at run time: {stats}"
    assert stats["newton_kernel"]["cache_hits"] >= 1 and stats["jacobian_kernel"]["cache_hits"] >= 1, stats
    # the cache files are part of the install: colcon's record lists them (uninstall removes them)
    record = (ws["ws"] / "build" / PKG / "install.log").read_text().splitlines()
    assert any(line.endswith(".nbi") and "/solver/__pycache__/kernel.newton_kernel" in line for line in record)


def test_symlink_install_finds_its_compiled_kernel(tmp_path_factory):
    """``colcon build --symlink-install`` (setup.py develop: the package is imported from the
    build folder's link to the sources) compiles the kernel too (setup.py develop), into the
    sources' cache: the first run of the sourced workspace compiles nothing."""
    ws = _built_workspace(tmp_path_factory.mktemp("colcon_symlink"), "--symlink-install")
    out = _first_run_kernel_use(ws)
    assert Path(out["dir"]).resolve() == (ws["src"] / PKG / "solver" / "__pycache__").resolve(), out["dir"]
    assert out["before"] == "cached", out
    stats = out["stats"]
    assert sum(k["cache_misses"] for k in stats.values()) == 0, f"compiled at run time: {stats}"
    assert stats["newton_kernel"]["cache_hits"] >= 1, stats
