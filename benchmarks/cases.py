"""The benchmark cases. Each returns a plain dict (JSON-ready) of what it measured.

Timing: ``time.perf_counter`` around each call of ``solve`` (so ``to_action`` and the result
object are included), after one untimed warm-up solve of the same model. Medians over repeats; the
first solve of the process (numba cache load, imports) is reported separately as ``cold_ms``.

Every case that has a baseline runs the paper's algorithm (:mod:`benchmarks.baseline`) on the same
model and load in the same run, and records max |x_fast - x_baseline| (mm and rad) as the
agreement of the two answers.
"""
from __future__ import annotations

import importlib.util
import inspect
import os
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from virtual_kc import LoadCase, load_model, solve
from virtual_kc.solver.loads import to_action
from virtual_kc.model.equations import evaluate

from .baseline import paper_solve
from . import synthetic

REPO = Path(__file__).resolve().parent.parent
AGREE_TOL = 1e-6  # max |x_fast - x_baseline|, mm or rad
LINEAR = "double_wishbone.yaml"
NONLINEAR = "double_wishbone_nonlinear.yaml"
STATIC_FZ_N = 4709.0  # the paper's Table 4 case 1 front wheel load


@dataclass(frozen=True)
class Plan:
    """How much of each case to run (full run or --smoke)."""

    smoke: bool
    paper_cases: tuple = tuple(range(1, 11))
    paper_repeats: int = 101  # a burst of noise on a shared machine must hit 51 solves to move a median
    paper_base_repeats: int = 5
    sweep_steps: int = 100
    sweep_repeats: int = 10
    sweep_base_points: int = 5
    grid_K: tuple = tuple(np.round(np.linspace(0.4, 2.0, 9), 6))
    grid_Fx: tuple = tuple(np.linspace(-7000.0, 7000.0, 29))
    grid_base_points: int = 9
    bundled_models: tuple = ()  # () = every config/*.yaml
    bundled_repeats: int = 10
    bundled_base_repeats: int = 1
    synthetic_corners: tuple = (1, 2, 4, 8)
    synthetic_repeats: int = 7
    synthetic_base: bool = True
    batch_n: int = 10_000
    batch_budget_s: float = 60.0  # looped solves beyond this are extrapolated, and say so
    batch_base_points: int = 10
    batch_rest_sample: int = 300
    e2e_repeats: int = 7
    e2e: bool = True
    limit_repeats: int = 2000
    long_run_offline_steps: tuple = (1000, 10_000)  # benchmarks/long_run.py (issue #8)
    long_run_rig_steps: tuple = (1000, 4000)

    @staticmethod
    def full() -> "Plan":
        return Plan(smoke=False)

    @staticmethod
    def smoke_plan() -> "Plan":
        return Plan(smoke=True, paper_cases=(1, 6), paper_repeats=3, paper_base_repeats=1,
                    sweep_steps=20, sweep_repeats=1, sweep_base_points=1,
                    grid_K=(0.4, 2.0), grid_Fx=tuple(np.linspace(-7000.0, 7000.0, 5)), grid_base_points=1,
                    bundled_models=("double_wishbone.yaml", "macpherson.yaml"), bundled_repeats=2,
                    bundled_base_repeats=1, synthetic_corners=(2,), synthetic_repeats=2,
                    synthetic_base=True, batch_n=100, batch_budget_s=5.0, batch_base_points=1, batch_rest_sample=20,
                    e2e_repeats=1, e2e=False, limit_repeats=300,
                    long_run_offline_steps=(40, 200), long_run_rig_steps=())


