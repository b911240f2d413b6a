"""Residual, exact Jacobian, Newton-Raphson with load stepping.

The names below are imported on first use: a process that only reads results (a side process
unpickling StepRecords, whose bushing and spring-rod states live in :mod:`.result`) does not
import the Newton solver and its compiled kernel (numba).
"""

_LAZY = {
    "LoadCase": "virtual_kc.solver.loads", "PointLoad": "virtual_kc.solver.loads",
    "SolverOptions": "virtual_kc.solver.newton", "solve": "virtual_kc.solver.newton",
    "Equilibrium": "virtual_kc.solver.result", "BushingState": "virtual_kc.solver.result",
    "SpringRodState": "virtual_kc.solver.result", "WHEEL_CHANNELS": "virtual_kc.solver.result",
}

__all__ = list(_LAZY)

from virtual_kc import lazy_getattr  # noqa: E402 - after the table it serves

__getattr__ = lazy_getattr(__name__, _LAZY, globals())
