"""Newton-Raphson with adaptive load stepping (paper Eq. 11 and Fig. 3).

``solve(model, load, start=None)`` ramps everything applied (loads, rack travel, spring preload,
wheel-pad target) from the start state to the load case. Each load step is solved by full Newton
with the exact Jacobian (closed form and complex step, see :mod:`.kernel`) and a backtracking
line search with a watchdog; when a step diverges or
stalls, it is halved, down to ``min_step``. A previous result passed as ``start`` is the warm start
(the previous state *and* the previous load, so only the increment is ramped).

Convergence: every force and axial balance below ``tol_N`` (N) and every moment balance below
``tol_Nmm`` (N*mm). The paper uses max|f| < 1e-5; so do the defaults. For very stiff models the
floating-point floor (``50 eps * size * stiffest rate``) is larger than 1e-5 N, and the tolerance
is raised to it; the result reports the tolerance used.
"""
from __future__ import annotations

import time
import weakref
from dataclasses import dataclass, replace

import numpy as np

from .loads import LoadCase, to_action
from . import kernel
from . import friction
from ..model.equations import Action, evaluate, jacobian
from .result import Equilibrium


@dataclass(frozen=True)
class SolverOptions:
    tol_N: float = 1e-5  # force and axial balances, N
    tol_Nmm: float = 1e-5  # moment balances, N*mm
    max_iterations: int = 40  # Newton iterations per load step
    load_steps: int = 1  # initial number of load steps (halved automatically on trouble)
    min_step: float = 1.0 / 4096  # smallest load-step fraction before giving up
    line_search: bool = True
    # a full step that raises the merit is kept if one more full Newton step from it cuts the
    # merit it started from tenfold (a watchdog, Chamberlain et al. 1982); else the line search backs off
    # (after kernel.WATCHDOG_LOOKS such failed looks in one load step it stops looking)
    watchdog: bool = True
    max_rotation_step_rad: float = 0.1  # trust region: largest element rotation per Newton step
    compiled: bool = True  # use the numba kernel when numba is installed (same equations)
    reuse_tangent: bool = True  # warm starts begin with the previous step's Jacobian (chord method)
    chord_contraction: float = 0.05  # a reused Jacobian is kept while each step cuts the residual this much


DEFAULT_OPTIONS = SolverOptions()
LIMIT_ITERATIONS = 50  # solves of the force-dependent friction limits' fixed point, at most
LIMIT_TOLERANCE = 1.0  # the fixed point ends when no limit changes by more than this times the force tolerance


_PER_LAYOUT = weakref.WeakKeyDictionary()  # layout -> (floor_N, floor_Nmm, moment mask), made once


def _layout_constants(model):
    L = model.layout
    try:
        return _PER_LAYOUT[L]
    except KeyError:
        floor_N = 50 * np.finfo(float).eps * L.size_mm * max(L.max_rate, 1.0)
        m = np.zeros(model.n_unknowns, bool)
        for e in range(L.n_entities):
            m[6 * e + 3: 6 * e + 6] = True
        c = _PER_LAYOUT[L] = (floor_N, floor_N * L.size_mm, m)
        return c


def _tolerances(model, options):
    floor_N, floor_Nmm = _layout_constants(model)[:2]
    return max(options.tol_N, floor_N), max(options.tol_Nmm, floor_Nmm)


def _moment_mask(model):
    return _layout_constants(model)[2]


def tolerances(model, options: SolverOptions = DEFAULT_OPTIONS) -> tuple:
    """(force, moment) tolerances a solve of ``model`` with ``options`` uses, N and N*mm: the
    options', raised to the floating-point floor of the model's size and stiffest rate."""
    return _tolerances(model, options)


def moment_mask(model) -> np.ndarray:
    """Per unknown of ``model``, True for the rotations (their balance rows are moments)."""
    return _moment_mask(model).copy()


def _norms(f, mmask):
    """(max |force balance|, max |moment balance|); compiled when numba is there (the same maxima;
    numpy's when a value is not finite, which it propagates)."""
    if kernel.AVAILABLE:
        finite, fN, fM, _ = kernel.stats(f, mmask, 1.0, 1.0)
        if finite:
            return fN, fM
    fN = np.abs(f[~mmask]).max(initial=0.0)
    fM = np.abs(f[mmask]).max(initial=0.0)
    return fN, fM


def _getrs():
    from scipy.linalg.lapack import dgetrs  # numpy path only: scipy is not imported otherwise

    return dgetrs


class _Tangent:
    """A Jacobian (LU factors made on first use), and whether it was computed at the current iterate."""

    __slots__ = ("J", "_lu", "fresh")

    def __init__(self, J, fresh):
        self.J = J
        self._lu = None
        self.fresh = fresh

    @property
    def lu(self):
        if self._lu is None:
            from scipy.linalg.lapack import dgetrf  # numpy path only: scipy is not imported otherwise

            lu, piv, info = dgetrf(self.J)
            self._lu = (lu, piv)
        return self._lu


