"""The printed table, the agreement summary and the targets of issue #7 (met / not met)."""
from __future__ import annotations

import numpy as np

from .cases import AGREE_TOL

SECTIONS = ("machine", "solver", "limits", "paper_cases", "sweep", "sensitivity", "scaling", "batch", "axle", "e2e",
            "first_run", "discovery", "long_run", "modes", "study", "fit", "live", "fmu", "plant", "agreement", "targets")


# ------------------------------------------------------------------------------------------------
# agreement of the fast solver and the paper's algorithm
# ------------------------------------------------------------------------------------------------
def _agreement_records(obj, path=""):
    if isinstance(obj, dict):
        if "max_abs_dx" in obj and "agree" in obj:
            yield path, obj
        for k, v in obj.items():
            yield from _agreement_records(v, f"{path}.{k}" if path else str(k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            yield from _agreement_records(v, f"{path}[{i}]")


def agreement(results) -> dict:
    recs = [(p, r) for sec in ("paper_cases", "sweep", "sensitivity", "scaling", "batch")
            for p, r in _agreement_records(results.get(sec, {}), sec)]
    comparable = [(p, r) for p, r in recs if r["fast_converged"] and r["baseline_converged"]]
    not_comparable = [{"where": p, "fast_converged": r["fast_converged"],
                       "baseline_converged": r["baseline_converged"],
                       "baseline_residual_max": r["baseline_residual_max"], "max_abs_dx": r["max_abs_dx"]}
                      for p, r in recs if not (r["fast_converged"] and r["baseline_converged"])]
    worst = max(comparable, key=lambda pr: pr[1]["max_abs_dx"], default=(None, {"max_abs_dx": None}))
    disagree = [p for p, r in comparable if not r["agree"]]
    return {"tolerance": AGREE_TOL, "compared": len(comparable), "max_abs_dx": worst[1]["max_abs_dx"],
            "worst_at": worst[0], "disagree": disagree, "not_comparable": not_comparable,
            # None when no section that runs the paper's algorithm was run (e.g. --only axle)
            "ok": (not disagree) if comparable else None,
            "note": "max |x_fast - x_baseline| over every comparison where both solvers converged "
                    "(mm for translations and rod deformations, rad for rotations)"}


# ------------------------------------------------------------------------------------------------
# targets
# ------------------------------------------------------------------------------------------------
def _ok(sec):
    return isinstance(sec, dict) and bool(sec) and "error" not in sec


def _why(sec):
    return "section not run" if not sec else "section failed"


def targets(results) -> list:
    lim = results.get("limits", {})
    lu_ms = lim.get("lu32_us", np.nan) / 1e3 if _ok(lim) else np.nan
    res_ms = lim.get("residual_us", np.nan) / 1e3 if _ok(lim) else np.nan
    out = []

    def add(name, target, value, met, unit="ms", note="", limit_ms=None):
        t = {"name": name, "target": target, "value": value, "unit": unit, "met": met, "note": note}
        if limit_ms is not None and limit_ms == limit_ms and limit_ms > 0:
            t["x_lu32"] = limit_ms / lu_ms if lu_ms == lu_ms else None
            t["x_residual"] = limit_ms / res_ms if res_ms == res_ms else None
        out.append(t)

    pc = results.get("paper_cases", {})
    if _ok(pc):
        rows = [r for m in pc["models"].values() for r in m["cases"]]
        worst_ms = max(r["fast_ms"] for r in rows)
        med_ms = float(np.median([r["fast_ms"] for r in rows]))
        min_sp = min(r["speedup"] for r in rows)
        add("paper load case from rest: time", "<= 2 ms (every case, both models)", worst_ms, worst_ms <= 2.0,
            note=f"slowest of {len(rows)}; median {med_ms:.3g} ms", limit_ms=worst_ms)
        add("paper load case from rest: speed-up vs paper Fig. 3", ">= 100x (every case)", min_sp,
            min_sp >= 100.0, unit="x", note=f"smallest of {len(rows)}; median "
                                              f"{float(np.median([r['speedup'] for r in rows])):.0f}x")
    else:
        add("paper load case from rest", "<= 2 ms and >= 100x", None, None, note=_why(pc))

    sw = results.get("sweep", {})
    if _ok(sw):
        med = max(m["median_ms"] for m in sw["models"].values())
        p99 = max(m["p99_ms"] for m in sw["models"].values())
        add("warm sweep step: median", "<= 0.5 ms", med, med <= 0.5, note="worse of linear / nonlinear",
            limit_ms=med)
        cpu99 = max((m.get("cpu_p99_ms") or 0.0) for m in sw["models"].values())
        add("warm sweep step: p99", "<= 2 ms", p99, p99 <= 2.0,
            note=f"worse of linear / nonlinear; CPU-time p99 {cpu99:.3g} ms", limit_ms=p99)
    else:
        add("warm sweep step", "median <= 0.5 ms, p99 <= 2 ms", None, None, note=_why(sw))

    b = results.get("batch", {})
    if _ok(b):
        note = f"{b['mode']}; {b['solved']} of {b['variants']} solved"
        if b.get("extrapolated"):
            note += ", total extrapolated"
        add(f"{b['variants']} variant solves", "<= 5 s" if b["variants"] == 10_000 else "<= 5 s for 10,000",
            b["total_s"] * 10_000 / b["variants"], b["total_s"] * 10_000 / b["variants"] <= 5.0, unit="s",
            note=note + ("" if b["variants"] == 10_000 else f"; scaled to 10,000 from {b['variants']}"),
            limit_ms=b["per_solve_ms"])
    else:
        add("10,000 variant solves", "<= 5 s", None, None, note=_why(b))

    ax = results.get("axle", {})
    if _ok(ax) and ax.get("models"):
        from .axle import TARGET_MAX_UNKNOWNS
        for name, r in ax["models"].items():
            its = "/".join(str(c["iterations"]) for c in r["from_rest"].values())
            note = f"{name}, slowest of 3 cases (medians); {its} Newton iterations"
            if r["n_unknowns"] <= TARGET_MAX_UNKNOWNS:  # noqa: SIM108
                add(f"axle from rest ({r['n_unknowns']} unknowns)", "<= 3 ms", r["from_rest_worst_median_ms"],
                    r["from_rest_worst_median_ms"] <= 3.0, note=note)
            else:
                add(f"axle from rest ({r['n_unknowns']} unknowns)", "reported (beyond the 70-80 unknowns of the target)",
                    r["from_rest_worst_median_ms"], True, note=note)
            small = r["n_unknowns"] <= TARGET_MAX_UNKNOWNS
            add("axle warm sweep step: median", "<= 1 ms" if small else "reported (beyond the 70-80 unknowns of the target)",
                r["warm_median_ms"], r["warm_median_ms"] <= 1.0 if small else True,
                note=f"{name}; p99 {r['warm_p99_ms']:.3g} ms, {r['warm_mean_iterations']:.2g} iterations")
    else:
        add("axle from rest / warm step", "<= 3 ms / <= 1 ms", None, None, note=_why(ax))
    mo = results.get("modes", {})
    paper = (mo.get("models") or {}).get("double_wishbone.yaml") if _ok(mo) else None
    if paper:
        add("all modes of the paper's model at one equilibrium", "<= 5 ms", paper["median_ms"],
            paper["median_ms"] <= 5.0, note=f"median; best {paper['best_ms']:.3g} ms, cpu {paper['cpu_median_ms']:.3g} ms; "
                                            f"{paper['n_modes']} modes", limit_ms=paper["median_ms"])
    else:
        add("all modes of the paper's model at one equilibrium", "<= 5 ms", None, None, note=_why(mo))

    e = results.get("e2e", {})
    rig = e.get("rig", {}) if _ok(e) else {}
    if rig.get("available") and rig.get("succeeded"):
        add("whole lateral rig run (wall)", "<= 3 s", rig["wall_s_median"], rig["wall_s_median"] <= 3.0, unit="s",
            note=f"median of {len(rig['runs'])} runs, process start included")
        tree = rig.get("peak_tree_rss_mb_max")
        add("rig peak RSS", "reported", tree or rig["peak_rss_mb_max"], True, unit="MB",
            note=(f"the rig and its side process summed (shared pages counted in each); largest single "
                  f"process {rig['peak_rss_mb_max']:.0f} MB") if tree else "")
    else:
        why = rig.get("reason", "not measured")
        add("whole lateral rig run (wall)", "<= 3 s", None, None, unit="s", note=why)
        add("rig peak RSS", "reported", None, None, unit="MB", note=why)

    fb = results.get("fit", {})
    if _ok(fb) and not fb.get("smoke"):
        for key, label, target in (("nine_serial", "fit: 9 parameters, five tests, --serial", 60.0),
                                   ("nine_2_workers", "fit: 9 parameters, five tests, 2 workers", 60.0),
                                   ("twenty_serial", "fit: 20 parameters, five tests, --serial", 300.0)):
            f = fb.get(key)
            if f:
                add(label, f"<= {target:g} s", f["wall_s"], f["wall_s"] <= target, unit="s",
                    note=f"{f['samples']} samples, {f['evaluations']} evaluations; every truth inside its 95 % "
                         f"interval: {'yes' if f['all_inside'] else 'no'}")

    def _fmu_case(label):  # benchmarks/fmu.py load_cases' labels
        kind, _, f = label.partition("@")
        if kind == "all":
            return f"every wrench component at once, {f} x the sequences' amplitudes"
        if kind == "patterns":
            return f"every sequence load pattern at once, {f} x their amplitudes"
        return f"load channel {kind} alone, full amplitude"

    fm = results.get("fmu", {})
    if _ok(fm) and not fm.get("skipped"):
        for name, rows in fm["models"].items():
            for r in rows:
                if not r["default"] and not fm.get("smoke"):
                    continue
                grid = f"{r['nodes']} nodes"
                add(f"FMU step, {name} ({grid})", "<= 20 us", r["step_us"], r["step_us"] <= 20.0, unit="us",
                    note=f"C driver: fmi2SetReal + fmi2DoStep + fmi2GetReal; through fmpy {r['fmpy_step_us']:.3g} us")
                for f, e in ({} if fm.get("smoke") else r["errors"]).items():  # the smoke grids are coarse
                    add(f"FMU error vs full solves, {name} ({grid}), {_fmu_case(f)}",
                        "<= 0.1 mm, <= 0.01 deg", e["centre_mm_max"], e["met"], unit="mm",
                        note=f"{e['states']} states; toe {e['toe_deg_max']:.3g} deg, camber {e['camber_deg_max']:.3g} deg")
                eq = r.get("equations")
                if eq:  # the same FMU solving the model's equations (use_model_equations true)
                    for f, us in eq["step_us"].items():
                        d = eq.get("step_distribution", {}).get(f)
                        spread = (f"; median {d['median_us']:.3g}, p99 {d['p99_us']:.3g}, largest {d['max_us']:.3g} us, "
                                  f"{d['not_solved']} of {d['steps']} steps not solved (the maps answered)") if d else ""
                        what = ("C driver; a smooth 1 kHz sweep of the travels and the rack with every bundled "
                                "sequence's load pattern at once at full amplitude" if f.startswith("patterns") else
                                "C driver; sweep: a smooth 1 kHz trajectory of every input, the loads to the fraction "
                                "of the amplitudes; random: a jump every step")
                        add(f"FMU step with the model's equations, {name}, {f}", "<= 20 us", us, us <= 20.0,
                            unit="us", note=what + spread)
                    for f, e in eq["errors"].items():
                        add(f"FMU error with the model's equations, {name}, {_fmu_case(f)}",
                            "<= 0.1 mm, <= 0.01 deg", e["centre_mm_max"], e["met"], unit="mm",
                            note=f"{e['states']} states, {e['fmu_steps_not_solved']} steps not solved; toe "
                                 f"{e['toe_deg_max']:.3g} deg, camber {e['camber_deg_max']:.3g} deg")
    elif fm:
        add("FMU step and error", "<= 20 us; 0.1 mm, 0.01 deg", None, None, note=fm.get("reason") or _why(fm))

    st = results.get("study", {})
    if _ok(st):
        add("study: build one variant (hardpoint perturbation)", "<= 1 ms", st["build_variant_ms"],
            st["build_variant_ms"] <= 1.0, note=f"CPU {st['build_variant_cpu_ms']:.3g} ms")
        f = st["full"]
        n = f["variants"]
        t = st["full_extrapolated_to_100k_s"]
        add("study: 100,000 variants, 2 local workers", "<= 300 s", t, t <= 300.0, unit="s",
            note=("measured" if n == 100_000 else f"measured {n:,}, scaled to 100,000")
            + f"; on 2 unshared cores (workers' CPU time) {st['full_100k_unshared_estimate_s']:.0f} s")
        sp = st["speedup_2_workers"]
        add("study: 2 workers vs --serial", ">= 1.8x", sp, sp >= 1.8, unit="x",
            note=f"wall-clock throughput, median of {len(st.get('pairs') or [1])} alternating pairs"
                 + (" (" + ", ".join("%.2f" % p_["ratio"] for p_ in st["pairs"]) + ")" if st.get("pairs") else "")
                 + f"; from CPU time {st['speedup_2_workers_cpu']:.2f}x"
                 + (f"; 1 worker {st['speedup_1_worker']:.2f}x serial, 2 workers {st['speedup_2_vs_1_workers']:.2f}x 1 worker"
                    if st.get("speedup_2_vs_1_workers") else "")
                 + (f"; two independent serial processes {st['machine_ceiling']['ceiling']:.2f}x one (the machine's ceiling)"
                    if st.get("machine_ceiling") else ""))
        chunk_ms = f["chunk_size"] * (f["steady_cpu_ms_per_variant"] or 0.0)
        ov = st["overhead"]["ms_per_task"]
        add("study: scheduler round trip per chunk", "< 5 % of a chunk", ov, (ov < 0.05 * chunk_ms) if chunk_ms else None,
            note=f"chunks of {f['chunk_size']} variants ({chunk_ms / 1e3:.2g} s CPU); projection 10^6 on 64 workers "
                 f"{st['projection_1e6_on_64']['seconds']:.0f} s")
    else:
        add("study: 100,000 variants, 2 local workers", "<= 300 s", None, None, unit="s", note=_why(st))
    fr = results.get("first_run")
    if isinstance(fr, dict) and not fr.get("skipped"):
        from .first_run import targets as first_run_targets
        first_run_targets(fr if _ok(fr) else {"reason": _why(fr)}, add)
    lv = results.get("live", {})
    k = (lv.get("rates") or {}).get("1000") if _ok(lv) else None
    if k and not k.get("error"):
        lat = k["latency_ms"]
        lossless = k["lost"] == 0 and k["answered_twice"] == 0 and k["out_of_order"] == 0
        add("live rig 1 kHz: nothing lost, none twice, in order", "0 / 0 / 0", k["lost"], lossless,
            unit="lost", note=f"{k['sent']} commands; {k['answered_twice']} twice, {k['out_of_order']} out of order")
        add("live rig 1 kHz: latency median", "<= 1 ms", lat["median"], lat["median"] <= 1.0)
        add("live rig 1 kHz: latency p99", "<= 3 ms", lat["p99"], lat["p99"] <= 3.0)
        g = k.get("rss_growth_mb")
        add("live rig 1 kHz: RSS flat", f"<= {lv['rss_flat_mb']:g} MB growth", g,
            None if g is None else abs(g) <= lv["rss_flat_mb"], unit="MB")
    else:
        why = "section not run" if not lv else ((k or {}).get("error") or "1 kHz not in this plan (smoke)")
        add("live rig 1 kHz", "nothing lost; median <= 1 ms, p99 <= 3 ms; RSS flat", None, None, note=why)
    fr = results.get("friction", {})
    if _ok(fr):
        add("friction: warm step with / without friction", "<= 2x", fr["ratio"], fr["ratio"] <= fr["target_ratio"],
            unit="x", note=f"bounce path, median step (CPU time {fr.get('ratio_cpu', float('nan')):.3g}x, each step's "
                           f"fastest repeat {fr.get('ratio_best_cpu', float('nan')):.3g}x); "
                           f"with the step's channels {fr['ratio_with_channels']:.3g}x "
                           f"(CPU {fr.get('ratio_with_channels_cpu', float('nan')):.3g}x); limits that grow with "
                           f"the load (MacPherson, not in the target) "
                           f"{(fr.get('force_dependent') or {}).get('ratio', float('nan')):.3g}x")
    else:
        add("friction: warm step with / without friction", "<= 2x", None, None, note=_why(fr))
    pl = results.get("plant")
    if isinstance(pl, dict) and _ok(pl):
        from .plant import targets as plant_targets
        plant_targets(pl, add)
    return out


# ------------------------------------------------------------------------------------------------
# text table
# ------------------------------------------------------------------------------------------------
def _f(v, fmt=".3g"):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    try:
        return format(v, fmt)
    except (TypeError, ValueError):
        return str(v)


def _met(m):
    return {True: "MET", False: "NOT MET", None: "not measured"}[m]


def _table(headers, rows):
    w = [max(len(str(h)), *(len(str(r[i])) for r in rows)) if rows else len(str(h)) for i, h in enumerate(headers)]
    line = "  ".join(str(h).rjust(w[i]) if i else str(h).ljust(w[i]) for i, h in enumerate(headers))
    out = [line, "-" * len(line)]
    for r in rows:
        out.append("  ".join(str(c).rjust(w[i]) if i else str(c).ljust(w[i]) for i, c in enumerate(r)))
    return "\n".join(out)


def host_speed_lines(machine: dict, what: str) -> list:
    """One line on the host's speed over the run (benchmarks.machine.speed_probe), if probed."""
    h = machine.get("host_speed") or {}
    if not h.get("fastest_ms"):
        return []
    verdict = ("steady" if h.get("steady") else
               f"NOT steady (over {h.get('spread_limit')}x): timings of this run vary with the host, not the code")
    return [f"host speed ({what}): probe {h['fastest_ms']:.0f}-{h['slowest_ms']:.0f} ms before the sections "
            f"and at the end, spread {h['spread']:.2f}x, {verdict}"]


def text(results) -> str:
    L = []
    m = results.get("machine", {})
    L.append(f"virtual_kc benchmarks ({results.get('mode')} run, {results.get('duration_s', 0):.1f} s) "
             f"{m.get('date', '')}")
    blas = m.get("blas", {})
    bl = blas.get("blas", {}) if isinstance(blas, dict) else {}
    L.append(f"machine: {m.get('cpu')}, {m.get('cores')} cores; Python {m.get('python')}, numpy {m.get('numpy')}, "
             f"scipy {m.get('scipy')}; BLAS {bl.get('name', blas.get('source'))} {bl.get('version', '')}; "
             f"load average {_f((m.get('load_average_at_start') or [None])[0], '.2f')} at start, "
             f"{_f((m.get('load_average_at_end') or [None])[0], '.2f')} at end")
    L.extend(host_speed_lines(m, "machine"))
    for sec, mm in sorted((results.get("merged") or {}).items()):
        L.extend(host_speed_lines(mm.get("machine") or {}, f"section {sec} (run separately)"))
    s = results.get("solver", {})
    L.append(f"solver: commit {s.get('git_commit')}{' + local changes' if s.get('solver_tree_modified') else ''}; "
             f"compiled kernel {s.get('kernel.AVAILABLE', s.get('kernel_module'))}; solve_batch "
             f"{s.get('solve_batch') or 'none'}; first solve of the process "
             f"{_f(results.get('cold_first_solve_ms'))} ms")
    lim = results.get("limits", {})
    if _ok(lim):
        L.append(f"physical-limit references: 32x32 LU {lim['lu32_us']:.2f} us; one residual "
                 f"{lim['residual_us']:.2f} us ({lim['residual_used']}; numpy {lim['residual_numpy_us']:.1f} us)")
    L.append("")

    pc = results.get("paper_cases", {})
    if _ok(pc):
        L.append("Paper load cases (Table 4) from rest: ms per solve (median), speed-up = baseline / fast")
        mods = pc["models"]
        lin, nl = mods.get("linear", {}).get("cases", []), mods.get("nonlinear", {}).get("cases", [])
        rows = []
        for a, b in zip(lin, nl):
            rows.append([f"N{a['case']}", _f(a["fast_ms"]), _f(a["baseline_ms"], ".1f"), _f(a["speedup"], ".0f"),
                         _f(a.get("speedup_vs_kernel_baseline"), ".1f"), _f(a["max_abs_dx"], ".0e"),
                         _f(b["fast_ms"]), _f(b["baseline_ms"], ".1f"), _f(b["speedup"], ".0f"),
                         _f(b.get("speedup_vs_kernel_baseline"), ".1f"), _f(b["max_abs_dx"], ".0e")])
        L.append(_table(["case", "lin ms", "paper ms", "x", "x(kern)", "|dx|", "nonlin ms", "paper ms", "x",
                         "x(kern)", "|dx|"], rows))
        L.append("  x(kern): against the same paper algorithm running on the compiled residual")
        L.append("")
    sw = results.get("sweep", {})
    if _ok(sw):
        L.append(f"Warm-started lateral sweep ({next(iter(sw['models'].values()))['steps']} steps): ms per step")
        rows = [[k, _f(v["median_ms"]), _f(v["p99_ms"]), _f(v["max_ms"]), _f(v.get("cpu_median_ms")),
                 _f(v.get("cpu_p99_ms")), _f(v["mean_iterations"], ".2f"),
                 _f(v["baseline_from_rest_median_ms"], ".1f"), _f(v["speedup"], ".0f"), _f(v["all_converged"])]
                for k, v in sw["models"].items()]
        L.append(_table(["model", "median", "p99", "max", "cpu med", "cpu p99", "iters", "paper (rest)", "x",
                         "converged"], rows))
        L.append("  cpu: process CPU time of the same steps; wall >> cpu means the step waited for the CPU "
                 "(other jobs on the machine)")
        L.append("")
    se = results.get("sensitivity", {})
    if _ok(se):
        L.append(f"Sensitivity grid {se['n_K']} K x {se['n_Fx']} Fx = {se['solves']} solves (nonlinear): "
                 f"warm {se['warm_total_s']:.3f} s, from rest {se['from_rest_total_s']:.3f} s; paper algorithm "
                 f"{se['baseline_total_s_extrapolated']:.1f} s (extrapolated); x{se['speedup_warm']:.0f} warm, "
                 f"x{se['speedup_from_rest']:.0f} from rest; model variants built in {se['model_build_ms']:.0f} ms")
        L.append("")
    sc = results.get("scaling", {})
    if _ok(sc):
        L.append("Size against time, from rest: ms per solve (median)")
        rows = []
        for r in sc["bundled"] + sc["synthetic"]:
            st, la = r["static"], r["lateral"]
            rows.append([r["model"], r["n_unknowns"], _f(st["fast_ms"]), _f(la["fast_ms"]),
                         _f(la.get("baseline_ms"), ".1f"), _f(la.get("speedup"), ".0f"),
                         _f(max(st.get("max_abs_dx", 0), la.get("max_abs_dx", 0)), ".0e"),
                         "yes" if st.get("agree", True) and la.get("agree", True) else
                         ("n/c" if not (st.get("baseline_converged", True) and la.get("baseline_converged", True))
                          else "NO")])
        L.append(_table(["model", "N", "static", "lateral", "paper lat.", "x", "|dx|", "agree"], rows))
        L.append("  n/c: not comparable, the paper algorithm did not reach max|f| < 1e-5 (rounding floor)")
        L.append("")
    b = results.get("batch", {})
    if _ok(b):
        L.append(f"Batched study: {b['variants']} variants ({b['kind']}); {b['mode']}"
                 f"{' (extrapolated from ' + str(b['solved']) + ')' if b.get('extrapolated') else ''}: "
                 f"{b['total_s']:.2f} s total, {b['per_solve_ms']:.3f} ms per solve, {b['converged']} converged; "
                 f"paper algorithm {b['baseline_total_s_extrapolated']:.0f} s (extrapolated), x{b['speedup']:.0f}")
        L.append("")
    e = results.get("e2e", {})
    if _ok(e):
        for k, label in (("rig", "rig --sequence lateral.yaml"), ("offline", "virtual-kc run (offline)")):
            r = e.get(k, {})
            if r.get("available") and r.get("succeeded"):
                solver = (f"solver {r['solver_s']:.3f} s (summary.json), everything else "
                          f"{r['outside_solver_s']:.2f} s" if r.get("solver_s") is not None
                          else "summary.json reports no timing")
                L.append(f"{label}: wall {r['wall_s_median']:.2f} s (median of {len(r['runs'])}, min "
                         f"{r['wall_s_min']:.2f} s, process start included), CPU {_f(r.get('cpu_s_median'), '.2f')} s, "
                         f"peak RSS {r['peak_rss_mb_max']:.0f} MB (largest process), "
                         f"{_f(r.get('peak_tree_rss_mb_max'), '.0f')} MB (with its side process); {solver}")
            else:
                L.append(f"{label}: {r.get('reason', 'not measured')}")
        tl = (e.get("rig") or {}).get("timeline_s")
        if tl:
            L.append("  rig timeline (one more run, --debug; s since the process started): "
                     + ", ".join(f"{k} {v:.2f}" for k, v in tl.items()))
        pa = e.get("parts", {})
        if pa and not pa.get("skipped"):
            imp = pa.get("import_s", {})
            top = sorted(((k, v) for k, v in imp.items() if isinstance(v, float)), key=lambda kv: -kv[1])[:5]
            side = pa.get("side_import_s", {})
            stop = sorted(((k, v) for k, v in side.items() if isinstance(v, float)), key=lambda kv: -kv[1])[:3]
            L.append(f"  where the time goes (fresh processes): interpreter start {_f(pa.get('python_start_s'), '.2f')} s; "
                     f"main process imports {_f(pa.get('import_total_s'), '.2f')} s ("
                     + ", ".join(f"{k} {v:.2f}" for k, v in top) + "); side process imports (meanwhile) "
                     f"{_f(pa.get('side_import_total_s'), '.2f')} s (" + ", ".join(f"{k} {v:.2f}" for k, v in stop)
                     + "); offline run "
                     f"{' '.join(pa.get('offline_without', []))}: {_f(pa.get('offline_bare_wall_s'), '.2f')} s")
        L.append("")
    fr = results.get("first_run", {})
    if _ok(fr):
        from .first_run import text_lines as first_run_lines
        L += first_run_lines(fr) + [""]
    di = results.get("discovery", {})
    if _ok(di):
        from .discovery import text_lines as discovery_lines
        L += discovery_lines(di) + [""]
    lr = results.get("long_run", {})
    if _ok(lr):
        from .long_run import text_lines
        L += text_lines(lr) + [""]
    mo = results.get("modes", {})
    if _ok(mo):
        from .modes import text_lines as modes_lines
        L += modes_lines(mo) + [""]
    lv = results.get("live", {})
    if _ok(lv):
        from .live import text_lines as live_lines
        L += live_lines(lv) + [""]
    pl = results.get("plant", {})
    if _ok(pl):
        from .plant import text_lines as plant_lines
        L += plant_lines(pl) + [""]
    ag = results.get("agreement", {})
    L.append(f"Agreement with the paper's algorithm: {ag.get('compared')} comparisons, max |dx| "
             f"{_f(ag.get('max_abs_dx'), '.1e')} (tolerance {_f(ag.get('tolerance'), '.0e')}): "
             f"{ {True: 'OK', None: 'not measured (no section with the paper algorithm ran)'}.get(ag.get('ok'), 'FAILED ' + str(ag.get('disagree')))}; "
             f"{len(ag.get('not_comparable', []))} not comparable")
    L.append("")
    rows = []
    for t in results.get("targets", []):
        rows.append([t["name"], t["target"], f"{_f(t['value'])} {t['unit']}" if t["value"] is not None else "-",
                     _met(t["met"]), _f(t.get("x_lu32"), ".0f"), _f(t.get("x_residual"), ".0f"), t["note"]])
    L.append("Targets (issue #7); x LU / x residual = the figure in units of one 32x32 LU / one residual call")
    L.append(_table(["target", "goal", "value", "status", "x LU", "x resid", "note"], rows))
    for sec in SECTIONS:
        v = results.get(sec)
        if isinstance(v, dict) and "error" in v:
            L.append(f"section {sec} FAILED: {v['error'].strip().splitlines()[-1]}")
    for sec, f in (results.get("failed_attempts") or {}).items():
        L.append(f"section {sec} FAILED in the run of {f.get('date')} (commit {f.get('git_commit')}): "
                 f"{f['error'].strip().splitlines()[-1]}; its figures above are the previous run's")
    return "\n".join(L)


# ------------------------------------------------------------------------------------------------
# Markdown for the README "Performance" section (python -m benchmarks --markdown results.json)
# ------------------------------------------------------------------------------------------------
def markdown(results) -> str:
    m, s, lim = results.get("machine", {}), results.get("solver", {}), results.get("limits", {})
    blas = m.get("blas", {}).get("blas", {}) if isinstance(m.get("blas"), dict) else {}
    la = lambda k: _f((m.get(k) or [None])[0], ".1f")  # noqa: E731
    L = [f"Latest full run: {m.get('date', '?')[:10]}, commit `{s.get('git_commit')}`"
         f"{' (+ local changes in solver/model)' if s.get('solver_tree_modified') else ''}, "
         f"{results.get('duration_s', 0):.0f} s. Machine: {m.get('cpu')}, {m.get('cores')} cores, "
         f"Python {m.get('python')}, numpy {m.get('numpy')}, scipy {m.get('scipy')}, "
         f"BLAS {blas.get('name', '?')} {blas.get('version', '')}; load average {la('load_average_at_start')} "
         f"at start, {la('load_average_at_end')} at end (shared machine: other jobs ran meanwhile).",
         *[line[0].upper() + line[1:] + "." for line in host_speed_lines(m, "the full run")], ""]
    for sec, mm in sorted((results.get("merged") or {}).items()):
        L[-1:-1] = [f"The `{sec}` section was measured separately (`python -m benchmarks --only {sec}`): "
                    f"{(mm.get('date') or '?')[:10]}, commit `{mm.get('git_commit')}`, "
                    f"{mm.get('duration_s', 0):.0f} s.", ""]
    if _ok(lim):
        L.append(f"Physical-limit references: one 32x32 LU (`scipy.linalg.lu_factor`) {lim['lu32_us']:.1f} us; one "
                 f"residual evaluation {lim['residual_us']:.1f} us ({lim['residual_used']}; the numpy reference "
                 f"{lim['residual_numpy_us']:.0f} us).")
        L.append("")
    pc = results.get("paper_cases", {})
    if _ok(pc):
        L += ["| Paper case (from rest) | linear ms | paper alg. ms | speed-up | nonlinear ms | paper alg. ms | speed-up |",
              "|---|---:|---:|---:|---:|---:|---:|"]
        for a, b in zip(pc["models"]["linear"]["cases"], pc["models"]["nonlinear"]["cases"]):
            L.append(f"| N{a['case']} | {a['fast_ms']:.2f} | {a['baseline_ms']:.0f} | {a['speedup']:.0f}x | "
                     f"{b['fast_ms']:.2f} | {b['baseline_ms']:.0f} | {b['speedup']:.0f}x |")
        L.append("")
    rows = []
    sw = results.get("sweep", {})
    if _ok(sw):
        for k, v in sw["models"].items():
            rows.append(f"| warm lateral sweep step, {k} ({v['steps']} steps x {v['samples'] // v['steps']}) | "
                        f"median {v['median_ms']:.3f} ms, p99 {v['p99_ms']:.3f} ms, max {v['max_ms']:.2f} ms "
                        f"(CPU time: median {_f(v.get('cpu_median_ms'))} ms, p99 {_f(v.get('cpu_p99_ms'))} ms) | "
                        f"{v['baseline_from_rest_median_ms']:.0f} ms (from rest) | {v['speedup']:.0f}x |")
    se = results.get("sensitivity", {})
    if _ok(se):
        rows.append(f"| sensitivity grid {se['n_K']} K x {se['n_Fx']} Fx ({se['solves']} solves) | "
                    f"{se['warm_total_s']:.2f} s warm, {se['from_rest_total_s']:.2f} s from rest | "
                    f"{se['baseline_total_s_extrapolated']:.0f} s (extrapolated) | {se['speedup_warm']:.0f}x |")
    b = results.get("batch", {})
    if _ok(b):
        rows.append(f"| {b['variants']} load-case variants, {b['mode']} | {b['total_s']:.2f} s "
                    f"({b['per_solve_ms']:.2f} ms each); loop from rest {b['from_rest_loop']['per_solve_ms']:.2f} ms each | "
                    f"{b['baseline_total_s_extrapolated']:.0f} s (extrapolated) | {b['speedup']:.0f}x |")
    e = results.get("e2e", {})
    if _ok(e):
        for k, label in (("rig", "`rig --sequence lateral.yaml` (whole process, MCAP + Rerun)"),
                         ("offline", "`virtual-kc run --sequence lateral.yaml` (whole process)")):
            r = e.get(k, {})
            if r.get("available") and r.get("succeeded"):
                extra = (f"; solver {r['solver_s']:.2f} s of it" if r.get("solver_s") is not None else "")
                tree = r.get("peak_tree_rss_mb_max")
                rss = (f"peak RSS {tree:.0f} MB with its side process ({r['peak_rss_mb_max']:.0f} MB largest)"
                       if tree else f"peak RSS {r['peak_rss_mb_max']:.0f} MB")
                rows.append(f"| {label} | {r['wall_s_median']:.2f} s wall (median of {len(r['runs'])}), {rss}"
                            f"{extra} | - | - |")
            else:
                rows.append(f"| {label} | {r.get('reason', 'not measured')} | - | - |")
        tl = (e.get("rig") or {}).get("timeline_s")
        if tl:
            rows.append("| `rig` timeline, one more run with `--debug` (s since the process started) | "
                        + ", ".join(f"{k} {v:.2f}" for k, v in tl.items()) + " | - | - |")
    fr = results.get("first_run", {})
    if _ok(fr):
        from .first_run import markdown_rows as first_run_rows
        rows += first_run_rows(fr)
    di = results.get("discovery", {})
    if _ok(di):
        from .discovery import markdown_rows as discovery_rows
        rows += discovery_rows(di)
    lr = results.get("long_run", {})
    if _ok(lr):
        from .long_run import markdown_rows
        rows += markdown_rows(lr)
    if rows:
        L += ["| Case | virtual_kc | paper alg. | speed-up |", "|---|---|---:|---:|"] + rows + [""]
    sc = results.get("scaling", {})
    if _ok(sc):
        L += ["| Model | unknowns | static ms | lateral ms | paper alg. lateral ms |", "|---|---:|---:|---:|---:|"]
        for r in sc["bundled"] + sc["synthetic"]:
            L.append(f"| {r['model']} | {r['n_unknowns']} | {r['static']['fast_ms']:.2f} | "
                     f"{r['lateral']['fast_ms']:.2f} | {_f(r['lateral'].get('baseline_ms'), '.0f')} |")
        L.append("")
    ag = results.get("agreement", {})
    L.append(f"Agreement: in {ag.get('compared')} comparisons the two solvers' answers differ by at most "
             f"{_f(ag.get('max_abs_dx'), '.1e')} mm/rad (required < {_f(ag.get('tolerance'), '.0e')}); "
             f"{len(ag.get('not_comparable', []))} comparisons were not possible because one solver did not converge.")
    L += ["", "| Target (issue #7) | goal | measured | status | in 32x32 LUs | in residual calls |",
          "|---|---|---:|---|---:|---:|"]
    for t in results.get("targets", []):
        val = f"{_f(t['value'])} {t['unit']}" if t["value"] is not None else "-"
        L.append(f"| {t['name']} | {t['target']} | {val} | {_met(t['met'])} | {_f(t.get('x_lu32'), '.0f')} | "
                 f"{_f(t.get('x_residual'), '.0f')} |")
    return "\n".join(L)
