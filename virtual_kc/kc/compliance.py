"""The 6x6 compliance matrix at the wheel centre, from the converged tangent stiffness.

``C[i, j] = d q_i / d W_j`` where ``W = (Fx, Fy, Fz in N, Mx, My, Mz in N*mm)`` is a wrench added at
the wheel centre (directions fixed in the vehicle frame) and ``q = (dx, dy, dz in mm, rx, ry, rz in
deg)`` is the wheel-centre displacement and the X1Z2Y3 rotation of the wheel carrier, in the vehicle
frame. This is the linearised suspension compliance that Adams/Car reports, evaluated at the
current (loaded, deformed) state, so it changes along a nonlinear sweep.
"""
from __future__ import annotations

import numpy as np

from ..model.rotations import matrix_from_angles
from ..solver import kernel
from ..solver.residual import jacobian

ROWS = ("dx_mm", "dy_mm", "dz_mm", "rx_deg", "ry_deg", "rz_deg")
COLS = ("Fx_N", "Fy_N", "Fz_N", "Mx_Nmm", "My_Nmm", "Mz_Nmm")


def wheel_centre_compliance(result) -> np.ndarray:
    """(6, 6) compliance at the wheel centre of a converged :class:`SolveResult`, units above."""
    model = result.model
    L = model.layout
    e = L.entity_index[model.wheel.carrier]
    rel = model.hardpoints[model.wheel.centre] - L.ref_mm[e]
    x = result.x
    J = getattr(result, "exact_tangent", None)  # exact tangent at the converged state, shared with the metrics
    if J is None:
        jac = kernel.jacobian if kernel.AVAILABLE else jacobian  # the same equations either way
        J = jac(model, x, result.action)[1]
    ang = x[6 * e + 3: 6 * e + 6]
    R = matrix_from_angles(ang)
    arm = R @ rel
    # d residual / d W for a wrench at the (moving) wheel centre
    dr_dW = np.zeros((len(x), 6))
    dr_dW[6 * e: 6 * e + 3, 0:3] = np.eye(3)
    dr_dW[6 * e + 3: 6 * e + 6, 0:3] = _skew(arm)
    dr_dW[6 * e + 3: 6 * e + 6, 3:6] = np.eye(3)
    dU_dW = -np.linalg.solve(J, dr_dW)
    # d q / d U for the carrier's entries: position of WC and the angles
    dq_dU = np.zeros((6, len(x)))
    dq_dU[0:3, 6 * e: 6 * e + 3] = np.eye(3)
    h = 1e-30
    for k in range(3):
        a = ang.astype(complex)
        a[k] += 1j * h
        dq_dU[0:3, 6 * e + 3 + k] = (matrix_from_angles(a) @ rel).imag / h
    dq_dU[3:6, 6 * e + 3: 6 * e + 6] = np.eye(3) * (180.0 / np.pi)
    return dq_dU @ dU_dW


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
