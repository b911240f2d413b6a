"""The package's architecture holds (docs/architecture.md): the import-linter contract in
``.importlinter`` (layers that run one way, no import cycles), no private name imported from
another module, and no function-level import of the package's own modules that the layers forbid."""
import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "virtual_kc"


def _lint_imports(cwd: Path) -> subprocess.CompletedProcess:
    exe = Path(sys.executable).with_name("lint-imports")
    return subprocess.run([str(exe), "--no-cache"], cwd=cwd, capture_output=True, text=True,
                          env={"PYTHONPATH": str(cwd), "PATH": "/usr/bin:/bin"})


def _module_of(path: Path, root: Path = ROOT) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _absolute(node: ast.ImportFrom, path: Path) -> str:
    if not node.level:
        return node.module or ""
    pkg = _module_of(path).split(".")
    if path.name != "__init__.py":
        pkg = pkg[:-1]
    base = pkg[:len(pkg) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def test_the_import_contract_is_kept():
    r = _lint_imports(ROOT)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-2000:]
    assert "2 kept, 0 broken" in r.stdout


def test_a_forbidden_import_breaks_the_contract(tmp_path):
    """The contract is not vacuous: the solver importing the K&C layer (an upward import, inside
    a function as the old cycles were) breaks the layers, and a cycle between two K&C modules
    breaks the acyclic contract."""
    shutil.copytree(PACKAGE, tmp_path / "virtual_kc", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(ROOT / ".importlinter", tmp_path / ".importlinter")
    assert _lint_imports(tmp_path).returncode == 0
    newton = tmp_path / "virtual_kc" / "solver" / "newton.py"
    newton.write_text(newton.read_text() + "\n\ndef _upward():\n    from ..kc.runner import iter_steps\n    return iter_steps\n")
    r = _lint_imports(tmp_path)
    assert r.returncode != 0
    assert "virtual_kc.solver is not allowed to import virtual_kc.kc" in r.stdout
    newton.write_text(newton.read_text().split("\n\ndef _upward():")[0])
    assert _lint_imports(tmp_path).returncode == 0
    inputs = tmp_path / "virtual_kc" / "kc" / "inputs.py"
    inputs.write_text(inputs.read_text() + "\n\ndef _loop():\n    from .sequence import Sequence\n    return Sequence\n")
    r = _lint_imports(tmp_path)
    assert r.returncode != 0
    assert "No cycles are allowed in virtual_kc.kc" in r.stdout


def _private_imports():
    """(file, line, module, name) of every ``from <virtual_kc module> import _name`` and
    ``<imported virtual_kc module>._name`` outside the module that defines the name."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        here = _module_of(path)
        aliases = {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                mod = _absolute(node, path)
                if not mod.startswith("virtual_kc"):
                    continue
                for a in node.names:
                    if a.name.startswith("_") and not a.name.startswith("__") and mod != here:
                        out.append((path.relative_to(ROOT).as_posix(), node.lineno, mod, a.name))
                    aliases[a.asname or a.name] = f"{mod}.{a.name}"
            elif isinstance(node, ast.Import):
                for a in node.names:
                    if a.name.startswith("virtual_kc"):
                        aliases[a.asname or a.name.split(".")[0]] = a.name if a.asname else a.name.split(".")[0]
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.attr.startswith("_")
                    and not node.attr.startswith("__") and node.value.id in aliases):
                target = aliases[node.value.id]
                if target != here and (PACKAGE.parent / (target.replace(".", "/") + ".py")).exists() or \
                        (PACKAGE.parent / target.replace(".", "/") / "__init__.py").exists():
                    out.append((path.relative_to(ROOT).as_posix(), node.lineno, target, node.attr))
    return out


def test_no_private_name_crosses_a_module():
    found = _private_imports()
    assert not found, "private names imported from another module:\n" + "\n".join(
        f"  {f}:{n}: {m}.{name}" for f, n, m, name in found)



MAX_MODULE_LINES = 800


def test_no_module_outgrows_one_job():
    """Every package module stays under MAX_MODULE_LINES lines (docs/architecture.md, "Where new
    code goes"): report.py had grown to 1,105 lines holding plots, drawing and HTML, and
    ros_messages.py to 1,001 holding topic names, the setup message and the step's messages. A
    module that passes the limit is holding a second job; split it along its seam."""
    sizes = {p.relative_to(ROOT).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
             for p in PACKAGE.rglob("*.py")}
    assert len(sizes) > 80  # the walk found the package
    too_big = {k: n for k, n in sizes.items() if n > MAX_MODULE_LINES}
    assert not too_big, f"modules over {MAX_MODULE_LINES} lines: {too_big}"
