"""Natural frequencies and mode shapes (issue #16): all modes of the paper's model at one
equilibrium, ``virtual_kc.analysis.modes.modes(result)`` timed from a converged SolveResult (the exact
tangent, the mass matrix, the condensation, the eigenproblem, the shapes, the kinetic-energy
fractions and the descriptions; the strain-energy fractions are computed on first use and timed
apart). Wall-clock median and best over repeats, and the CPU time (the machine is shared)."""
from __future__ import annotations

import statistics
import time

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.analysis.modes import modes

MODELS = ("double_wishbone.yaml", "double_wishbone_nonlinear.yaml", "macpherson.yaml", "multilink_5link.yaml")
STATIC_FZ_N = 4709.0


def modes_bench(plan) -> dict:
    n = 5 if plan.smoke else 201
    names = MODELS[:1] if plan.smoke else MODELS
    out = {"models": {}, "note": f"modes(result) at the static equilibrium (Fz {STATIC_FZ_N:g} N at the contact "
                                 f"patch); median / best of {n} calls after one warm-up; cpu = process time"}
    for name in names:
        m = load_model(name)
        r = solve(m, LoadCase.at_wheel(m, (0.0, 0.0, STATIC_FZ_N)))
        mr = modes(r)
        wall, cpu = [], []
        for _ in range(n):
            t0, c0 = time.perf_counter(), time.process_time()
            modes(r)
            wall.append(1e3 * (time.perf_counter() - t0))
            cpu.append(1e3 * (time.process_time() - c0))
        t0 = time.perf_counter()
        mr.strain  # noqa: B018 - the lazy strain-energy fractions, once
        strain_ms = 1e3 * (time.perf_counter() - t0)
        out["models"][name] = {"n_unknowns": m.n_unknowns, "n_modes": mr.n_modes, "median_ms": statistics.median(wall),
                               "best_ms": min(wall), "cpu_median_ms": statistics.median(cpu), "strain_ms": strain_ms,
                               "first_Hz": [float(f) for f in mr.frequencies_Hz[:6]],
                               "first": list(mr.descriptions[:6])}
    return out


def text_lines(sec) -> list:
    L = ["Modes (all modes at one equilibrium, modes(result)): ms per call"]
    for name, r in sec["models"].items():
        L.append(f"  {name}: {r['n_unknowns']} unknowns, {r['n_modes']} modes: median {r['median_ms']:.3g} ms, "
                 f"best {r['best_ms']:.3g} ms, cpu {r['cpu_median_ms']:.3g} ms (+ strain fractions "
                 f"{r['strain_ms']:.3g} ms); first {r['first_Hz'][0]:.3g} Hz {r['first'][0]}")
    return L
