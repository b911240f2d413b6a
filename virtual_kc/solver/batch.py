"""Many solves at once: load-case sweeps and design-variant studies.

``solve_batch(items)`` takes ``(model, load_case)`` pairs (variants may share a model or not) and
returns one :class:`~.result.Equilibrium` per item, in order. Each item is warm-started from the nearest
of the recently solved items of the same model (nearest in the applied loads, rack travel, wheel
travel and preload), so a study laid out as a grid costs little more than a sweep even where the
grid's inner loop wraps around. With ``workers > 1`` the items are split into chains solved on
threads (the compiled kernel and LAPACK release the GIL; on a busy 2-core machine one worker is
often faster).

This is a loop over compiled solves, not a numpy batch axis: with the numba kernel one solve of
the paper's model costs about as much as a single vectorised residual call in numpy, and each
item keeps its own convergence report.
"""
from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .loads import to_action
from .newton import DEFAULT_OPTIONS, SolverOptions, solve

MEMORY = 64  # recently solved items kept per model as warm-start candidates


def _signature(action) -> np.ndarray:
    """A vector in which a distance means "how far apart two load cases are" (N, N*m, mm x 100)."""
    return np.concatenate([action.load_force_N.ravel(), action.load_moment_Nmm.ravel() / 1e3,
                           [100.0 * action.rack_mm, 1e3 * action.preload_factor],
                           100.0 * action.act_target_mm.ravel()])


class _Recent:
    """The last MEMORY converged results of one model, with their load signatures in one array."""

    def __init__(self):
        self.sigs = None
        self.results = []
        self.next = 0

    def add(self, result):
        sig = _signature(result.action)
        if self.sigs is None or self.sigs.shape[1] != sig.shape[0]:
            self.sigs = np.full((MEMORY, sig.shape[0]), np.inf)
            self.results = [None] * MEMORY
            self.next = 0
        self.sigs[self.next] = sig
        self.results[self.next] = result
        self.next = (self.next + 1) % MEMORY

    def nearest(self, sig):
        if self.sigs is None or self.sigs.shape[1] != sig.shape[0]:
            return None
        d = ((self.sigs - sig) ** 2).sum(axis=1)
        return self.results[int(np.argmin(d))]


def _chain(items, options, start):
    out = []
    recent = {}
    for mid, r in (start or {}).items():
        recent.setdefault(mid, _Recent()).add(r)
    for model, load in items:
        rec = recent.get(id(model))
        warm = rec.nearest(_signature(to_action(model, load))) if rec is not None else None
        r = solve(model, load, start=warm, options=options)
        if r.converged:
            recent.setdefault(id(model), _Recent()).add(r)
        out.append(r)
    return out


def solve_batch(items, *, options: SolverOptions = DEFAULT_OPTIONS, workers: int = 1, start=None):
    """Solve ``items`` = [(model, load_case), ...]. ``start``: optional {id(model): Equilibrium}."""
    items = list(items)
    if workers <= 1 or len(items) < 2 * workers:
        return _chain(items, options, start)
    n = len(items)
    bounds = [round(i * n / workers) for i in range(workers + 1)]
    chunks = [items[a:b] for a, b in zip(bounds[:-1], bounds[1:])]
    with ThreadPoolExecutor(max_workers=workers) as pool:
        parts = list(pool.map(lambda c: _chain(c, options, start), chunks))
    return [r for p in parts for r in p]
