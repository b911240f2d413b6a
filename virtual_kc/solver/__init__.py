"""Residual, exact Jacobian, Newton-Raphson with load stepping.

The names below are imported on first use: a process that only reads results (a side process
unpickling StepRecords, whose bushing and spring-rod states live in :mod:`.result`) does not
import the Newton solver and its compiled kernel (numba).
"""

_LAZY = {
    "LoadCase": "virtual_kc.solver.loads", "PointLoad": "virtual_kc.solver.loads",
    "SolverOptions": "virtual_kc.solver.newton", "solve": "virtual_kc.solver.newton",
    "SolveResult": "virtual_kc.solver.result", "BushingState": "virtual_kc.solver.result",
    "SpringRodState": "virtual_kc.solver.result", "WHEEL_CHANNELS": "virtual_kc.solver.result",
}

__all__ = list(_LAZY)


def __getattr__(name):
    if name in _LAZY:
        import importlib
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'virtual_kc.solver' has no attribute {name!r}")