# ------------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------------
def _paper_data():
    """tests/paper_data.py (the paper's Table 4 load cases), loaded by path: one source of truth."""
    spec = importlib.util.spec_from_file_location("_vkc_paper_data", REPO / "tests" / "paper_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _timed(fn, *a, **k):
    t0 = time.perf_counter()
    r = fn(*a, **k)
    return r, 1e3 * (time.perf_counter() - t0)


def _timed2(fn, *a, **k):
    """(result, wall ms, CPU ms of this process). Wall is the figure; CPU time tells a slow step
    from one that was preempted by other jobs on the machine (CPU << wall)."""
    c0 = time.process_time()
    t0 = time.perf_counter()
    r = fn(*a, **k)
    t1 = time.perf_counter()
    return r, 1e3 * (t1 - t0), 1e3 * (time.process_time() - c0)


def _median(xs):
    return float(statistics.median(xs)) if xs else None


def _pct(xs, q):
    return float(np.percentile(np.asarray(xs, float), q)) if len(xs) else None


def _dx(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)), initial=0.0))


def _agree(fast_ok, base, dx) -> dict:
    """Agreement record: comparable only when both converged."""
    return {"max_abs_dx": dx, "fast_converged": bool(fast_ok), "baseline_converged": bool(base.converged),
            "baseline_residual_max": float(base.residual_max),
            "agree": bool(fast_ok and base.converged and dx < AGREE_TOL)}


def _kernel_residual():
    """The compiled residual if the solver has one (the fastest single evaluation), else None."""
    try:
        from virtual_kc.solver import kernel
        if getattr(kernel, "AVAILABLE", False) and hasattr(kernel, "residual"):
            return kernel.residual
    except Exception:
        pass
    return None


def lateral_load(model, fy_outward_N=-4000.0, fz=STATIC_FZ_N) -> LoadCase:
    """Lateral force at the contact patch (the paper's sign for a left wheel; mirrored for a right
    one) with the static wheel load held, on every wheel of the model (an axle's too)."""
    from virtual_kc.solver.loads import wheel_load
    return LoadCase(loads=tuple(wheel_load(w, (0.0, fy_outward_N * w.side_sign, fz)) for w in model.wheels))


def static_load(model, fz=STATIC_FZ_N) -> LoadCase:
    """The static wheel load on every wheel of the model."""
    from virtual_kc.solver.loads import wheel_load
    return LoadCase(loads=tuple(wheel_load(w, (0.0, 0.0, fz)) for w in model.wheels))


# ------------------------------------------------------------------------------------------------
# physical-limit references
# ------------------------------------------------------------------------------------------------
def limits(plan: Plan) -> dict:
    """What a solve cannot beat on this machine: one dense 32x32 LU, one residual evaluation."""
    import scipy.linalg
    rng = np.random.default_rng(0)
    A = rng.standard_normal((32, 32)) + 32 * np.eye(32)
    n = plan.limit_repeats

    def per_call_us(fn, *a):
        fn(*a)
        t0 = time.perf_counter()
        fn(*a)
        reps = int(min(n, max(10, 0.05 / max(time.perf_counter() - t0, 1e-7))))  # ~50 ms per batch
        best = []
        for _ in range(5):
            t0 = time.perf_counter()
            for _ in range(reps):
                fn(*a)
            best.append((time.perf_counter() - t0) / reps)
        return 1e6 * min(best)

    out = {"lu32_us": per_call_us(lambda M: scipy.linalg.lu_factor(M, check_finite=False), A),
           "note": "best of 5 batches; LU = scipy.linalg.lu_factor of a 32x32 matrix; residual at a "
                   "converged state of paper case 6 on the nonlinear model"}
    m = load_model(NONLINEAR)
    lc = _paper_data().load_case(m, 6)
    r = solve(m, lc)
    act = to_action(m, lc)
    U = r.x.copy()
    out["residual_numpy_us"] = per_call_us(lambda u: evaluate(m, u[None, :], act), U)
    kr = _kernel_residual()
    out["residual_kernel_us"] = per_call_us(lambda u: kr(m, u, act), U) if kr else None
    out["residual_us"] = out["residual_kernel_us"] or out["residual_numpy_us"]
    out["residual_used"] = "compiled kernel" if kr else "numpy evaluate"
    return out


