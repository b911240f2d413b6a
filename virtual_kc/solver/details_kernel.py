"""A compiled (numba) version of the post-processing quantities of :func:`.residual.evaluate`
(``details=True``) for one state: what :attr:`SolveResult.details` holds.

The numpy ``evaluate(model, U[None, :], action, details=True)`` costs about half a millisecond a
state, almost all of it numpy's per-call overhead on arrays of a few dozen numbers; a study
variant asks for it six times, a sequence run and the live rig once per step. This kernel
computes the same entries (same keys, same shapes with the leading batch axis of 1, float64) in
a few tens of microseconds, written as loops in the order of the numpy expressions: the entries
agree with the numpy reference to rounding (``tests/test_details_kernel.py``; bitwise for most,
a few units in the last place where numpy's vectorised arcsin/arctan or BLAS differ from the
scalar libm / loop sums here). The numpy version stays the reference and the fallback when numba
is absent (:data:`AVAILABLE` False).

Only real states: the complex step differentiates the residual, never the details.

numba's on-disk cache of :func:`details_kernel` is keyed by the content of this file only, yet
the kernel inlines :func:`.kernel._rot`, :func:`.kernel.curve_force`, :func:`.kernel.poses` and
:func:`.kernel.bushing_kinematics` (the bushings' kinematics, shared with the residual): a
change to those would leave stale machine code in the cache. :data:`KERNEL_HELPERS_SHA256` is
the digest of their source; ``tests/test_details_kernel.py`` fails when it no longer matches,
and updating it here changes this file, which invalidates the cache.
"""
from __future__ import annotations

import weakref

import numpy as np

from ..signals import compiled_call
from . import kernel
from .kernel import AVAILABLE

#: The helpers of :mod:`.kernel` that :func:`details_kernel` inlines, and the first 16 hex digits
#: of the SHA-256 of their source (see the module docstring: update it when they change).
KERNEL_HELPERS = ("_rot", "curve_force", "poses", "bushing_kinematics")
KERNEL_HELPERS_SHA256 = "b002c9223218a0c3"

