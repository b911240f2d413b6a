"""A compiled (numba) version of the residual in :mod:`.residual`, for speed.

Same equations, same conventions, written as loops over bushings for one state at a time, real or
complex. The numpy implementation in :mod:`.residual` stays the reference (and the source of all
post-processing); ``tests/test_kernel.py`` checks that the two agree to rounding for every bundled
model. The Jacobian is exact: the columns of the bodies' translations and rotations are
differentiated in closed form (forward, in real arithmetic, once per bushing side), those of the
spring rods' axial deformations by the complex step; the numpy reference is the complex step of
the whole residual, and the two agree to rounding (tests/test_kernel.py).

If numba is not installed, :data:`AVAILABLE` is False and the solver uses the numpy path.
"""
from __future__ import annotations

import weakref

import numpy as np

from ..signals import compiled_call

try:  # pragma: no cover - exercised by whichever environment runs the tests
    import numba
    from numba import njit
    AVAILABLE = True
except ImportError:  # pragma: no cover
    AVAILABLE = False

COMPLEX_STEP = 1e-30
WATCHDOG_LOOKS = 2  # failed watchdog looks per Newton solve (one load step) before it stops looking

if AVAILABLE:

    @njit(cache=True, nogil=True)
    def _rot(a, b, c, out):
        ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
        out[0, 0] = cc * cb
        out[0, 1] = -sc
        out[0, 2] = cc * sb
        out[1, 0] = ca * sc * cb + sa * sb
        out[1, 1] = ca * cc
        out[1, 2] = ca * sc * sb - sa * cb
        out[2, 0] = sa * sc * cb - ca * sb
        out[2, 1] = sa * cc
        out[2, 2] = sa * sc * sb + ca * cb

    @njit(cache=True, nogil=True)
    def curve_force(u, ch, knots, origins, coeffs):
        ur = u.real
        seg = 0
        for j in range(knots.shape[1]):
            if ur >= knots[ch, j]:
                seg += 1
        xx = u - origins[ch, seg]
        out = coeffs[ch, seg, 5] * xx
        for i in range(4, 0, -1):
            out = (out + coeffs[ch, seg, i]) * xx
        return out + coeffs[ch, seg, 0]

    @njit(cache=True, nogil=True)
    def _curve_slope(u, ch, knots, origins, coeffs):
        """d/du of :func:`curve_force` at a real ``u`` (the same segment, the polynomial's derivative)."""
        seg = 0
        for j in range(knots.shape[1]):
            if u >= knots[ch, j]:
                seg += 1
        xx = u - origins[ch, seg]
        out = 5.0 * coeffs[ch, seg, 5]
        for i in range(4, 0, -1):
            out = out * xx + i * coeffs[ch, seg, i]
        return out

    @njit(cache=True, nogil=True)
    def poses(x, nE, rack_mm, rack_axis, trans, R):
        """Translations and rotation matrices of every entity, plus chassis and rack."""
        nT = nE + 2
        for e in range(nT):
            for i in range(3):
                trans[e, i] = 0.0
                for j in range(3):
                    R[e, i, j] = 0.0
        for e in range(nE):
            for i in range(3):
                trans[e, i] = x[6 * e + i]
            _rot(x[6 * e + 3], x[6 * e + 4], x[6 * e + 5], R[e])
        for e in range(nE, nT):
            for i in range(3):
                R[e, i, i] = 1.0
        for i in range(3):
            trans[nE + 1, i] = rack_mm * rack_axis[i]

    @njit(cache=True, nogil=True)
    def _pad_force(zero, e, l, trans, R, act_rel, act_dir, act_rate, act_target, arms):
        """Wheel pad ``l`` on entity ``e``: its contact point's arm ``R rel`` (into ``arms[0]``)
        and its force along its direction, ``rate (target - travel)``, the travel being the
        contact point's displacement along the direction. ``zero``: 0 of the arithmetic (real,
        or complex for the complex step). Shared by the residual and the closed-form Jacobian."""
        disp = zero
        for i in range(3):
            acc = zero
            for j in range(3):
                acc += R[e, i, j] * act_rel[l, j]
            arms[0, i] = acc
            disp += (trans[e, i] + acc - act_rel[l, i]) * act_dir[l, i]
        return act_rate[l] * (act_target[l] - disp)

    @njit(cache=True, nogil=True)
    def bushing_kinematics(x, zero, k, nE, nR, ref, trans, R, side_entity, side_ua, side_inv_len, rel, Rb,
                            scale, arms, xs, d, E, EB, Rr, q):
        """Bushing ``k`` at the poses ``trans``, ``R``: each side's spring-rod scale, arm from its
        entity's centre and attachment point ``xs``; the separation ``d`` (side B - side A); the
        frames ``E`` (side A) and ``EB`` (side B); the relative rotation ``Rr = E^T EB``; and the
        local deflections ``q`` (E^T d in mm, then the X1Z2Y3 angles of Rr in deg). The residual,
        its Jacobian and the post-processing all read the bushing through this one function; each
        sum starts at ``zero`` (``0.0 * x[0]`` in the residual, of the state's type)."""
        for s in range(2):
            e = side_entity[k, s]
            iu = side_ua[k, s]
            ua = x[6 * nE + iu] if iu < nR else 0.0
            scale[s] = 1.0 - ua * side_inv_len[k, s]
            for i in range(3):
                acc = zero
                for j in range(3):
                    acc += R[e, i, j] * rel[k, s, j]
                arms[s, i] = scale[s] * acc
                xs[s, i] = ref[e, i] + trans[e, i] + arms[s, i]
        eA = side_entity[k, 0]
        eB = side_entity[k, 1]
        for i in range(3):
            d[i] = xs[1, i] - xs[0, i]
            for j in range(3):
                a1 = zero
                a2 = zero
                for m in range(3):
                    a1 += R[eA, i, m] * Rb[k, m, j]
                    a2 += R[eB, i, m] * Rb[k, m, j]
                E[i, j] = a1
                EB[i, j] = a2
        for i in range(3):
            acc = zero
            for m in range(3):
                acc += E[m, i] * d[m]
            q[i] = acc
            for j in range(3):
                acc = zero
                for m in range(3):
                    acc += E[m, i] * EB[m, j]
                Rr[i, j] = acc
        q[5] = np.arcsin(-Rr[0, 1]) * (180.0 / np.pi)
        q[3] = np.arctan(Rr[2, 1] / Rr[1, 1]) * (180.0 / np.pi)
        q[4] = np.arctan(Rr[0, 2] / Rr[0, 0]) * (180.0 / np.pi)

    @njit(cache=True, nogil=True)
    def _workspace(x, nE, nBu):
        dt = x.dtype
        nT = nE + 2
        return (np.zeros((nT, 3), dt), np.zeros((nT, 3, 3), dt), np.zeros((nT, 6), dt), np.zeros((nBu, 3), dt),
                np.zeros((2, 3), dt), np.zeros((2, 3), dt), np.zeros(3, dt), np.zeros((3, 3), dt),
                np.zeros((3, 3), dt), np.zeros((3, 3), dt), np.zeros(6, dt), np.zeros(3, dt), np.zeros(3, dt),
                np.zeros(3, dt), np.zeros(3, dt), np.zeros(2, dt))

    @njit(cache=True, nogil=True)
    def residual_kernel(x, out, only_entity, only_ua, nE, nR, ref, side_entity, side_ua, side_inv_len, rel, Rb, knots, origins, coeffs, rknots, rorigins, rcoeffs, rod_preload, rod_entity, rod_end2_bushing, rod_end2_sign, rod_axis_rel, rack_axis, shift,
                        load_entity, load_rel, load_F, load_M, rack_mm, preload_factor, act_entity, act_rel, act_dir, act_rate, act_target):
        ws = _workspace(x, nE, side_entity.shape[0])
        poses(x, nE, rack_mm, rack_axis, ws[0], ws[1])
        _core(x, out, only_entity, only_ua, ws, nE, nR, ref, side_entity, side_ua, side_inv_len, rel, Rb, knots, origins, coeffs, rknots, rorigins, rcoeffs, rod_preload, rod_entity, rod_end2_bushing, rod_end2_sign, rod_axis_rel, rack_axis, shift,
              load_entity, load_rel, load_F, load_M, rack_mm, preload_factor, act_entity, act_rel, act_dir, act_rate, act_target)

    @njit(cache=True, nogil=True)
    def _core(x, out, only_entity, only_ua, ws, nE, nR, ref, side_entity, side_ua, side_inv_len, rel, Rb, knots, origins, coeffs, rknots, rorigins, rcoeffs, rod_preload, rod_entity, rod_end2_bushing, rod_end2_sign, rod_axis_rel, rack_axis, shift,
              load_entity, load_rel, load_F, load_M, rack_mm, preload_factor, act_entity, act_rel, act_dir, act_rate, act_target):
        """The residual for poses already in ws[0] (trans) and ws[1] (R)."""
        trans, R, W, Fall, xs, arms, d, E, EB, Rr, q, Fl, Ml, Fg, Mg, scale = ws
        zero = 0.0 * x[0]
        nT = nE + 2
        for e in range(nT):
            for i in range(6):
                W[e, i] = 0.0
        nBu = side_entity.shape[0]
        for k in range(nBu):
            for i in range(3):
                Fall[k, i] = 0.0
        for k in range(nBu):
            if only_entity >= 0 or only_ua >= 0:
                # Jacobian column of one element: bushings not attached to it contribute nothing
                if (side_entity[k, 0] != only_entity and side_entity[k, 1] != only_entity
                        and side_ua[k, 0] != only_ua and side_ua[k, 1] != only_ua):
                    continue
            bushing_kinematics(x, zero, k, nE, nR, ref, trans, R, side_entity, side_ua, side_inv_len, rel, Rb,
                                scale, arms, xs, d, E, EB, Rr, q)
            if shift.shape[0]:  # the steering gear's prescribed offset (model.Layout.bushing_shift)
                for i in range(6):
                    q[i] -= rack_mm * shift[k, i]
            eA = side_entity[k, 0]
            eB = side_entity[k, 1]
            for i in range(3):
                Fl[i] = curve_force(q[i], 6 * k + i, knots, origins, coeffs)
                Ml[i] = curve_force(q[3 + i], 6 * k + 3 + i, knots, origins, coeffs)
            for i in range(3):
                a1 = 0.0 * x[0]
                a2 = 0.0 * x[0]
                for m in range(3):
                    a1 += E[i, m] * Fl[m]
                    a2 += E[i, m] * Ml[m]
                Fg[i] = a1
                Mg[i] = a2
                Fall[k, i] = a1
            # side A: +F at xA, +M + d x F ; side B: -F at xB, -M ; moments about entity centres
            aA = arms[0]
            aB = arms[1]
            W[eA, 0] += Fg[0]
            W[eA, 1] += Fg[1]
            W[eA, 2] += Fg[2]
            W[eA, 3] += Mg[0] + (d[1] + aA[1]) * Fg[2] - (d[2] + aA[2]) * Fg[1]
            W[eA, 4] += Mg[1] + (d[2] + aA[2]) * Fg[0] - (d[0] + aA[0]) * Fg[2]
            W[eA, 5] += Mg[2] + (d[0] + aA[0]) * Fg[1] - (d[1] + aA[1]) * Fg[0]
            W[eB, 0] -= Fg[0]
            W[eB, 1] -= Fg[1]
            W[eB, 2] -= Fg[2]
            W[eB, 3] -= Mg[0] + aB[1] * Fg[2] - aB[2] * Fg[1]
            W[eB, 4] -= Mg[1] + aB[2] * Fg[0] - aB[0] * Fg[2]
            W[eB, 5] -= Mg[2] + aB[0] * Fg[1] - aB[1] * Fg[0]
        for l in range(load_entity.shape[0]):
            e = load_entity[l]
            if only_entity >= 0 and e != only_entity:
                continue
            for i in range(3):
                acc = 0.0 * x[0]
                for j in range(3):
                    acc += R[e, i, j] * load_rel[l, j]
                arms[0, i] = acc
            F0, F1, F2 = load_F[l, 0], load_F[l, 1], load_F[l, 2]
            W[e, 0] += F0
            W[e, 1] += F1
            W[e, 2] += F2
            W[e, 3] += load_M[l, 0] + arms[0, 1] * F2 - arms[0, 2] * F1
            W[e, 4] += load_M[l, 1] + arms[0, 2] * F0 - arms[0, 0] * F2
            W[e, 5] += load_M[l, 2] + arms[0, 0] * F1 - arms[0, 1] * F0
        for l in range(act_entity.shape[0]):
            e = act_entity[l]
            if only_entity >= 0 and e != only_entity:
                continue
            fm = _pad_force(zero, e, l, trans, R, act_rel, act_dir, act_rate, act_target, arms)
            F0, F1, F2 = fm * act_dir[l, 0], fm * act_dir[l, 1], fm * act_dir[l, 2]
            W[e, 0] += F0
            W[e, 1] += F1
            W[e, 2] += F2
            W[e, 3] += arms[0, 1] * F2 - arms[0, 2] * F1
            W[e, 4] += arms[0, 2] * F0 - arms[0, 0] * F2
            W[e, 5] += arms[0, 0] * F1 - arms[0, 1] * F0
        for e in range(nE):
            for i in range(6):
                out[6 * e + i] = W[e, i]
        for r in range(nR):
            e = rod_entity[r]
            b = rod_end2_bushing[r]
            L = np.sqrt(rod_axis_rel[r, 0] ** 2 + rod_axis_rel[r, 1] ** 2 + rod_axis_rel[r, 2] ** 2)
            dot = 0.0 * x[0]
            for i in range(3):
                acc = 0.0 * x[0]
                for j in range(3):
                    acc += R[e, i, j] * rod_axis_rel[r, j]
                dot += rod_end2_sign[r] * Fall[b, i] * (-acc / L)
            ua = x[6 * nE + r]
            out[6 * nE + r] = dot - (curve_force(ua, r, rknots, rorigins, rcoeffs) + preload_factor * rod_preload[r])

    @njit(cache=True, nogil=True)
    def _add_rod_readings(J, c, k, dF, R, nE, nR, rod_entity, rod_end2_bushing, rod_end2_sign, rod_axis_rel):
        """Column ``c``: what each spring rod whose second end is bushing ``k`` reads of the change
        ``dF`` of that bushing's force (its axial projection, as in the residual)."""
        for r in range(nR):
            if rod_end2_bushing[r] != k:
                continue
            er = rod_entity[r]
            L = np.sqrt(rod_axis_rel[r, 0] ** 2 + rod_axis_rel[r, 1] ** 2 + rod_axis_rel[r, 2] ** 2)
            dot = 0.0
            for m in range(3):
                acc = 0.0
                for n in range(3):
                    acc += R[er, m, n] * rod_axis_rel[r, n]
                dot += dF[m] * (-acc / L)
            J[6 * nE + r, c] += rod_end2_sign[r] * dot

    @njit(cache=True, nogil=True)
    def _body_columns(x, J, h, nE, nR, ref, side_entity, side_ua, side_inv_len, rel, Rb, knots, origins, coeffs,
                      rod_entity, rod_end2_bushing, rod_end2_sign, rod_axis_rel, rack_axis, shift, rack_mm,
                      load_entity, load_rel, load_F, act_entity, act_rel, act_dir, act_rate, act_target):
        """The Jacobian's columns of the bodies' translations and rotations (6 e + j), by forward
        differentiation in real arithmetic, once per bushing side.

        Per bushing, the residual's own chain is evaluated once (arms, separation d, frames E
        and E_B, local deflections q, curves g and slopes g', wrenches), then differentiated for
        each coordinate of each side's entity:

        - a translation (unit u) turns nothing: dd = -+u, dq = E^T dd (the angles stay), dF_local
          = g'(q) dq;
        - a rotation (angle j) turns the entity's arm and frame: dR/d(angle j) is the complex step
          of the 3x3 rotation alone; d arm = scale dR rel, dE = dR R_b (side A) or dE_B (side
          B), dq = dE^T d + E^T dd, and the angles' derivatives of arcsin and arctan of R_rel =
          E^T E_B.

        The wrenches follow (dF = dE g + E g' dq; side A: dF and dM + (dd + da_A) x F + (d +
        a_A) x dF, side B the opposite of F and M + a_B x F), then the spring rod reading the
        bushing, the loads and the wheel pads on the entity. The same numbers as the complex step
        of the whole residual to rounding (tests/test_kernel.py).
        """
        N = x.shape[0]
        nT = nE + 2
        trans = np.zeros((nT, 3))
        R = np.zeros((nT, 3, 3))
        poses(x, nE, rack_mm, rack_axis, trans, R)
        dR = np.zeros((nE, 3, 3, 3))  # dR[e, j] = d R[e] / d angle j
        Rc = np.zeros((3, 3), np.complex128)
        for e in range(nE):
            for j in range(3):
                a = x[6 * e + 3] + (1j * h if j == 0 else 0j)
                b = x[6 * e + 4] + (1j * h if j == 1 else 0j)
                c = x[6 * e + 5] + (1j * h if j == 2 else 0j)
                _rot(a, b, c, Rc)
                for m in range(3):
                    for n in range(3):
                        dR[e, j, m, n] = Rc[m, n].imag / h
        for e in range(nE):
            for j in range(6):
                for r in range(N):
                    J[r, 6 * e + j] = 0.0
        nBu = side_entity.shape[0]
        Fall = np.zeros((nBu, 3))
        arms = np.empty((2, 3))
        xs = np.empty((2, 3))
        darms = np.zeros((2, 3))
        d = np.empty(3)
        dd = np.empty(3)
        E = np.empty((3, 3))
        EB = np.empty((3, 3))
        dE = np.zeros((3, 3))
        dEB = np.zeros((3, 3))
        Rr = np.empty((3, 3))
        dRr = np.empty((3, 3))
        q = np.empty(6)
        dq = np.empty(6)
        g = np.empty(6)
        slope = np.empty(6)
        dgl = np.empty(6)
        Fg = np.empty(3)
        Mg = np.empty(3)
        dFg = np.empty(3)
        dMg = np.empty(3)
        scale = np.empty(2)
        deg = 180.0 / np.pi
        for k in range(nBu):
            eA = side_entity[k, 0]
            eB = side_entity[k, 1]
            if (eA >= nE and eB >= nE) or eA == eB:
                continue  # nothing moves it, or it moves rigidly with its one entity
            bushing_kinematics(x, 0.0, k, nE, nR, ref, trans, R, side_entity, side_ua, side_inv_len, rel, Rb,
                                scale, arms, xs, d, E, EB, Rr, q)
            if shift.shape[0]:  # the offset does not depend on x: the same dq, g and g' at the shifted q
                for i in range(6):
                    q[i] -= rack_mm * shift[k, i]
            for i in range(6):
                g[i] = curve_force(q[i], 6 * k + i, knots, origins, coeffs)
                slope[i] = _curve_slope(q[i], 6 * k + i, knots, origins, coeffs)
            for i in range(3):
                Fg[i] = E[i, 0] * g[0] + E[i, 1] * g[1] + E[i, 2] * g[2]
                Mg[i] = E[i, 0] * g[3] + E[i, 1] * g[4] + E[i, 2] * g[5]
                Fall[k, i] = Fg[i]
            for s in range(2):
                e = side_entity[k, s]
                if e >= nE:
                    continue
                sigma = 1.0 if s == 1 else -1.0
                for j in range(6):
                    c = 6 * e + j
                    if j < 3:  # translation along axis j: d moves by sigma u_j, nothing turns
                        for i in range(3):
                            dd[i] = sigma if i == j else 0.0
                            darms[s, i] = 0.0
                            for n in range(3):
                                dE[i, n] = 0.0
                                dEB[i, n] = 0.0
                        for i in range(3):
                            dq[i] = sigma * E[j, i]
                            dq[3 + i] = 0.0
                    else:  # rotation about angle j - 3: the side's arm and frame turn
                        jr = j - 3
                        for i in range(3):
                            acc = 0.0
                            for m in range(3):
                                acc += dR[e, jr, i, m] * rel[k, s, m]
                            darms[s, i] = scale[s] * acc
                        for i in range(3):
                            dd[i] = sigma * darms[s, i]
                            for n in range(3):
                                acc = 0.0
                                for m in range(3):
                                    acc += dR[e, jr, i, m] * Rb[k, m, n]
                                dE[i, n] = acc if s == 0 else 0.0
                                dEB[i, n] = acc if s == 1 else 0.0
                        for i in range(3):
                            acc = 0.0
                            for m in range(3):
                                acc += dE[m, i] * d[m] + E[m, i] * dd[m]
                            dq[i] = acc
                            for n in range(3):
                                acc = 0.0
                                for m in range(3):
                                    acc += dE[m, i] * EB[m, n] + E[m, i] * dEB[m, n]
                                dRr[i, n] = acc
                        dq[5] = -dRr[0, 1] / np.sqrt(1.0 - Rr[0, 1] * Rr[0, 1]) * deg
                        dq[3] = (dRr[2, 1] * Rr[1, 1] - Rr[2, 1] * dRr[1, 1]) / (Rr[1, 1] ** 2 + Rr[2, 1] ** 2) * deg
                        dq[4] = (dRr[0, 2] * Rr[0, 0] - Rr[0, 2] * dRr[0, 0]) / (Rr[0, 0] ** 2 + Rr[0, 2] ** 2) * deg
                    for i in range(6):
                        dgl[i] = slope[i] * dq[i]
                    for i in range(3):
                        dFg[i] = (dE[i, 0] * g[0] + dE[i, 1] * g[1] + dE[i, 2] * g[2]
                                  + E[i, 0] * dgl[0] + E[i, 1] * dgl[1] + E[i, 2] * dgl[2])
                        dMg[i] = (dE[i, 0] * g[3] + dE[i, 1] * g[4] + dE[i, 2] * g[5]
                                  + E[i, 0] * dgl[3] + E[i, 1] * dgl[4] + E[i, 2] * dgl[5])
                    if eA < nE:
                        rA = 6 * eA
                        # d[M + (d + a_A) x F] = dM + (dd + da_A) x F + (d + a_A) x dF
                        lx, ly, lz = d[0] + arms[0, 0], d[1] + arms[0, 1], d[2] + arms[0, 2]
                        dlx, dly, dlz = dd[0] + darms[0, 0], dd[1] + darms[0, 1], dd[2] + darms[0, 2]
                        J[rA + 0, c] += dFg[0]
                        J[rA + 1, c] += dFg[1]
                        J[rA + 2, c] += dFg[2]
                        J[rA + 3, c] += dMg[0] + dly * Fg[2] - dlz * Fg[1] + ly * dFg[2] - lz * dFg[1]
                        J[rA + 4, c] += dMg[1] + dlz * Fg[0] - dlx * Fg[2] + lz * dFg[0] - lx * dFg[2]
                        J[rA + 5, c] += dMg[2] + dlx * Fg[1] - dly * Fg[0] + lx * dFg[1] - ly * dFg[0]
                    if eB < nE:
                        rB = 6 * eB
                        bx, by, bz = arms[1, 0], arms[1, 1], arms[1, 2]
                        dbx, dby, dbz = darms[1, 0], darms[1, 1], darms[1, 2]
                        J[rB + 0, c] -= dFg[0]
                        J[rB + 1, c] -= dFg[1]
                        J[rB + 2, c] -= dFg[2]
                        J[rB + 3, c] -= dMg[0] + dby * Fg[2] - dbz * Fg[1] + by * dFg[2] - bz * dFg[1]
                        J[rB + 4, c] -= dMg[1] + dbz * Fg[0] - dbx * Fg[2] + bz * dFg[0] - bx * dFg[2]
                        J[rB + 5, c] -= dMg[2] + dbx * Fg[1] - dby * Fg[0] + bx * dFg[1] - by * dFg[0]
                    _add_rod_readings(J, c, k, dFg, R, nE, nR, rod_entity, rod_end2_bushing, rod_end2_sign,
                                      rod_axis_rel)
                    darms[s, 0] = darms[s, 1] = darms[s, 2] = 0.0
        # a spring rod's axis turns with the rod: its reading of the (unchanged) bushing force
        for r in range(nR):
            er = rod_entity[r]
            if er >= nE:
                continue
            b = rod_end2_bushing[r]
            L = np.sqrt(rod_axis_rel[r, 0] ** 2 + rod_axis_rel[r, 1] ** 2 + rod_axis_rel[r, 2] ** 2)
            for j in range(3):
                dot = 0.0
                for m in range(3):
                    acc = 0.0
                    for n in range(3):
                        acc += dR[er, j, m, n] * rod_axis_rel[r, n]
                    dot += Fall[b, m] * (-acc / L)
                J[6 * nE + r, 6 * er + 3 + j] += rod_end2_sign[r] * dot
        # loads: the application point turns with the entity (a translation changes nothing)
        for l in range(load_entity.shape[0]):
            e = load_entity[l]
            if e >= nE:
                continue
            F0, F1, F2 = load_F[l, 0], load_F[l, 1], load_F[l, 2]
            for j in range(3):
                c = 6 * e + 3 + j
                a0 = dR[e, j, 0, 0] * load_rel[l, 0] + dR[e, j, 0, 1] * load_rel[l, 1] + dR[e, j, 0, 2] * load_rel[l, 2]
                a1 = dR[e, j, 1, 0] * load_rel[l, 0] + dR[e, j, 1, 1] * load_rel[l, 1] + dR[e, j, 1, 2] * load_rel[l, 2]
                a2 = dR[e, j, 2, 0] * load_rel[l, 0] + dR[e, j, 2, 1] * load_rel[l, 1] + dR[e, j, 2, 2] * load_rel[l, 2]
                J[6 * e + 3, c] += a1 * F2 - a2 * F1
                J[6 * e + 4, c] += a2 * F0 - a0 * F2
                J[6 * e + 5, c] += a0 * F1 - a1 * F0
        # wheel pads: the pad's travel along its direction, and so its force, follows the contact
        # point, which moves with the entity and turns with it
        for l in range(act_entity.shape[0]):
            e = act_entity[l]
            if e >= nE:
                continue
            fm = _pad_force(0.0, e, l, trans, R, act_rel, act_dir, act_rate, act_target, arms)
            F0, F1, F2 = fm * act_dir[l, 0], fm * act_dir[l, 1], fm * act_dir[l, 2]
            for j in range(6):
                c = 6 * e + j
                ddisp = 0.0
                for i in range(3):
                    if j < 3:
                        darms[0, i] = 0.0
                        ddisp += act_dir[l, i] if i == j else 0.0
                    else:
                        acc = 0.0
                        for m in range(3):
                            acc += dR[e, j - 3, i, m] * act_rel[l, m]
                        darms[0, i] = acc
                        ddisp += acc * act_dir[l, i]
                dfm = -act_rate[l] * ddisp
                d0, d1, d2 = dfm * act_dir[l, 0], dfm * act_dir[l, 1], dfm * act_dir[l, 2]
                a0, a1, a2 = arms[0, 0], arms[0, 1], arms[0, 2]
                b0, b1, b2 = darms[0, 0], darms[0, 1], darms[0, 2]
                J[6 * e + 0, c] += d0
                J[6 * e + 1, c] += d1
                J[6 * e + 2, c] += d2
                J[6 * e + 3, c] += b1 * F2 - b2 * F1 + a1 * d2 - a2 * d1
                J[6 * e + 4, c] += b2 * F0 - b0 * F2 + a2 * d0 - a0 * d2
                J[6 * e + 5, c] += b0 * F1 - b1 * F0 + a0 * d1 - a1 * d0

    @njit(cache=True, nogil=True)
    def jacobian_kernel(x, J, f, h, nE, nR, ref, side_entity, side_ua, side_inv_len, rel, Rb, knots, origins, coeffs, rknots, rorigins, rcoeffs, rod_preload, rod_entity, rod_end2_bushing, rod_end2_sign, rod_axis_rel, rack_axis, shift,
                        load_entity, load_rel, load_F, load_M, rack_mm, preload_factor, act_entity, act_rel, act_dir, act_rate, act_target):
        """f and the Jacobian: the bodies' columns in closed form (:func:`_body_columns`), the
        spring rods' axial-deformation columns by the complex
        step (each re-evaluates only the bushings its rod's ends touch)."""
        N = x.shape[0]
        residual_kernel(x, f, -1, -1, nE, nR, ref, side_entity, side_ua, side_inv_len, rel, Rb, knots, origins, coeffs, rknots, rorigins, rcoeffs, rod_preload, rod_entity, rod_end2_bushing, rod_end2_sign, rod_axis_rel, rack_axis, shift,
                        load_entity, load_rel, load_F, load_M, rack_mm, preload_factor, act_entity, act_rel, act_dir, act_rate, act_target)
        _body_columns(x, J, h, nE, nR, ref, side_entity, side_ua, side_inv_len, rel, Rb, knots, origins, coeffs,
                      rod_entity, rod_end2_bushing, rod_end2_sign, rod_axis_rel, rack_axis, shift, rack_mm,
                      load_entity, load_rel, load_F, act_entity, act_rel, act_dir, act_rate, act_target)
        if N == 6 * nE:
            return
        xc = np.zeros(N, np.complex128)
        for i in range(N):
            xc[i] = x[i]
        out = np.zeros(N, np.complex128)
        ws = _workspace(xc, nE, side_entity.shape[0])
        poses(xc, nE, rack_mm, rack_axis, ws[0], ws[1])
        for k in range(6 * nE, N):
            xc[k] = x[k] + 1j * h
            _core(xc, out, -1, k - 6 * nE, ws, nE, nR, ref, side_entity, side_ua, side_inv_len, rel, Rb, knots, origins, coeffs, rknots, rorigins, rcoeffs, rod_preload, rod_entity, rod_end2_bushing, rod_end2_sign, rod_axis_rel, rack_axis, shift,
                  load_entity, load_rel, load_F, load_M, rack_mm, preload_factor, act_entity, act_rel, act_dir, act_rate, act_target)
            xc[k] = x[k]
            for i in range(N):
                J[i, k] = out[i].imag / h

    @njit(cache=True, nogil=True)
    def stats_kernel(f, mmask, tol_N, tol_Nmm):
        """(all finite, max |force balance|, max |moment balance|, norm of the scaled residual)."""
        fN = 0.0
        fM = 0.0
        s2 = 0.0
        finite = True
        for i in range(f.shape[0]):
            v = f[i]
            if not np.isfinite(v):
                finite = False
            a = abs(v)
            if mmask[i]:
                if a > fM:
                    fM = a
                s2 += (v / tol_Nmm) ** 2
            else:
                if a > fN:
                    fN = a
                s2 += (v / tol_N) ** 2
        return finite, fN, fM, np.sqrt(s2)


    @njit(cache=True, nogil=True)
    def _trial(x, dx, alpha, x1, f1, offset, mmask, tol_N, tol_Nmm, margs, aargs):
        """x1 = x + alpha dx, f1 = f(x1) - offset; returns (finite, max force, max moment, merit)."""
        for i in range(x.shape[0]):
            x1[i] = x[i] + alpha * dx[i]
        residual_kernel(x1, f1, -1, -1, *margs, *aargs)
        for i in range(x.shape[0]):
            f1[i] -= offset[i]
        finite, fN, fM, merit = stats_kernel(f1, mmask, tol_N, tol_Nmm)
        return finite, fN, fM, (merit if finite else np.inf)

    @njit(cache=True, nogil=True)
    def _tangent(x, J, f, offset, h, margs, aargs):
        """J and f = f(x) - offset at x."""
        jacobian_kernel(x, J, f, h, *margs, *aargs)
        for i in range(x.shape[0]):
            f[i] -= offset[i]

    @njit(cache=True, nogil=True)
    def _step_scale(dx, mmask, max_rot):
        """The trust region on rotations: the factor (<= 1) that keeps every element rotation of
        the step ``dx`` within ``max_rot`` rad; -1.0 if ``dx`` is not finite."""
        rot = 0.0
        for i in range(dx.shape[0]):
            if not np.isfinite(dx[i]):
                return -1.0
            if mmask[i] and abs(dx[i]) > rot:
                rot = abs(dx[i])
        return max_rot / rot if rot > max_rot else 1.0

    @njit(cache=True, nogil=True)
    def newton_kernel(x0, J, have_J, offset, mmask, tol_N, tol_Nmm, max_it, max_rot, chord, line_search,
                      watchdog, h, margs, aargs):
        """The whole Newton iteration of :func:`virtual_kc.solver.newton._newton`, compiled.

        Same algorithm as the Python version: chord steps with a reused Jacobian while they cut
        the scaled residual by ``chord``; full Newton otherwise; trust region on rotations; a
        watchdog for full steps the merit test rejects; backtracking line search. ``J`` is used
        (if ``have_J``) and overwritten with the last Jacobian. Returns (status, x, iterations, f,
        J fresh at x), status 1 = converged, 0 = not converged, -1 = stalled or not finite.
        """
        N = x0.shape[0]
        x = x0.copy()
        f = np.empty(N)
        x1 = np.empty(N)
        f1 = np.empty(N)
        x2 = np.empty(N)
        f2 = np.empty(N)
        J2 = np.empty((N, N))
        zero = np.zeros(N)
        looks_left = WATCHDOG_LOOKS if watchdog else 0  # failed watchdog looks allowed in this solve
        if have_J:
            finite, fN, fM, merit0 = _trial(x0, zero, 0.0, x, f, offset, mmask, tol_N, tol_Nmm, margs, aargs)
            fresh = False
        else:
            _tangent(x, J, f, offset, h, margs, aargs)
            finite, fN, fM, merit0 = stats_kernel(f, mmask, tol_N, tol_Nmm)
            fresh = True
        it = 0
        while True:
            if not finite:
                return -1, x, it, f, fresh
            if fN <= tol_N and fM <= tol_Nmm:
                return 1, x, it, f, fresh
            if it >= max_it:
                return 0, x, it, f, fresh
            dx = np.linalg.solve(J, -f)
            alpha = _step_scale(dx, mmask, max_rot)
            if alpha < 0.0:
                return -1, x, it, f, fresh
            finite1, fN1, fM1, merit1 = _trial(x, dx, alpha, x1, f1, offset, mmask, tol_N, tol_Nmm, margs, aargs)
            if not fresh and not merit1 < chord * merit0:
                _tangent(x, J, f, offset, h, margs, aargs)  # the old tangent no longer serves
                fresh = True
                continue
            if looks_left > 0 and line_search and fresh and alpha == 1.0 and finite1 and not merit1 < merit0:
                # Watchdog: the merit (scaled residual norm) is not the distance to the solution,
                # and a full Newton step that raises it is often still on its way (from rest
                # under a large load, say). Look one Newton step further, from x1: if that step
                # is full too (within the trust region) and lands below the merit at x, keep both
                # steps; if not, back off from x as before. Each look costs a Jacobian, and looks
                # that fail say the line search is needed here: after WATCHDOG_LOOKS, no more.
                _tangent(x1, J2, f2, offset, h, margs, aargs)
                dx2 = np.linalg.solve(J2, -f2)
                alpha2 = _step_scale(dx2, mmask, max_rot)
                if alpha2 == 1.0:
                    finite2, fN2, fM2, merit2 = _trial(x1, dx2, alpha2, x2, f2, offset, mmask, tol_N, tol_Nmm,
                                                       margs, aargs)
                    if finite2 and merit2 < 0.1 * merit0:
                        it += 2
                        contraction = merit2 / merit0
                        x[:] = x2
                        f[:] = f2
                        J[:, :] = J2
                        finite, fN, fM, merit0 = finite2, fN2, fM2, merit2
                        if fN <= tol_N and fM <= tol_Nmm:
                            return 1, x, it, f, False
                        if contraction < 0.1:
                            fresh = False  # J (made at x1) still serves: keep it for the next steps
                        else:
                            _tangent(x, J, f, offset, h, margs, aargs)
                            fresh = True
                        continue
                looks_left -= 1
            while line_search and not merit1 < merit0:
                alpha *= 0.5
                if alpha < 1.0 / 64:
                    return -1, x, it + 1, f, fresh
                finite1, fN1, fM1, merit1 = _trial(x, dx, alpha, x1, f1, offset, mmask, tol_N, tol_Nmm, margs,
                                                   aargs)
            it += 1
            contraction = merit1 / merit0 if merit0 > 0 else 0.0
            x[:] = x1
            f[:] = f1
            finite, fN, fM, merit0 = finite1, fN1, fM1, merit1
            if finite and fN <= tol_N and fM <= tol_Nmm:
                return 1, x, it, f, False
            if not fresh:
                continue
            if contraction < 0.1:
                fresh = False  # converging fast: keep the tangent for the next iterations
            else:
                _tangent(x, J, f, offset, h, margs, aargs)
                fresh = True