# ------------------------------------------------------------------------------------------------
# 1. the paper's ten load cases from rest
# ------------------------------------------------------------------------------------------------
def paper_cases(plan: Plan) -> dict:
    pdata = _paper_data()
    kr = _kernel_residual()
    out = {"models": {}, "note": "each case solved from rest; fast = virtual_kc.solve (median of "
                                 f"{plan.paper_repeats}); baseline = paper Fig. 3 on the numpy residual "
                                 f"(median of {plan.paper_base_repeats})"}
    for key, fname in (("linear", LINEAR), ("nonlinear", NONLINEAR)):
        m = load_model(fname)
        rows = []
        _, cold = _timed(solve, m, pdata.load_case(m, 1))
        for n in plan.paper_cases:
            lc = pdata.load_case(m, n)
            solve(m, lc)  # warm-up
            ts, cs, r = [], [], None
            for _ in range(plan.paper_repeats):
                r, t, c = _timed2(solve, m, lc)
                ts.append(t)
                cs.append(c)
            bts, b = [], None
            for _ in range(plan.paper_base_repeats):
                b, t = _timed(paper_solve, m, lc)
                bts.append(t)
            row = {"case": n, "fast_ms": _median(ts), "fast_min_ms": min(ts), "fast_cpu_ms": _median(cs),
                   "iterations": r.iterations,
                   "substeps": r.substeps, "baseline_ms": _median(bts), "baseline_iterations": b.iterations,
                   "baseline_residual_calls": b.residual_calls}
            row["speedup"] = row["baseline_ms"] / row["fast_ms"]
            row.update(_agree(r.converged, b, _dx(r.x, b.x)))
            if kr is not None:
                # the same paper algorithm on the compiled residual: separates algorithm from kernel
                kts = []
                for _ in range(plan.paper_base_repeats):
                    _, t = _timed(paper_solve, m, lc, residual_fn=kr)
                    kts.append(t)
                row["baseline_kernel_ms"] = _median(kts)
                row["speedup_vs_kernel_baseline"] = row["baseline_kernel_ms"] / row["fast_ms"]
            rows.append(row)
        out["models"][key] = {"file": fname, "n_unknowns": m.n_unknowns, "cold_ms": cold, "cases": rows}
    return out


# ------------------------------------------------------------------------------------------------
# 2. lateral sweep with warm start
# ------------------------------------------------------------------------------------------------
def sweep(plan: Plan) -> dict:
    out = {"models": {}, "note": f"Fy 0 -> -4000 N at the contact patch in {plan.sweep_steps} steps, Fz "
                                 f"{STATIC_FZ_N:.0f} N held; each step warm-started from the previous one; "
                                 f"the sweep is run {plan.sweep_repeats} times and all step times pooled; the "
                                 "first point (Fy = 0, from rest) is not counted. Baseline: the paper's "
                                 "algorithm has no warm start, so it solves sampled steps from rest."}
    for key, fname in (("linear", LINEAR), ("nonlinear", NONLINEAR)):
        m = load_model(fname)
        fys = np.linspace(0.0, -4000.0, plan.sweep_steps + 1)
        loads = [LoadCase.at_wheel(m, (0.0, fy, STATIC_FZ_N)) for fy in fys]
        solve(m, loads[0])  # warm-up
        times, cpus, its, ok, xs = [], [], [], True, None
        for rep in range(plan.sweep_repeats):
            prev = solve(m, loads[0])
            xs_rep = [prev.x]
            for lc in loads[1:]:
                prev, t, c = _timed2(solve, m, lc, start=prev)
                times.append(t)
                cpus.append(c)
                its.append(prev.iterations)
                ok &= prev.converged
                xs_rep.append(prev.x)
            xs = xs_rep
        idx = np.unique(np.linspace(plan.sweep_steps, 1, plan.sweep_base_points).round().astype(int))
        bts, agree = [], []
        for i in idx:
            b, t = _timed(paper_solve, m, loads[i])
            bts.append(t)
            agree.append(dict(step=int(i), **_agree(ok, b, _dx(xs[i], b.x))))
        rec = {"file": fname, "steps": plan.sweep_steps, "samples": len(times), "all_converged": bool(ok),
               "median_ms": _median(times), "p99_ms": _pct(times, 99), "max_ms": max(times),
               "cpu_median_ms": _median(cpus), "cpu_p99_ms": _pct(cpus, 99),
               "steps_wall_over_2x_cpu": int(sum(t > 2 * c + 0.05 for t, c in zip(times, cpus))),
               "mean_iterations": float(np.mean(its)), "total_per_sweep_ms": float(np.sum(times)) / plan.sweep_repeats,
               "baseline_from_rest_median_ms": _median(bts), "agreement": agree}
        rec["speedup"] = rec["baseline_from_rest_median_ms"] / rec["median_ms"]
        out["models"][key] = rec
    return out


