"""A converged state's linear response to loads at its wheels, from one LU of the exact tangent.

Two post-processing quantities of every step solve the exact tangent ``J = df/dU`` at the
converged state for loads at the wheels:

- the wheel-centre compliance (:mod:`virtual_kc.analysis.compliance`, the ``C_*`` columns):
  ``C = dq/dU @ (-J^-1 dr/dW)`` for a wrench ``W`` at each wheel centre (6 right-hand sides a
  wheel);
- each wheel's bump response (:func:`virtual_kc.analysis.metrics.carrier_twists`, the geometry
  metrics' twist under a vertical contact-patch force): ``-J^-1 df`` (1 right-hand side a wheel).

The numpy code in those modules solves them one after the other, with a few dozen small numpy
calls around each solve (about 0.1 ms of a sequence run's every step, twice that with the cache
misses of a long run). :func:`wheel_responses` is the same arithmetic compiled: the right-hand
sides of both stacked, one ``solve`` (one LU), the rotation derivatives by the same complex step
of the same X1Z2Y3 matrix. It agrees with the numpy code to rounding, not bit for bit (a solve
with 7 right-hand sides is not rounded like one with 6 and one with 1; the loops here sum in
their own order): ``tests/test_response_kernel.py`` bounds the difference for every bundled
model. The numpy code stays the reference and the path without numba (:data:`AVAILABLE`
False), for complex states and for what this kernel does not cover (a subset of the wheels, the
rack column of ``wheel_compliance_matrix(..., rack=True)``).

Self-contained (it inlines nothing of :mod:`.kernel`), so numba's on-disk cache, keyed by this
file's content, is never stale.
"""
from __future__ import annotations

import weakref

import numpy as np

from ..signals import compiled_call
from .kernel import AVAILABLE, COMPLEX_STEP

if AVAILABLE:
    from numba import njit

    @njit(cache=True, nogil=True)
    def _rotate(a, b, c, v0, v1, v2):
        """R(a, b, c) @ v with R the X1Z2Y3 matrix of ``virtual_kc.model.rotations`` (real or
        complex angles: the complex step goes straight through)."""
        ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
        r0 = cc * cb * v0 + (-sc) * v1 + cc * sb * v2
        r1 = (ca * sc * cb + sa * sb) * v0 + (ca * cc) * v1 + (ca * sc * sb - sa * cb) * v2
        r2 = (sa * sc * cb - ca * sb) * v0 + (sa * cc) * v1 + (sa * sc * sb + ca * cb) * v2
        return r0, r1, r2

    @njit(cache=True, nogil=True)
    def wheel_responses_kernel(J, x, entity, rel_wc, rel_cp, h):
        """(C (6 W, 6 W), bump (N, W)) of state ``x`` with exact tangent ``J`` (N, N): ``entity``
        (W,) each wheel's carrier, ``rel_wc`` and ``rel_cp`` (W, 3) its wheel centre and contact
        patch relative to the carrier's reference point (design positions, mm)."""
        n = x.shape[0]
        nw = entity.shape[0]
        rhs = np.zeros((n, 7 * nw))
        dq = np.zeros((6 * nw, n))
        deg = 180.0 / np.pi
        for k in range(nw):
            e = entity[k]
            a, b, c = x[6 * e + 3], x[6 * e + 4], x[6 * e + 5]
            c0 = 6 * k
            # d residual / d W: a wrench at the (moving) wheel centre
            w0, w1, w2 = _rotate(a, b, c, rel_wc[k, 0], rel_wc[k, 1], rel_wc[k, 2])
            for i in range(3):
                rhs[6 * e + i, c0 + i] = 1.0
                rhs[6 * e + 3 + i, c0 + 3 + i] = 1.0
            # the moment of each force component about the carrier's reference: skew(arm)
            rhs[6 * e + 3, c0 + 1] = -w2
            rhs[6 * e + 3, c0 + 2] = w1
            rhs[6 * e + 4, c0 + 0] = w2
            rhs[6 * e + 4, c0 + 2] = -w0
            rhs[6 * e + 5, c0 + 0] = -w1
            rhs[6 * e + 5, c0 + 1] = w0
            # d residual / d Fz at the contact patch (per N): the force and its moment arm x Z
            p0, p1, p2 = _rotate(a, b, c, rel_cp[k, 0], rel_cp[k, 1], rel_cp[k, 2])
            cb_ = 6 * nw + k
            rhs[6 * e + 2, cb_] = 1.0
            rhs[6 * e + 3, cb_] = p1 * 1.0 - p2 * 0.0
            rhs[6 * e + 4, cb_] = p2 * 0.0 - p0 * 1.0
            rhs[6 * e + 5, cb_] = p0 * 0.0 - p1 * 0.0
            # d q / d U: the wheel centre's position and the carrier's angles (in deg)
            for i in range(3):
                dq[c0 + i, 6 * e + i] = 1.0
                dq[c0 + 3 + i, 6 * e + 3 + i] = deg
            for j in range(3):
                aj = complex(a, h) if j == 0 else complex(a, 0.0)
                bj = complex(b, h) if j == 1 else complex(b, 0.0)
                cj = complex(c, h) if j == 2 else complex(c, 0.0)
                r0, r1, r2 = _rotate(aj, bj, cj, rel_wc[k, 0], rel_wc[k, 1], rel_wc[k, 2])
                dq[c0 + 0, 6 * e + 3 + j] = r0.imag / h
                dq[c0 + 1, 6 * e + 3 + j] = r1.imag / h
                dq[c0 + 2, 6 * e + 3 + j] = r2.imag / h
        sol = np.linalg.solve(J, rhs)
        dU_dW = -sol[:, :6 * nw]
        C = dq @ np.ascontiguousarray(dU_dW)
        bump = -sol[:, 6 * nw:]
        return C, np.ascontiguousarray(bump)


_MODEL_ARGS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def _model_args(model) -> tuple:
    try:
        return _MODEL_ARGS[model]
    except KeyError:
        L = model.layout
        ents = np.array([L.entity_index[w.carrier] for w in model.wheels], dtype=np.int64)
        ref = np.array([L.ref_mm[e] for e in ents], dtype=float).reshape(-1, 3)
        wc = np.array([model.hardpoints[w.centre] for w in model.wheels], dtype=float).reshape(-1, 3)
        cp = np.array([model.hardpoints[w.contact_patch] for w in model.wheels], dtype=float).reshape(-1, 3)
        args = _MODEL_ARGS[model] = (ents, np.ascontiguousarray(wc - ref), np.ascontiguousarray(cp - ref))
        return args


@compiled_call
def wheel_responses(model, x, J) -> tuple:
    """``(C, bump)`` of a real state ``x`` (N,) with exact tangent ``J`` (N, N), compiled (needs
    :data:`AVAILABLE`): ``C`` (6 W, 6 W) the compliance of every wheel centre of the model, in
    model order (:func:`virtual_kc.analysis.compliance.wheel_compliance_matrix`, units there); ``bump``
    (N, W) each wheel's ``dU`` per N of vertical force at its contact patch (the response
    :func:`virtual_kc.analysis.metrics.carrier_twists` makes its ``bump`` twist of). Raises
    ``numpy.linalg.LinAlgError`` for a singular tangent."""
    x = np.ascontiguousarray(x, dtype=float)
    J = np.ascontiguousarray(J, dtype=float)
    return wheel_responses_kernel(J, x, *_model_args(model), COMPLEX_STEP)


__all__ = ["AVAILABLE", "wheel_responses"]
