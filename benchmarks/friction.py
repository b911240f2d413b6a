"""Friction's cost (issue 29): a warm step of the bounce sweep with and without friction elements.

The paper's double wishbone (config/double_wishbone.yaml) and its friction variant
(config/double_wishbone_friction.yaml: seven Jenkins elements, the same model otherwise), each
driven through the bounce sequence's path (wheel travel -60 -> +60 -> -60 mm in 5 mm steps), every
step warm-started from the previous one as a sequence runs. Per step: the solve, plus the commit of
the friction state the next step starts from (``result.friction``: the bushing deflections of the
converged state, the return mapping); and the same with the step's channels computed, as every step
of a sequence does for its record (``ratio_with_channels``). The target: a friction step costs at
most twice a step without friction (median of the step times over the repeats).

``force_dependent``: the same for the MacPherson corner (config/macpherson.yaml) and its friction
variant, whose ball-joint and strut limits grow with their load (config/macpherson_friction.yaml:
the solver's fixed point, a few solves per step). Reported beside the target, which is the
constant limits' (the force-dependent limits are an option a model chooses, at this cost).
"""
from __future__ import annotations

import time

import numpy as np

MODELS = ("double_wishbone.yaml", "double_wishbone_friction.yaml")
FORCE_DEPENDENT = ("macpherson.yaml", "macpherson_friction.yaml")
TARGET_RATIO = 2.0


def _path():
    up = np.linspace(-60.0, 60.0, 25)
    return np.concatenate([up, up[::-1][1:]])


def _sweep(m, path, channels=False):
    from virtual_kc import LoadCase, solve
    prev = solve(m, LoadCase(wheel_travel_mm=0.0))
    ts, its, cpu = [], [], []
    for z in path:
        c0 = time.process_time()
        t0 = time.perf_counter()
        r = solve(m, LoadCase(wheel_travel_mm=float(z)), start=prev)
        if channels:
            r.channels  # noqa: B018 - what every step of a sequence computes for its record
        r.friction  # noqa: B018 - the state the next step starts from (None without friction)
        ts.append(1e3 * (time.perf_counter() - t0))
        cpu.append(1e3 * (time.process_time() - c0))
        its.append(r.iterations)
        assert r.converged, r.message
        prev = r
    return ts, its, cpu


def _measure(names, repeats, path) -> dict:
    from virtual_kc import load_model
    models = {}
    for name in names:
        m = load_model(name)
        _sweep(m, path)  # warm: caches, kernels
        ts, its, tc, cs, cc = [], [], [], [], []
        for _ in range(repeats):
            t, i, c = _sweep(m, path)
            ts += t
            its += i
            cs += c
            t, _, c = _sweep(m, path, channels=True)
            tc += t
            cc += c
        best = np.min(np.array(cs).reshape(repeats, len(path)), axis=0)  # per step: its fastest repeat
        models[name] = {"median_step_ms": float(np.median(ts)), "p90_step_ms": float(np.percentile(ts, 90)),
                        "median_best_step_cpu_ms": float(np.median(best)),
                        "median_step_cpu_ms": float(np.median(cs)),
                        "median_step_with_channels_ms": float(np.median(tc)),
                        "median_step_with_channels_cpu_ms": float(np.median(cc)),
                        "mean_iterations": float(np.mean(its)), "max_iterations": int(max(its))}
    return models


def friction_bench(plan) -> dict:
    repeats = 2 if plan.smoke else 20
    path = _path()
    out = {"note": f"bounce path (wheel travel -60 -> 60 -> -60 mm, {len(path)} steps), each step warm-started "
                   f"from the previous one, {repeats} repeats; per step the solve and the friction state's commit",
           "models": _measure(MODELS, repeats, path)}
    mo = out["models"]
    a, b = (mo[n]["median_step_ms"] for n in MODELS)
    out["ratio"] = b / a
    out["ratio_best_cpu"] = mo[MODELS[1]]["median_best_step_cpu_ms"] / mo[MODELS[0]]["median_best_step_cpu_ms"]
    out["ratio_cpu"] = mo[MODELS[1]]["median_step_cpu_ms"] / mo[MODELS[0]]["median_step_cpu_ms"]
    out["ratio_with_channels"] = mo[MODELS[1]]["median_step_with_channels_ms"] / mo[MODELS[0]]["median_step_with_channels_ms"]
    out["ratio_with_channels_cpu"] = (mo[MODELS[1]]["median_step_with_channels_cpu_ms"]
                                      / mo[MODELS[0]]["median_step_with_channels_cpu_ms"])
    out["target_ratio"] = TARGET_RATIO
    out["target_met"] = bool(b / a <= TARGET_RATIO)
    fd = _measure(FORCE_DEPENDENT, repeats, path)
    a, b = (fd[n]["median_step_ms"] for n in FORCE_DEPENDENT)
    out["force_dependent"] = {"models": fd, "ratio": b / a,
                              "ratio_cpu": fd[FORCE_DEPENDENT[1]]["median_step_cpu_ms"]
                              / fd[FORCE_DEPENDENT[0]]["median_step_cpu_ms"]}
    return out