# ------------------------------------------------------------------------------------------------
# 3. the sensitivity grid (paper Section 6)
# ------------------------------------------------------------------------------------------------
def sensitivity_model(base, K):
    """Paper Section 6: K scales the fifth-degree term of the chassis-side curves (Eq. 96); the
    spring practically rigid (rate x 1e4), as in test_sequences/sensitivity.yaml."""
    return base.with_bushing_scale(float(K), "chassis", "nonlinear").with_rod_axial_scale(1e4, "spring")


def sensitivity(plan: Plan) -> dict:
    base = load_model(NONLINEAR)
    Ks, Fxs = plan.grid_K, plan.grid_Fx
    t0 = time.perf_counter()
    models = [sensitivity_model(base, K) for K in Ks]
    build_ms = 1e3 * (time.perf_counter() - t0)
    loads = [[LoadCase.at_wheel(m, (fx, 0.0, STATIC_FZ_N)) for fx in Fxs] for m in models]
    solve(models[0], loads[0][0])  # warm-up
    # (a) warm: for each K, Fx swept upward, each point warm-started from the previous one
    t0 = time.perf_counter()
    warm, ok_w = [], True
    for m, row in zip(models, loads):
        prev = None
        xs = []
        for lc in row:
            prev = solve(m, lc, start=prev)
            ok_w &= prev.converged
            xs.append(prev.x)
        warm.append(xs)
    warm_s = time.perf_counter() - t0
    # (b) every point from rest (what the paper's loop does)
    t0 = time.perf_counter()
    ok_r, max_warm_vs_rest = True, 0.0
    for i, (m, row) in enumerate(zip(models, loads)):
        for j, lc in enumerate(row):
            r = solve(m, lc)
            ok_r &= r.converged
            max_warm_vs_rest = max(max_warm_vs_rest, _dx(r.x, warm[i][j]))
    rest_s = time.perf_counter() - t0
    # baseline at sampled grid points, extrapolated to the whole grid
    n = len(Ks) * len(Fxs)
    pts = [(i % len(Ks), (i * 7 + 3) % len(Fxs)) for i in range(plan.grid_base_points)]
    bts, agree = [], []
    for i, j in pts:
        b, t = _timed(paper_solve, models[i], loads[i][j])
        bts.append(t)
        agree.append(dict(K=float(Ks[i]), Fx_N=float(Fxs[j]), **_agree(ok_w, b, _dx(warm[i][j], b.x))))
    base_total_s = _median(bts) * n / 1e3
    return {"n_K": len(Ks), "n_Fx": len(Fxs), "solves": n, "model_build_ms": build_ms,
            "warm_total_s": warm_s, "from_rest_total_s": rest_s, "all_converged": bool(ok_w and ok_r),
            "max_abs_dx_warm_vs_rest": max_warm_vs_rest,
            "baseline_median_ms": _median(bts), "baseline_points": len(bts),
            "baseline_total_s_extrapolated": base_total_s,
            "speedup_warm": base_total_s / warm_s, "speedup_from_rest": base_total_s / rest_s,
            "agreement": agree,
            "note": "nonlinear model, K x Fx at the contact patch, Fz 4709 N held, spring rate x 1e4 "
                    "(paper Section 6, test_sequences/sensitivity.yaml); baseline total = median of "
                    f"{len(bts)} sampled points x {n} (extrapolated)"}


