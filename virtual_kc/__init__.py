"""virtual_kc: a virtual K&C (kinematics and compliance) rig for passenger-car suspensions.

Four lines from model to answer::

    from virtual_kc import load_model, solve, LoadCase
    model = load_model("double_wishbone.yaml")
    result = solve(model, LoadCase.at_wheel(model, force_N=(0, -4630, 6867)))
    print(result.converged, result.channels["dToe_deg"])
"""

__version__ = "0.1.0"

from .model import load_model, SuspensionModel  # noqa: E402,F401
from .solver import solve, LoadCase, PointLoad, SolverOptions, SolveResult  # noqa: E402,F401