def _newton(model, U, action, tol_N, tol_Nmm, mmask, options, tangent=None, offset=None):
    """Newton at fixed action. Returns (ok, U, iterations, f, tangent).

    With a ``tangent`` from an earlier state (a warm start), the iterations first reuse its
    factorisation (the chord method); as soon as a step fails to cut the scaled residual by
    ``options.chord_contraction`` the Jacobian is recomputed at the current iterate (full Newton).
    With numba, the same algorithm runs compiled (:func:`virtual_kc.solver.kernel.newton_kernel`).
    """
    if options.compiled and kernel.AVAILABLE:
        status, x, it, f, J, fresh = kernel.newton(
            model, action, U, None if tangent is None else tangent.J, tangent is not None, offset, mmask,
            tol_N, tol_Nmm, options)
        return status == 1, (x if status >= 0 else U), it, f, _Tangent(J, fresh)
    res, jac = _bind(model, action, options)
    if offset is not None:  # homotopy term: solve f(U) - offset = 0
        res0, jac0 = res, jac
        res = lambda u: res0(u) - offset  # noqa: E731
        jac = lambda u: (lambda fj: (fj[0] - offset, fj[1]))(jac0(u))  # noqa: E731
    stats = _stats_function(mmask, tol_N, tol_Nmm)
    if tangent is None:
        f, J = jac(U)
        tangent = _Tangent(J, True)
    else:
        f = res(U)
        tangent.fresh = False
    finite, fN, fM, merit0 = stats(f)
    it = 0
    looks_left = kernel.WATCHDOG_LOOKS if options.watchdog else 0  # failed looks allowed (see newton_kernel)
    while True:
        if not finite:
            return False, U, it, f, tangent
        if fN <= tol_N and fM <= tol_Nmm:
            return True, U, it, f, tangent
        if it >= options.max_iterations:
            return False, U, it, f, tangent
        dx, alpha = _newton_step(tangent, f, mmask, options)
        if dx is None:
            return False, U, it, f, tangent
        U1 = U + alpha * dx
        f1 = res(U1)
        finite1, fN1, fM1, merit1 = stats(f1)
        if not finite1:
            merit1 = np.inf
        if not tangent.fresh and not merit1 < options.chord_contraction * merit0:
            # the old tangent no longer serves: recompute it here and redo the step
            f, J = jac(U)
            tangent = _Tangent(J, True)
            continue
        if (looks_left > 0 and options.line_search and tangent.fresh and alpha == 1.0 and finite1
                and not merit1 < merit0):
            # the watchdog (see newton_kernel): one more Newton step from U1; keep both if it is
            # full too and the two cut the merit at U tenfold, else back off from U as before
            f2, J2 = jac(U1)
            t2 = _Tangent(J2, True)
            dx2, alpha2 = _newton_step(t2, f2, mmask, options)
            if dx2 is not None and alpha2 == 1.0:
                U2 = U1 + alpha2 * dx2
                f2 = res(U2)
                finite2, fN2, fM2, merit2 = stats(f2)
                if finite2 and merit2 < 0.1 * merit0:
                    it += 2
                    contraction = merit2 / merit0
                    U, f, finite, fN, fM, merit0 = U2, f2, finite2, fN2, fM2, merit2
                    tangent = t2
                    if fN <= tol_N and fM <= tol_Nmm:
                        tangent.fresh = False
                        return True, U, it, f, tangent
                    if contraction < 0.1:
                        tangent.fresh = False  # made at U1, still serves: keep it
                    else:
                        f, J = jac(U)
                        tangent = _Tangent(J, True)
                    continue
            looks_left -= 1
        while not merit1 < merit0 and options.line_search:
            alpha *= 0.5
            if alpha < 1.0 / 64:
                return False, U, it + 1, f, tangent  # stalled
            U1 = U + alpha * dx
            f1 = res(U1)
            finite1, fN1, fM1, merit1 = stats(f1)
            if not finite1:
                merit1 = np.inf
        it += 1
        contraction = merit1 / merit0 if merit0 > 0 else 0.0
        U, f, finite, fN, fM, merit0 = U1, f1, finite1, fN1, fM1, merit1
        if finite and fN <= tol_N and fM <= tol_Nmm:
            return True, U, it, f, tangent
        if not tangent.fresh:
            continue  # the old tangent still contracts the residual fast: keep it (chord method)
        if contraction < 0.1:
            tangent.fresh = False  # converging fast: keep the factorisation for the next iterations
        else:
            f, J = jac(U)
            tangent = _Tangent(J, True)