# ------------------------------------------------------------------------------------------------
# 4. degrees of freedom against time: bundled suspensions and synthetic larger models
# ------------------------------------------------------------------------------------------------
def _size_row(name, m, loads, repeats, base_repeats):
    for lc in loads.values():
        solve(m, lc)  # warm-up
    row = {"model": name, "n_unknowns": m.n_unknowns}
    for lname, lc in loads.items():
        ts, cs, r = [], [], None
        for _ in range(repeats):
            r, t, c = _timed2(solve, m, lc)
            ts.append(t)
            cs.append(c)
        rec = {"fast_ms": _median(ts), "fast_cpu_ms": _median(cs), "iterations": r.iterations,
               "converged": bool(r.converged),
               "tol_N": float(r.tol_N)}
        if base_repeats:
            bts, b = [], None
            for _ in range(base_repeats):
                b, t = _timed(paper_solve, m, lc)
                bts.append(t)
            rec.update(baseline_ms=_median(bts), baseline_iterations=b.iterations,
                       speedup=_median(bts) / rec["fast_ms"], **_agree(r.converged, b, _dx(r.x, b.x)))
        row[lname] = rec
    return row


def scaling(plan: Plan) -> dict:
    bundled = []
    for p in sorted((REPO / "config").glob("*.yaml")):
        if plan.bundled_models and p.name not in plan.bundled_models:
            continue
        m = load_model(str(p))
        bundled.append(_size_row(p.name, m, {"static": static_load(m), "lateral": lateral_load(m)},
                                 plan.bundled_repeats, plan.bundled_base_repeats))
    synth = []
    for k in plan.synthetic_corners:
        m = synthetic.corners_model(k, NONLINEAR)
        loads = {"static": synthetic.corners_load(m, k, (0.0, 0.0, STATIC_FZ_N)),
                 "lateral": synthetic.corners_load(m, k, (0.0, -4000.0, STATIC_FZ_N))}
        reps = plan.synthetic_repeats
        synth.append(_size_row(f"{k} x nonlinear double wishbone", m, loads, reps,
                               1 if plan.synthetic_base else 0))
    return {"bundled": bundled, "synthetic": synth,
            "note": f"static = Fz {STATIC_FZ_N:.0f} N at the contact patch; lateral = the same plus Fy 4000 N "
                    "inward (mirrored on a right wheel); from rest. Synthetic = k copies of the nonlinear "
                    "paper corner on one chassis (benchmarks/synthetic.py), the load on every corner."}


# ------------------------------------------------------------------------------------------------
# 5. batched study: many variants at once
# ------------------------------------------------------------------------------------------------
def batch_loads(m, n):
    """n load cases at the contact patch: an ordered grid over Fx, Fy, Fz (a load-case study as a
    user would lay it out, Fz innermost). 10,000 = 25 Fx x 20 Fy x 20 Fz."""
    shapes = {10_000: (25, 20, 20), 100: (5, 5, 4)}
    nx, ny, nz = shapes.get(n, (n, 1, 1))
    out = []
    for fx in np.linspace(-5000.0, 3000.0, nx):
        for fy in np.linspace(-5000.0, 0.0, ny) if ny > 1 else (-2500.0,):
            for fz in np.linspace(3500.0, 7500.0, nz) if nz > 1 else (STATIC_FZ_N,):
                out.append(LoadCase.at_wheel(m, (float(fx), float(fy), float(fz))))
    return out


def _batch_api():
    import virtual_kc.solver as s
    fn = getattr(s, "solve_batch", None)
    if fn is None:
        try:
            from virtual_kc.solver.batch import solve_batch as fn
        except ImportError:
            fn = None
    return fn


def _batch_results(res, n):
    """(x (n, N), converged (n,)) from whatever solve_batch returns (a list of results or one object)."""
    if isinstance(res, (list, tuple)):
        return np.array([r.x for r in res]), np.array([bool(r.converged) for r in res])
    x = np.asarray(res.x)
    return x.reshape(n, -1), np.asarray(res.converged, bool).reshape(n)