if AVAILABLE:
    from numba import njit

    from .kernel import bushing_kinematics, curve_force, poses

    @njit(cache=True, nogil=True)
    def _add_wrench(W, e, F0, F1, F2, M0, M1, M2, a0, a1, a2):
        """W[e] += (F, (M + a x F)): force F applied at arm a from W's reference point."""
        W[e, 0] += F0
        W[e, 1] += F1
        W[e, 2] += F2
        W[e, 3] += M0 + (a1 * F2 - a2 * F1)
        W[e, 4] += M1 + (a2 * F0 - a0 * F2)
        W[e, 5] += M2 + (a0 * F1 - a1 * F0)

    @njit(cache=True, nogil=True)
    def details_kernel(x, nE, nR, ref, side_entity, side_ua, side_inv_len, rel, Rb, knots, origins, coeffs, rknots,
                       rorigins, rcoeffs, rod_preload, rod_entity, rod_end2_bushing, rod_end2_sign, rod_axis_rel,
                       rack_axis, shift, load_entity, load_rel, load_F, load_M, rack_mm, preload_factor, act_entity,
                       act_rel, act_dir, act_rate, act_target):
        """(trans, R, centre, x, d, E, q, f_loc, Fg, Mg, axial_N, W_ground, W_rack, act_force_N) of
        state ``x`` (N,), each with a leading axis of 1 (the shapes of :func:`.residual.evaluate`)."""
        nT = nE + 2
        nBu = side_entity.shape[0]
        nL = load_entity.shape[0]
        nA = act_entity.shape[0]
        trans = np.zeros((1, nT, 3))
        R = np.zeros((1, nT, 3, 3))
        poses(x, nE, rack_mm, rack_axis, trans[0], R[0])
        centre = np.empty((1, nT, 3))
        for e in range(nT):
            for i in range(3):
                centre[0, e, i] = ref[e, i] + trans[0, e, i]
        xb = np.empty((1, nBu, 2, 3))
        d = np.empty((1, nBu, 3))
        E = np.empty((1, nBu, 3, 3))
        q = np.empty((1, nBu, 6))
        f_loc = np.empty((1, nBu, 6))
        Fg = np.empty((1, nBu, 3))
        Mg = np.empty((1, nBu, 3))
        W = np.zeros((nT, 6))
        arm = np.empty((2, 3))
        scale = np.empty(2)
        EB = np.empty((3, 3))
        Rr = np.empty((3, 3))
        for k in range(nBu):
            bushing_kinematics(x, 0.0, k, nE, nR, ref, trans[0], R[0], side_entity, side_ua, side_inv_len, rel, Rb,
                                scale, arm, xb[0, k], d[0, k], E[0, k], EB, Rr, q[0, k])
            if shift.shape[0]:  # the steering gear's prescribed offset, as in the residual
                for i in range(6):
                    q[0, k, i] -= rack_mm * shift[k, i]
            eA = side_entity[k, 0]
            eB = side_entity[k, 1]
            for i in range(6):
                f_loc[0, k, i] = curve_force(q[0, k, i], 6 * k + i, knots, origins, coeffs)
            for i in range(3):
                a1 = 0.0
                a2 = 0.0
                for j in range(3):
                    a1 += E[0, k, i, j] * f_loc[0, k, j]
                    a2 += E[0, k, i, j] * f_loc[0, k, 3 + j]
                Fg[0, k, i] = a1
                Mg[0, k, i] = a2
            F0, F1, F2 = Fg[0, k, 0], Fg[0, k, 1], Fg[0, k, 2]
            d0, d1, d2 = d[0, k, 0], d[0, k, 1], d[0, k, 2]
            # side A: +F, +M + d x F, plus arm x F about its entity centre; side B: -F, -M + arm x (-F)
            _add_wrench(W, eA, F0, F1, F2, Mg[0, k, 0] + (d1 * F2 - d2 * F1), Mg[0, k, 1] + (d2 * F0 - d0 * F2),
                        Mg[0, k, 2] + (d0 * F1 - d1 * F0), arm[0, 0], arm[0, 1], arm[0, 2])
            _add_wrench(W, eB, -F0, -F1, -F2, -Mg[0, k, 0], -Mg[0, k, 1], -Mg[0, k, 2], arm[1, 0], arm[1, 1],
                        arm[1, 2])
        # external point loads, summed per entity, then added (as the numpy version does)
        if nL:
            Wl = np.zeros((nT, 6))
            for l in range(nL):
                e = load_entity[l]
                for i in range(3):
                    acc = 0.0
                    for j in range(3):
                        acc += R[0, e, i, j] * load_rel[l, j]
                    arm[0, i] = acc
                _add_wrench(Wl, e, load_F[l, 0], load_F[l, 1], load_F[l, 2], load_M[l, 0], load_M[l, 1],
                            load_M[l, 2], arm[0, 0], arm[0, 1], arm[0, 2])
            for e in range(nT):
                for i in range(6):
                    W[e, i] = W[e, i] + Wl[e, i]
        # displacement-control actuators
        act_force = np.empty((1, nA))
        if nA:
            Wa = np.zeros((nT, 6))
            for l in range(nA):
                e = act_entity[l]
                disp = 0.0
                for i in range(3):
                    acc = 0.0
                    for j in range(3):
                        acc += R[0, e, i, j] * act_rel[l, j]
                    arm[0, i] = acc
                    disp += ((centre[0, e, i] + acc) - (ref[e, i] + act_rel[l, i])) * act_dir[l, i]
                fm = act_rate[l] * (act_target[l] - disp)
                act_force[0, l] = fm
                _add_wrench(Wa, e, fm * act_dir[l, 0], fm * act_dir[l, 1], fm * act_dir[l, 2], 0.0, 0.0, 0.0,
                            arm[0, 0], arm[0, 1], arm[0, 2])
            for e in range(nT):
                for i in range(6):
                    W[e, i] = W[e, i] + Wa[e, i]
        axial_N = np.empty((1, nR))
        for r in range(nR):
            axial_N[0, r] = curve_force(x[6 * nE + r], r, rknots, rorigins, rcoeffs) + preload_factor * rod_preload[r]
        # chassis load about the GRS origin: chassis plus rack, the rack's moment moved to the origin
        W_ground = np.empty((1, 6))
        W_rack = np.empty((1, 6))
        for i in range(6):
            W_ground[0, i] = W[nE, i] + W[nE + 1, i]
            W_rack[0, i] = W[nE + 1, i]
        c0, c1, c2 = centre[0, nE + 1, 0], centre[0, nE + 1, 1], centre[0, nE + 1, 2]
        G0, G1, G2 = W[nE + 1, 0], W[nE + 1, 1], W[nE + 1, 2]
        W_ground[0, 3] += c1 * G2 - c2 * G1
        W_ground[0, 4] += c2 * G0 - c0 * G2
        W_ground[0, 5] += c0 * G1 - c1 * G0
        return trans, R, centre, xb, d, E, q, f_loc, Fg, Mg, axial_N, W_ground, W_rack, act_force

    @njit(cache=True, nogil=True)
    def applied_load_kernel(centre, R, load_entity, load_rel, load_F, load_M, act_entity, act_rel, act_dir,
                            act_force):
        """The resultant (6,) of the applied point loads and wheel-pad forces about the GRS origin:
        each at its current point ``centre[e] + R[e] @ rel`` (``centre``, ``R``: one state's)."""
        W = np.zeros((1, 6))
        p = np.empty(3)
        for l in range(load_entity.shape[0] + act_entity.shape[0]):
            pad = l >= load_entity.shape[0]
            j = l - load_entity.shape[0] if pad else l
            e = act_entity[j] if pad else load_entity[j]
            for i in range(3):
                acc = 0.0
                for m in range(3):
                    acc += R[e, i, m] * (act_rel[j, m] if pad else load_rel[j, m])
                p[i] = centre[e, i] + acc
            if pad:
                f = act_force[j]
                _add_wrench(W, 0, f * act_dir[j, 0], f * act_dir[j, 1], f * act_dir[j, 2], 0.0, 0.0, 0.0, p[0], p[1],
                            p[2])
            else:
                _add_wrench(W, 0, load_F[j, 0], load_F[j, 1], load_F[j, 2], load_M[j, 0], load_M[j, 1], load_M[j, 2],
                            p[0], p[1], p[2])
        return W[0]