_PACKED = weakref.WeakKeyDictionary()


def model_args(model):
    """The model's arrays in the order the kernel takes them (cached per layout)."""
    L = model.layout
    try:
        return _PACKED[L]
    except KeyError:
        pass
    bc, rc = L.bushing_curves, L.rod_axial
    c64 = np.ascontiguousarray
    rk = rc.knots if len(rc) else np.zeros((0, 0))
    ro = rc.origins if len(rc) else np.zeros((0, 1))
    rco = rc.coeffs if len(rc) else np.zeros((0, 1, 6))
    args = (np.int64(L.n_entities), np.int64(L.n_rods), c64(L.ref_mm), c64(L.side_entity.astype(np.int64)),
            c64(L.side_ua.astype(np.int64)), c64(L.side_inv_len), c64(L.bushing_rel_mm), c64(L.bushing_R),
            c64(bc.knots), c64(bc.origins), c64(bc.coeffs), c64(rk), c64(ro), c64(rco),
            c64(L.rod_preload_N), c64(L.rod_entity.astype(np.int64)), c64(L.rod_end2_bushing.astype(np.int64)),
            c64(L.rod_end2_sign), c64(L.rod_axis_rel_mm.reshape(-1, 3)), c64(model.rack_axis),
            c64(L.bushing_shift) if L.has_shift else np.zeros((0, 6)))
    _PACKED[L] = args
    return args


