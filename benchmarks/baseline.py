"""The paper's Newton code (Magri et al. 2024, Fig. 3), transcribed faithfully onto our residual.

This is the reference every speed-up in the benchmark table is measured against, in the same run
on the same machine. The paper's Python listing is::

    iter = 3; dim = 32; dx = 1e-7
    J = np.zeros((dim, dim)); u = np.zeros(dim)
    fl = f(u, Fext / iter)
    for i in range(1, iter + 1):
        error = 1
        while error > 1e-5:
            for k in range(dim):
                u[k] += dx
                f2 = f(u, Fext * i / iter)
                J[:, k] = (f2 - fl) / dx
                u[k] -= dx
            u = u - np.linalg.solve(J, fl)
            fl = f(u, Fext * i / iter)
            error = np.max(np.abs(fl))

What is the same: start from rest (u = 0); three load steps; ``f(u, Fext * i / iter)`` with
*everything* applied scaled by i/iter (loads, rack travel, spring preload factor, wheel-pad
target: ``Action.blend`` from the zero action, the same blend the fast solver uses); one residual
call per unknown for a forward-difference Jacobian with dx = 1e-7 (mm or rad); the full Newton
step ``np.linalg.solve``; convergence when max|f| < 1e-5 over every row (N and N*mm alike).

Also kept, because it is the paper's code: ``fl`` is not recomputed at the start of load steps 2
and 3, so their first Jacobian is built against the residual of the previous load level and their
first Newton step is (almost) zero. It costs one extra Jacobian per load step, as in the paper.

What is added, and only to make the loop terminate: at most ``max_iterations`` Newton iterations
per load step, and a stop on a non-finite residual. For very stiff models the floating-point floor
of the residual is above 1e-5 N and the paper's loop would never end; the result then says
``converged = False`` with the residual reached, and the benchmark reports it as such.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from virtual_kc.solver.loads import to_action
from virtual_kc.model.equations import evaluate

ITER = 3  # load steps (Fig. 3 line 1)
DX = 1e-7  # forward-difference step (line 3)
TOL = 1e-5  # max|f| (line 9)


@dataclass
class PaperResult:
    x: np.ndarray
    converged: bool
    iterations: int  # Newton iterations, all load steps
    residual_calls: int
    residual_max: float  # max|f| at the end
    solve_ms: float


def paper_solve(model, load, iter: int = ITER, dx: float = DX, tol: float = TOL,
                max_iterations: int = 30, residual_fn=None) -> PaperResult:
    """Solve ``load`` on ``model`` with the paper's Fig. 3 algorithm (see the module docstring).

    ``residual_fn(model, u, action) -> f`` replaces the residual; default: the numpy reference
    ``virtual_kc.model.equations.evaluate`` on one state. The benchmark also runs the same
    algorithm on the compiled kernel, to separate the gain of the algorithm from the kernel's.
    """
    t0 = time.perf_counter()
    target = to_action(model, load)
    zero = target.zero_like()
    actions = {}

    def f(u, lam):
        # f(u, Fext * lam): everything applied scaled by lam (built once per load level).
        a = actions.get(lam)
        if a is None:
            a = actions[lam] = zero.blend(target, lam)
        if residual_fn is not None:
            return residual_fn(model, u, a)
        return evaluate(model, u[None, :], a)[0]

    dim = model.n_unknowns
    J = np.zeros((dim, dim))
    u = np.zeros(dim)
    calls = 1
    fl = f(u, 1 / iter)
    iterations = 0
    ok = True
    error = float("inf")
    for i in range(1, iter + 1):
        lam = i / iter
        error = 1.0
        n = 0
        while error > tol:
            if n >= max_iterations:
                ok = False
                break
            for k in range(dim):
                u[k] += dx
                f2 = f(u, lam)
                J[:, k] = (f2 - fl) / dx
                u[k] -= dx
            calls += dim
            try:
                u = u - np.linalg.solve(J, fl)
            except np.linalg.LinAlgError:
                ok = False
                break
            fl = f(u, lam)
            calls += 1
            error = float(np.max(np.abs(fl)))
            n += 1
            iterations += 1
            if not np.isfinite(error):
                ok = False
                break
        if not ok:
            break
    return PaperResult(x=u, converged=ok and error <= tol, iterations=iterations, residual_calls=calls,
                       residual_max=error, solve_ms=1e3 * (time.perf_counter() - t0))
