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

    def breaks(module: str, function: str, message: str) -> None:
        """Append ``function`` to ``module`` (a path in the package): the contract breaks with
        ``message``; taken out again, it holds."""
        path = tmp_path / "virtual_kc" / module
        text = path.read_text()
        path.write_text(text + function)
        r = _lint_imports(tmp_path)
        assert r.returncode != 0
        assert message in r.stdout
        path.write_text(text)
        assert _lint_imports(tmp_path).returncode == 0

    breaks("solver/newton.py", "\n\ndef _upward():\n    from ..kc.runner import iter_steps\n    return iter_steps\n",
           "virtual_kc.solver is not allowed to import virtual_kc.kc")
    breaks("kc/inputs.py", "\n\ndef _loop():\n    from .sequence import Sequence\n    return Sequence\n",
           "No cycles are allowed in virtual_kc.kc")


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


def _private_method_calls():
    """(file, line, name) of every ``obj._name`` (``obj`` not ``self`` or ``cls``) where ``_name`` is a
    method or attribute defined only in a class of another module: a private method called across
    modules (the model loader once called the builder's ``add_bushing``)."""
    defined = {}  # private class-member name -> modules that define it
    trees = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = trees[path] = ast.parse(path.read_text(encoding="utf-8"))
        for cls in (n for n in ast.walk(tree) if isinstance(n, ast.ClassDef)):
            for item in cls.body:
                if isinstance(item, (ast.FunctionDef, ast.AsyncFunctionDef)) and item.name.startswith("_") \
                        and not item.name.startswith("__"):
                    defined.setdefault(item.name, set()).add(_module_of(path))
    out = []
    for path, tree in trees.items():
        here = _module_of(path)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name)
                    and node.value.id not in ("self", "cls") and node.attr in defined
                    and here not in defined[node.attr]):
                out.append((path.relative_to(ROOT).as_posix(), node.lineno, node.attr))
    return out


def test_no_private_method_is_called_from_another_module():
    found = _private_method_calls()
    assert not found, "private methods called from another module:\n" + "\n".join(
        f"  {f}:{n}: .{name}" for f, n, name in found)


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


def test_the_architecture_picture_is_drawn_from_the_code(tmp_path):
    """docs/tools/draw_architecture.py draws docs/architecture.md's picture from the import graph:
    every layer's package is a box, every arrow points down the layers, and the edges it reads are
    the imports the code makes (the CLI imports the study layer; the solver imports the model)."""
    sys.path.insert(0, str(ROOT / "docs" / "tools"))
    try:
        import draw_architecture
    finally:
        sys.path.pop(0)
    res = draw_architecture.draw(tmp_path / "architecture.png")
    assert (tmp_path / "architecture.png").stat().st_size > 20_000
    names = {p for row in res["layers"] for p in row}
    assert {"model", "solver", "analysis", "kc", "sinks", "report", "cli", "ros"} <= names
    assert res["upward"] == []
    assert ("cli", "study") in res["edges"] and ("solver", "model") in res["edges"]
    assert ("solver", "kc") not in res["edges"] and ("model", "solver") not in res["edges"]
    on_disk = {p.name[:-3] if p.suffix == ".py" else p.name for p in PACKAGE.iterdir()
               if (p.suffix == ".py" and p.name != "__init__.py") or (p / "__init__.py").exists()}
    assert on_disk == names  # every package has its layer (the contract is exhaustive too)