def action_args(action):
    c = np.ascontiguousarray
    return (c(action.load_entity.astype(np.int64)), c(action.load_rel_mm.reshape(-1, 3)),
            c(action.load_force_N.reshape(-1, 3)), c(action.load_moment_Nmm.reshape(-1, 3)),
            float(action.rack_mm), float(action.preload_factor), c(action.act_entity.astype(np.int64)),
            c(action.act_rel_mm.reshape(-1, 3)), c(action.act_dir.reshape(-1, 3)),
            c(action.act_rate_N_per_mm.astype(float)), c(action.act_target_mm.astype(float)))


def bind(model, action, h: float = COMPLEX_STEP):
    """(res(U), jac(U)) for one model and one action, with the arrays packed once."""
    args = model_args(model) + action_args(action)

    @compiled_call
    def res(U):
        out = np.empty(U.shape[0])
        residual_kernel(U, out, -1, -1, *args)
        return out

    @compiled_call
    def jac(U):
        N = U.shape[0]
        J = np.empty((N, N))
        f = np.empty(N)
        jacobian_kernel(U, J, f, h, *args)
        return f, J

    return res, jac


@compiled_call
def newton(model, action, x0, J, have_J, offset, mmask, tol_N, tol_Nmm, options, h: float = COMPLEX_STEP):
    """Run :func:`newton_kernel`; returns (status, x, iterations, f, J, fresh)."""
    N = x0.shape[0]
    Jw = np.array(J, dtype=float, order="C") if have_J else np.empty((N, N))
    off = np.zeros(N) if offset is None else np.ascontiguousarray(offset, dtype=float)
    status, x, it, f, fresh = newton_kernel(
        np.ascontiguousarray(x0, dtype=float), Jw, have_J, off, mmask, float(tol_N), float(tol_Nmm),
        int(options.max_iterations), float(options.max_rotation_step_rad), float(options.chord_contraction),
        bool(options.line_search), bool(options.watchdog), h, model_args(model), action_args(action))
    return status, x, it, f, Jw, fresh


@compiled_call
def stats(f, mmask, tol_N, tol_Nmm):
    """:func:`stats_kernel` called from Python (an interrupt during it raised as itself)."""
    return stats_kernel(f, mmask, tol_N, tol_Nmm)


@compiled_call
def residual(model, U, action):
    """f(U) for one state (N,), compiled."""
    out = np.zeros(U.shape[0])
    residual_kernel(np.ascontiguousarray(U, dtype=float), out, -1, -1, *model_args(model), *action_args(action))
    return out


@compiled_call
def jacobian(model, U, action, h: float = COMPLEX_STEP):
    """(f, J) at state U, exact (closed form and complex step, see :func:`jacobian_kernel`), compiled."""
    N = U.shape[0]
    J = np.empty((N, N))
    f = np.empty(N)
    jacobian_kernel(np.ascontiguousarray(U, dtype=float), J, f, h, *model_args(model), *action_args(action))
    return f, J
