"""virtual_kc: a virtual K&C (kinematics and compliance) rig for passenger-car suspensions.

Four lines from model to answer::

    from virtual_kc import load_model, solve, LoadCase
    model = load_model("double_wishbone.yaml")
    result = solve(model, LoadCase.at_wheel(model, force_N=(0, -4630, 6867)))
    print(result.converged, result.channels["dToe_deg"])

The names below are imported on first use, so that ``import virtual_kc.ros.rig`` (and
``rig --help``) does not pay for numpy, scipy and the compiled solver before it needs them.
"""



def _version() -> str:
    """The package version: package.xml's ``<version>`` (its one source) in a source checkout or
    an editable install, else the installed distribution's (setup.py took it from package.xml)."""
    import re
    from pathlib import Path

    try:
        text = (Path(__file__).resolve().parents[1] / "package.xml").read_text(encoding="utf-8")
        m = re.search(r"<name>\s*virtual_kc\s*</name>.*?<version>\s*([^<\s]+)\s*</version>", text, re.S)
        if m:
            return m.group(1)
    except OSError:
        pass
    try:
        from importlib.metadata import version

        return version("virtual_kc")
    except Exception:  # noqa: BLE001 - not installed: still importable
        return "unknown"


__version__ = _version()

_LAZY = {
    "load_model": "virtual_kc.model", "SuspensionModel": "virtual_kc.model",
    "solve": "virtual_kc.analysis.result", "LoadCase": "virtual_kc.solver", "PointLoad": "virtual_kc.solver",
    "SolverOptions": "virtual_kc.solver", "SolveResult": "virtual_kc.analysis.result",
    "modes": "virtual_kc.analysis.modes", "ModalResult": "virtual_kc.analysis.modes",
}

__all__ = ["__version__", *_LAZY]


def lazy_getattr(module: str, table: dict, namespace: dict):
    """A module ``__getattr__`` (PEP 562): ``table[name]`` is the module that defines ``name``,
    imported on first use; the value is then kept in ``namespace`` (the module's globals)."""

    def __getattr__(name):
        if name in table:
            import importlib
            value = getattr(importlib.import_module(table[name]), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {module!r} has no attribute {name!r}")

    return __getattr__


__getattr__ = lazy_getattr(__name__, _LAZY, globals())
