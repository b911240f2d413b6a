"""The 6x6 compliance matrix at the wheel centre, from the converged tangent stiffness.

``C[i, j] = d q_i / d W_j`` where ``W = (Fx, Fy, Fz in N, Mx, My, Mz in N*mm)`` is a wrench added at
the wheel centre (directions fixed in the vehicle frame) and ``q = (dx, dy, dz in mm, rx, ry, rz in
deg)`` is the wheel-centre displacement and the X1Z2Y3 rotation of the wheel carrier, in the vehicle
frame. This is the linearised suspension compliance that Adams/Car reports, evaluated at the
current (loaded, deformed) state, so it changes along a nonlinear sweep.

It is always the **suspension's own** compliance. In a displacement-controlled step (a wheel pad
prescribes the contact patch's travel) the solver's tangent also holds the pad's stiffness
(1e6 N/mm to ground, :data:`virtual_kc.solver.loads.PAD_RATE_N_per_mm`), which would make every
entry the pad's (``C_dZ_mm_per_Fz_N`` of 1e-6 mm/N); the compliance is taken from the tangent
with the pad replaced by the force it carries at this state, applied as a load at the contact
patch (:func:`suspension_tangent`). That is the tangent of the force-controlled problem in the
same state, so a bounce step reports what a force-controlled step at the same wheel load
reports, and what the design matrix (``summary.json`` ``model.axle_compliance_design``, no pad)
reports at the design position.

A wheel that declares its spin axis (:mod:`virtual_kc.model.wheel_axes`) has rotation rows in its
own wheel frame instead: ``rx`` the change of the wheel plane's inclination ``phi``, ``ry`` the
rotation about the spin axis ``theta``, ``rz`` the change of the heading ``psi`` (deg), so that, as
without a declared axis, ``dCamber = -side_sign rx``, ``dSWA = -ry`` and ``dToe = -side_sign rz``
to first order, now about the real spin axis.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..model.rotations import matrix_from_angles
from ..model.wheel_axes import frame_angles_analytic
from ..solver import kernel
from ..model.equations import jacobian

_EYE3 = np.eye(3)
_DEG3 = np.eye(3) * (180.0 / np.pi)
_DIAG3 = np.arange(3)
ROWS = ("dx_mm", "dy_mm", "dz_mm", "rx_deg", "ry_deg", "rz_deg")
COLS = ("Fx_N", "Fy_N", "Fz_N", "Mx_Nmm", "My_Nmm", "Mz_Nmm")


def wheel_centre_compliance(result, wheel=None) -> np.ndarray:
    """(6, 6) compliance at the wheel centre of a converged :class:`SolveResult`, units above.

    ``wheel``: a wheel name of an axle model (default: the first wheel)."""
    names = None if wheel is None else [wheel]
    return wheel_compliance_matrix(result, names, rack=False)


def wheel_compliance_matrix(result, wheels=None, rack: bool = False) -> np.ndarray:
    """The compliance of several wheel centres at once: ``(6 W, 6 W [+ 1])``.

    Block ``(a, b)`` is the displacement and rotation of wheel ``a`` (rows as above) per wrench at
    the centre of wheel ``b`` (columns as above): the axle's wheel-centre compliance matrix, as
    Adams/Car reports it. ``wheels``: wheel names (default: every wheel of the model, in order).
    With ``rack``, a last column holds the response to rack travel (mm or deg per mm)."""
    model = result.model
    pads = _has_pads(result)
    if not rack and (wheels is None or list(wheels) == [w.name for w in model.wheels]):
        if pads:  # the suspension's own tangent (the pad as the load it carries), compiled when it can be
            from ..solver import response_kernel
            if response_kernel.AVAILABLE and np.isrealobj(result.x):
                return in_wheel_axes(model, result.x, None,
                                     response_kernel.wheel_responses(model, result.x, suspension_tangent(result))[0])
        else:
            responses = getattr(result, "wheel_responses", None)  # compiled, one LU with the metrics
            if responses is not None:
                return in_wheel_axes(model, result.x, None, responses[0].copy())
    return in_wheel_axes(model, result.x, wheels, wheel_compliance_numpy(result, wheels, rack))


def in_wheel_axes(model, x, wheels, C) -> np.ndarray:
    """``C`` (rows: per wheel dx dy dz rx ry rz, the carrier's X1Z2Y3 angles) with the rotation
    rows of each wheel that declares a spin axis turned into its wheel-frame angles (module
    docstring), in place; unchanged for wheels without one. ``wheels``: the wheel names of the
    row blocks (None: every wheel of the model)."""
    ws = list(model.wheels) if wheels is None else [model.wheel_named(w) for w in wheels]
    for k, w in enumerate(ws):
        if w.spin_axis is None:
            continue
        e = model.layout.entity_index[w.carrier]
        T = wheel_angle_rates(x[6 * e + 3: 6 * e + 6], w.design_frame)
        C[6 * k + 3: 6 * k + 6] = T @ C[6 * k + 3: 6 * k + 6]
    return C


def wheel_angle_rates(carrier_angles_rad, design_frame) -> np.ndarray:
    """d(phi, theta, psi) / d(rx, ry, rz): the wheel-frame angles' rates per unit change of the
    carrier's X1Z2Y3 angles at ``carrier_angles_rad`` (complex step, exact to rounding)."""
    h = 1e-30
    a = np.repeat(np.asarray(carrier_angles_rad, float).astype(complex)[None, :], 3, axis=0)
    a[_DIAG3, _DIAG3] += 1j * h
    return (frame_angles_analytic(matrix_from_angles(a) @ design_frame).imag / h).T


def _has_pads(result) -> bool:
    a = getattr(result, "action", None)
    return a is not None and a.act_entity is not None and len(a.act_entity) > 0


def suspension_action(result):
    """The result's :class:`~virtual_kc.model.equations.Action` with every wheel pad replaced by
    the force it carries in this state, applied at its point as a load of fixed direction (a pad
    pushes along the vehicle's Z at the contact patch): the same equilibrium, without the pad's
    stiffness to ground. The action itself when there is no pad."""
    a = result.action
    if not _has_pads(result):
        return a
    f = np.asarray(result.details["act_force_N"][0], dtype=float)
    return replace(a, load_entity=np.concatenate([np.asarray(a.load_entity, int), np.asarray(a.act_entity, int)]),
                   load_rel_mm=np.vstack([np.reshape(a.load_rel_mm, (-1, 3)), np.reshape(a.act_rel_mm, (-1, 3))]),
                   load_force_N=np.vstack([np.reshape(a.load_force_N, (-1, 3)),
                                           f[:, None] * np.reshape(a.act_dir, (-1, 3))]),
                   load_moment_Nmm=np.vstack([np.reshape(a.load_moment_Nmm, (-1, 3)), np.zeros((len(f), 3))]),
                   act_entity=np.zeros(0, int), act_rel_mm=np.zeros((0, 3)), act_dir=np.zeros((0, 3)),
                   act_rate_N_per_mm=np.zeros(0), act_target_mm=np.zeros(0))


def suspension_tangent(result) -> np.ndarray:
    """The exact tangent df/dU of the suspension at the result's state, without the wheel pads'
    stiffness (:func:`suspension_action`); ``result.exact_tangent`` when there is no pad."""
    if not _has_pads(result):
        return result.exact_tangent
    jac = kernel.jacobian if kernel.AVAILABLE else jacobian  # the same equations either way
    return jac(result.model, np.asarray(result.x, float), suspension_action(result))[1]


def wheel_compliance_numpy(result, wheels=None, rack: bool = False, tangent=None) -> np.ndarray:
    """:func:`wheel_compliance_matrix` in numpy, whatever the state: the reference of the
    compiled ``SolveResult.wheel_responses`` and the path without numba. ``tangent``: the
    tangent to use (default: the suspension's own, :func:`suspension_tangent`)."""
    model = result.model
    L = model.layout
    ws = list(model.wheels) if wheels is None else [model.wheel_named(w) for w in wheels]
    x = result.x
    J = tangent
    if J is None and _has_pads(result):
        J = suspension_tangent(result)
    if J is None:
        J = getattr(result, "exact_tangent", None)  # exact tangent at the converged state, shared with the metrics
    if J is None:
        jac = kernel.jacobian if kernel.AVAILABLE else jacobian  # the same equations either way
        J = jac(model, x, result.action)[1]
    n = len(ws)
    dr_dW = np.zeros((len(x), 6 * n + (1 if rack else 0)))
    dq_dU = np.zeros((6 * n, len(x)))
    h = 1e-30
    for k, w in enumerate(ws):
        e = L.entity_index[w.carrier]
        rel = model.hardpoints[w.centre] - L.ref_mm[e]
        ang = x[6 * e + 3: 6 * e + 6]
        arm = matrix_from_angles(ang) @ rel
        c = 6 * k
        # d residual / d W for a wrench at the (moving) wheel centre
        dr_dW[6 * e: 6 * e + 3, c:c + 3] = _EYE3
        dr_dW[6 * e + 3: 6 * e + 6, c:c + 3] = _skew(arm)
        dr_dW[6 * e + 3: 6 * e + 6, c + 3:c + 6] = _EYE3
        # d q / d U for the carrier's entries: position of WC and the angles (the complex step
        # of each angle: the three rotations in one call, the same operations element by element)
        dq_dU[c:c + 3, 6 * e: 6 * e + 3] = _EYE3
        a = np.repeat(ang.astype(complex)[None, :], 3, axis=0)
        a[_DIAG3, _DIAG3] += 1j * h
        Rs = matrix_from_angles(a)
        for j in range(3):
            dq_dU[c:c + 3, 6 * e + 3 + j] = (Rs[j] @ rel).imag / h
        dq_dU[c + 3:c + 6, 6 * e + 3: 6 * e + 6] = _DEG3
    if rack:
        from dataclasses import replace
        a0 = result.action
        ac = replace(a0, rack_mm=complex(a0.rack_mm, h))
        from ..model.equations import evaluate
        dr_dW[:, -1] = evaluate(model, x[None, :].astype(complex), ac)[0].imag / h
    dU_dW = -np.linalg.solve(J, dr_dW)
    return dq_dU @ dU_dW


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