def batch(plan: Plan) -> dict:
    m = load_model(NONLINEAR)
    n = plan.batch_n
    t0 = time.perf_counter()
    loads = batch_loads(m, n)
    build_ms = 1e3 * (time.perf_counter() - t0)
    sb = _batch_api()
    rec = {"variants": n, "model": NONLINEAR, "load_build_ms": build_ms,
           "kind": "load cases at the contact patch, an ordered grid Fx -5..3 kN x Fy -5..0 kN x Fz 3.5..7.5 kN"}
    solve(m, loads[0])
    # reference: independent solves from rest (a Python loop), on a subsample
    k_ref = min(n, plan.batch_rest_sample)
    idx_ref = np.unique(np.linspace(0, n - 1, k_ref).round().astype(int))
    t0 = time.perf_counter()
    for i in idx_ref:
        solve(m, loads[i])
    rest_ms = 1e3 * (time.perf_counter() - t0) / len(idx_ref)
    rec["from_rest_loop"] = {"sample": len(idx_ref), "per_solve_ms": rest_ms,
                             "total_s_extrapolated": rest_ms * n / 1e3}
    if sb is not None:
        params = inspect.signature(sb).parameters
        rec["api"] = f"{sb.__module__}.solve_batch({', '.join(params)})"
        items = [(m, lc) for lc in loads]
        sb(items[:8])  # warm-up
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        modes = {}
        X = conv = None
        for workers in sorted({1, cores}):
            if workers > 1 and "workers" not in params:
                continue
            kw = {"workers": workers} if "workers" in params else {}
            t0 = time.perf_counter()
            res = sb(items, **kw)
            el = time.perf_counter() - t0
            Xw, cw = _batch_results(res, n)
            modes[f"workers={workers}"] = {"total_s": el, "converged": int(cw.sum()),
                                           "mean_iterations": float(np.mean([r.iterations for r in res]))
                                           if isinstance(res, (list, tuple)) else None}
            if X is None:
                X, conv = Xw, cw
            else:
                modes[f"workers={workers}"]["max_abs_dx_vs_workers1"] = float(np.max(np.abs(Xw - X)))
        best = min(modes, key=lambda k: modes[k]["total_s"])
        rec.update(mode=f"solve_batch ({best})", modes=modes, solved=n, extrapolated=False,
                   total_s=modes[best]["total_s"],
                   note="solve_batch chains warm starts between items of the same model (in grid order)")
    else:
        rec["api"] = "none: virtual_kc.solver has no solve_batch; a Python loop over solve() from rest"
        X, conv = [], []
        t0 = time.perf_counter()
        for lc in loads:
            r = solve(m, lc)
            X.append(r.x)
            conv.append(r.converged)
            if time.perf_counter() - t0 > plan.batch_budget_s:
                break
        el = time.perf_counter() - t0
        X, conv = np.array(X), np.array(conv)
        k = len(conv)
        rec.update(mode="loop from rest", solved=k, extrapolated=k < n, measured_s=el, total_s=el * n / k)
        if k < n:
            rec["note"] = (f"stopped after the {plan.batch_budget_s:.0f} s budget: {k} of {n} solved, "
                           "total_s extrapolated linearly")
    rec["per_solve_ms"] = 1e3 * rec["total_s"] / n
    rec["converged"] = int(np.sum(conv))
    idx = np.unique(np.linspace(0, len(conv) - 1, plan.batch_base_points).round().astype(int))
    bts, agree = [], []
    for i in idx:
        b, t = _timed(paper_solve, m, loads[i])
        bts.append(t)
        agree.append(dict(variant=int(i), **_agree(bool(conv[i]), b, _dx(X[i], b.x))))
    rec["baseline_median_ms"] = _median(bts)
    rec["baseline_total_s_extrapolated"] = _median(bts) * n / 1e3
    rec["speedup"] = rec["baseline_total_s_extrapolated"] / rec["total_s"]
    rec["agreement"] = agree
    return rec