_ACTION_ARGS = weakref.WeakKeyDictionary()


def _action_args(action) -> tuple:
    """:func:`.kernel.action_args` of ``action``, packed once per action (a solve result's
    details and applied load both need them)."""
    try:
        return _ACTION_ARGS[action]
    except KeyError:
        args = _ACTION_ARGS[action] = kernel.action_args(action)
        return args


@compiled_call
def details(model, U, action) -> dict:
    """The entries of ``evaluate(model, U[None, :], action, details=True)[1]`` for one real state
    ``U`` (N,), compiled. Needs numba (:data:`AVAILABLE`)."""
    U = np.ascontiguousarray(U, dtype=float)
    if not U.flags.writeable:  # numba types a read-only array apart: one compiled signature only
        U = U.copy()
    L = model.layout
    (trans, R, centre, xb, d, E, q, f_loc, Fg, Mg, axial_N, W_ground, W_rack,
     act_force) = details_kernel(U, *kernel.model_args(model), *_action_args(action))
    return dict(trans=trans, R=R, centre=centre, x=xb, d=d, E=E, q=q, f_loc=f_loc, Fg=Fg, Mg=Mg,
                ua=U[None, 6 * L.n_entities:], axial_N=axial_N, W_ground=W_ground, W_rack=W_rack,
                act_force_N=act_force if len(action.act_entity) else None)


@compiled_call
def applied_load(details: dict, action) -> np.ndarray:
    """:attr:`SolveResult.applied_load` from a state's ``details``, compiled (6,)."""
    a = _action_args(action)
    f = details["act_force_N"]
    return applied_load_kernel(details["centre"][0], details["R"][0], a[0], a[1], a[2], a[3], a[6], a[7], a[8],
                               np.zeros(0) if f is None else f[0])


def helpers_digest() -> str:
    """The digest :data:`KERNEL_HELPERS_SHA256` records, of the helpers' current source."""
    import hashlib
    import inspect
    h = hashlib.sha256()
    for n in KERNEL_HELPERS:
        h.update(inspect.getsource(getattr(kernel, n).py_func).encode())
    return h.hexdigest()[:16]


__all__ = ["AVAILABLE", "details", "applied_load", "helpers_digest", "KERNEL_HELPERS_SHA256"]