def _newton_step(tangent, f, mmask, options):
    """(dx, alpha): the Newton step of ``tangent`` at residual ``f`` and its trust-region factor;
    (None, 0) when the step cannot be made (singular or not finite).

    Trust region on rotations: a Newton step that turns an element by more than
    max_rotation_step_rad (for example the free spin of a link between two ball joints, driven by
    the geometric stiffness of a poor intermediate iterate) is scaled down.
    """
    dx, info = _getrs()(tangent.lu[0], tangent.lu[1], -f)
    rot = np.abs(dx[mmask]).max(initial=0.0)
    if info != 0 or not np.isfinite(rot) or not np.all(np.isfinite(dx)):
        return None, 0.0
    return dx, (min(1.0, options.max_rotation_step_rad / rot) if rot > 0 else 1.0)


def _bind(model, action, options):
    """(res(U), jac(U)) of the chosen backend for this model and action."""
    if options.compiled and kernel.AVAILABLE:
        return kernel.bind(model, action)
    return (lambda u: _numpy_residual(model, u, action)), (lambda u: jacobian(model, u, action))


def _stats_function(mmask, tol_N, tol_Nmm):
    if kernel.AVAILABLE:
        return lambda f: kernel.stats(f, mmask, tol_N, tol_Nmm)

    def stats(f):
        fN, fM = _norms(f, mmask)
        scale = np.where(mmask, 1.0 / tol_Nmm, 1.0 / tol_N)
        return bool(np.all(np.isfinite(f))), fN, fM, float(np.linalg.norm(f * scale))
    return stats


def _numpy_residual(model, U, action):
    return evaluate(model, U[None, :], action)[0]


def solve(model, load: LoadCase, start: Equilibrium | None = None,
          options: SolverOptions = DEFAULT_OPTIONS, result_type: type = Equilibrium,
          friction_state=None) -> Equilibrium:
    """Solve the suspension under ``load``. Never raises for non-convergence: see ``result.converged``.

    Returns a ``result_type``: the solver's :class:`~.result.Equilibrium`, or a subclass of it
    (:class:`virtual_kc.analysis.result.SolveResult`, what :func:`virtual_kc.solve` returns, adds
    the geometry metrics to its channels).

    A model with friction elements starts from ``friction_state`` when given (a
    :class:`~virtual_kc.solver.friction.FrictionState` of this model), else from ``start``'s
    committed state when ``start`` is a result of this model, else from the fresh state.

    Force-dependent friction limits (:mod:`.friction`) are made consistent with the step's forces
    by a fixed point: solve with the state's limits, set them from the converged forces, solve
    again from there, until no limit changes by more than the force (N) or moment (N*mm)
    tolerance; ``iterations`` counts every Newton iteration of it."""
    fl = friction.layout_of(model)
    if fl is None or not fl.force_dependent:
        return _solve_once(model, load, start, options, result_type, friction_state)
    t0 = time.perf_counter()
    fstate = friction_state if friction_state is not None else friction.start_state(model, start)
    iterations = 0
    res = start
    for _ in range(LIMIT_ITERATIONS):
        res = _solve_once(model, load, res, options, result_type, fstate)
        iterations += res.iterations
        if not res.converged:
            return replace(res, iterations=iterations, solve_ms=1e3 * (time.perf_counter() - t0))
        new = friction.limits_at(fl, model, res.details)
        change = np.abs(new - fstate.limit)
        if np.all(change <= LIMIT_TOLERANCE * np.where(fl.rotational, res.tol_Nmm, res.tol_N)):
            return replace(res, iterations=iterations, solve_ms=1e3 * (time.perf_counter() - t0))
        fstate = fstate.with_limits(new)
    worst = int(np.argmax(change))
    return replace(res, converged=False, iterations=iterations, solve_ms=1e3 * (time.perf_counter() - t0),
                   message=f"did not converge: the force-dependent friction limits did not settle in "
                           f"{LIMIT_ITERATIONS} solves (largest change: {fl.names[worst]} {change[worst]:.4g})")


