"""Axle speed (issue 13): an axle of two corners and an anti-roll bar, beside its corner.

From rest: each of a few static + lateral load cases on both wheels, from the design state
(median of repeats). Warm: a roll sweep (opposed wheel travel) and a parallel lateral sweep,
each step warm-started from the previous one (median and p99 of the step times).
"""
from __future__ import annotations

import numpy as np

# every bundled axle; the target (<= 3 ms from rest) is for axles of about 70-80 unknowns, so
# it is judged on those up to TARGET_MAX_UNKNOWNS and the larger ones are reported beside them
AXLES = ("macpherson_axle.yaml", "double_wishbone_axle.yaml", "pushrod_double_wishbone_axle.yaml",
         "multilink_5link_axle.yaml")
SMOKE_AXLES = ("double_wishbone_axle.yaml",)
TARGET_MAX_UNKNOWNS = 100
STATIC_FZ_N = 4709.0


def _loads(model, fy):
    from virtual_kc import LoadCase
    from virtual_kc.solver.loads import wheel_load
    return LoadCase(loads=tuple(wheel_load(w, (0.0, fy, STATIC_FZ_N)) for w in model.wheels))


def axle(plan) -> dict:
    from virtual_kc import LoadCase, load_model, solve

    from .cases import _timed as _time
    from virtual_kc.resources import bundled_names
    repeats = 5 if plan.smoke else 51
    steps = 10 if plan.smoke else 100
    out = {"models": {}, "note": f"from rest: Fz {STATIC_FZ_N:.0f} N and Fy 0 / -2000 / -4000 N on every wheel, "
                                 f"median of {repeats} solves each (the slowest case is reported); warm: a roll "
                                 f"sweep (opposed pad travel 0 -> 50 mm) and a parallel lateral sweep (Fy 0 -> "
                                 f"-4000 N) in {steps} steps each, every step warm-started from the previous one"}
    names = [n for n in (SMOKE_AXLES if plan.smoke else AXLES) if n in bundled_names("config")]
    for name in names:
        m = load_model(name)
        rest = {}
        ok = True
        for fy in (0.0, -2000.0, -4000.0):
            lc = _loads(m, fy)
            solve(m, lc)
            ts = []
            for _ in range(repeats):
                r, t = _time(solve, m, lc)
                ok &= r.converged
                ts.append(t)
            rest[f"Fy={fy:g}"] = {"median_ms": float(np.median(ts)), "iterations": int(r.iterations)}
        warm = []
        its = []
        for kind in ("roll", "lateral"):
            prev = solve(m, _loads(m, 0.0)) if kind == "lateral" else solve(
                m, LoadCase(wheel_travel_mm={w.name: 0.0 for w in m.wheels}))
            for s in np.linspace(0.0, 1.0, steps + 1)[1:]:
                if kind == "roll":
                    lc = LoadCase(wheel_travel_mm={w.name: 50.0 * s * w.side_sign for w in m.wheels})
                else:
                    lc = _loads(m, -4000.0 * s)
                prev, t = _time(solve, m, lc, start=prev)
                ok &= prev.converged
                warm.append(t)
                its.append(prev.iterations)
        worst = max(v["median_ms"] for v in rest.values())
        out["models"][name] = {"n_unknowns": int(m.n_unknowns), "wheels": len(m.wheels), "from_rest": rest,
                               "from_rest_worst_median_ms": worst, "warm_median_ms": float(np.median(warm)),
                               "warm_p99_ms": float(np.percentile(warm, 99)),
                               "warm_mean_iterations": float(np.mean(its)), "all_converged": bool(ok)}
    return out
