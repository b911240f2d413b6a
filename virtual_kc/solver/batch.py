"""Many solves at once: load-case sweeps and design-variant studies.

``solve_batch(items)`` takes ``(model, load_case)`` pairs (variants may share a model or not) and
returns one :class:`SolveResult` per item, in order. Items of the same model are chained: each is
warm-started from the previous converged item of that model (its state, its load and its
Jacobian), so a study ordered along its parameters costs little more than a sweep. Items are
split into ``workers`` chains solved on threads; the compiled kernel and LAPACK release the GIL.

This is a loop over compiled solves, not a numpy batch axis: with the numba kernel one solve of
the paper's model costs about as much as a single vectorised residual call in numpy, and each
item keeps its own convergence report.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from .newton import DEFAULT_OPTIONS, SolverOptions, solve


def _chain(items, options, start):
    out = []
    prev = dict(start or {})
    for model, load in items:
        r = solve(model, load, start=prev.get(id(model)), options=options)
        if r.converged:
            prev[id(model)] = r
        out.append(r)
    return out


def solve_batch(items, *, options: SolverOptions = DEFAULT_OPTIONS, workers: int = 1, start=None):
    """Solve ``items`` = [(model, load_case), ...]. ``start``: optional {id(model): SolveResult}."""
    items = list(items)
    if workers <= 1 or len(items) < 2 * workers:
        return _chain(items, options, start)
    n = len(items)
    bounds = [round(i * n / workers) for i in range(workers + 1)]
    chunks = [items[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        parts = list(pool.map(lambda c: _chain(c, options, start), chunks))
    return [r for p in parts for r in p]