def _solve_once(model, load, start, options, result_type, friction_state) -> Equilibrium:
    """One Newton solve with load stepping (friction: with ``friction_state``'s limits)."""
    t0 = time.perf_counter()
    fstate = None
    if friction.layout_of(model) is not None:
        # friction elements: solve the model of the committed state (return mapping, see .friction)
        fstate = friction_state if friction_state is not None else friction.start_state(model, start)
        if fstate.model is not model:
            raise ValueError("friction_state: the state of another model")
        same_base = start is not None and start.friction_start is not None and start.friction_start.model is model
        model = fstate.effective
    else:
        same_base = False
    target = to_action(model, load)
    tol_N, tol_Nmm = _tolerances(model, options)
    mmask = _moment_mask(model)
    if start is not None and start.action.same_structure(target):
        U = start.x.copy()
        a0 = start.action
    else:
        U = np.zeros(model.n_unknowns)
        a0 = target.zero_like()
        if start is not None:
            U = start.x.copy()
            # a different structure (e.g. a wheel pad appears): it engages where the wheel is now
            a0 = _engage_at_current(model, target, start)
    lam = 0.0
    h0 = h = 1.0 / max(1, options.load_steps)
    iterations = 0
    substeps = 0
    halvings = 0
    f = None
    tangent = None
    if (start is not None and options.reuse_tangent and isinstance(start.tangent, _Tangent)
            and (start.model is model or same_base)):
        tangent = start.tangent
    # A start that is not in equilibrium here (another model, e.g. a changed stiffness in a
    # sensitivity study) is ramped away too: solve f(U, a(lam)) - (1 - lam) f(U0, a0) = 0, a
    # Newton homotopy that starts exactly at U0 and ends at the true equations.
    r0 = None
    if (start is not None and start.converged and (start.model is model or same_base) and a0 is start.action
            and start.tol_N <= tol_N and start.tol_Nmm <= tol_Nmm):
        # (a friction model's start: its committed state gives the same forces at its x, see .friction)
        pass  # the start's own converged state and action: in equilibrium here, no homotopy
    elif start is not None:
        r0 = _bind(model, a0, options)[0](U)
        fN0, fM0 = _norms(r0, mmask)
        if fN0 <= tol_N and fM0 <= tol_Nmm:
            r0 = None
    msg = "converged"
    ok = True
    while lam < 1.0 - 1e-15:
        step = min(h, 1.0 - lam)
        act = a0.blend(target, lam + step)
        offset = None if r0 is None else (1.0 - (lam + step)) * r0
        good, U1, it, f1, tangent = _newton(model, U, act, tol_N, tol_Nmm, mmask, options, tangent, offset)
        iterations += it
        if good:
            U, f = U1, f1
            lam += step
            substeps += 1
            if halvings and it <= 4:
                h = min(2 * h, h0)  # grow back after a halving, never beyond the requested step
        else:
            h = step / 2
            halvings += 1
            if h < options.min_step:
                ok = False
                # report the residual of the attempt that failed (at lam + step), not the
                # converged partial state: that is what says which equations cannot be met
                f = f1 if f1 is not None and np.all(np.isfinite(f1)) else _numpy_residual(model, U, act)
                fN, fM = _norms(f, mmask)
                lab = model.layout.equation_labels
                worst = ", ".join(f"{lab[i]} {f[i]:.4g}" for i in np.argsort(-np.abs(f * np.where(
                    mmask, 1.0 / tol_Nmm, 1.0 / tol_N)))[:3])
                msg = (f"did not converge: reached {100 * lam:.1f}% of the load; the next load step "
                       f"({100 * step:.3g}% of the load, the smallest allowed) failed with residuals "
                       f"{fN:.4g} N and {fM:.4g} N*mm, largest: {worst}")
                break
    final_action = target if ok else a0.blend(target, lam)
    if f is None:
        f = _numpy_residual(model, U, final_action)
    fN, fM = _norms(f, mmask)
    return result_type(model=model, load=load, action=final_action, x=U, converged=ok, message=msg,
                       iterations=iterations, substeps=substeps, residual_N=float(fN), residual_Nmm=float(fM),
                       residual_vector=f, tol_N=tol_N, tol_Nmm=tol_Nmm, load_fraction=lam if not ok else 1.0,
                       solve_ms=1e3 * (time.perf_counter() - t0), tangent=tangent, friction_start=fstate)


def _engage_at_current(model, target: Action, start: Equilibrium) -> Action:
    """Start action for a warm start whose structure differs (loads or actuators appear/disappear)."""
    a0 = target.zero_like()
    if len(target.act_entity):
        # a pad that appears is placed where the contact patch is now (no force jump)
        det = start.details
        disp = []
        for e, rel, n in zip(target.act_entity, target.act_rel_mm, target.act_dir):
            R = det["R"][0, e]
            p = det["centre"][0, e] + R @ rel
            disp.append(float((p - (model.layout.ref_mm[e] + rel)) @ n))
        a0 = Action(a0.load_entity, a0.load_rel_mm, a0.load_force_N, a0.load_moment_Nmm,
                    start.action.rack_mm, start.action.preload_factor, a0.act_entity, a0.act_rel_mm,
                    a0.act_dir, a0.act_rate_N_per_mm, np.array(disp))
    else:
        a0 = Action(a0.load_entity, a0.load_rel_mm, a0.load_force_N, a0.load_moment_Nmm,
                    start.action.rack_mm, start.action.preload_factor)
    return a0
