"""Residual, exact Jacobian, Newton-Raphson with load stepping."""
from .loads import LoadCase, PointLoad  # noqa: F401
from .newton import SolverOptions, solve  # noqa: F401
from .result import SolveResult, BushingState, SpringRodState, WHEEL_CHANNELS  # noqa: F401
