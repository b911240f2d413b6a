"""``python -m benchmarks [--smoke] [--out FILE] [--only SECTION ...]`` (``make bench``, ``make bench-smoke``).

Prints the table and writes the JSON results. The full run writes ``benchmarks/results.json``
(committed); ``--smoke`` runs a few seconds' worth of every section and, unless ``--out`` is
given, writes to the temporary directory so the committed results are not overwritten.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _jsonable(o):
    import numpy as np
    if isinstance(o, dict):
        return {str(k): _jsonable(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.ndarray):
        return _jsonable(o.tolist())
    if isinstance(o, (np.bool_,)):
        return bool(o)
    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, (float, np.floating)):
        v = float(o)
        return v if v == v and abs(v) != float("inf") else None
    return o


def _out_path(a) -> Path:
    if a.out:
        return Path(a.out)
    if a.smoke:
        return Path(tempfile.gettempdir()) / f"virtual_kc_bench_smoke_{os.getuid()}.json"
    return HERE / "results.json"


def _keep_other_sections(results, path: Path, only) -> None:
    """With ``--only``: the sections not run now come from the existing results file (same mode),
    so running one section does not destroy the others."""
    try:
        old = json.loads(path.read_text())
    except (OSError, ValueError):
        return
    if old.get("mode") != results.get("mode"):
        return
    # this run's machine and commit describe only the sections run now: they go to "merged", the
    # header keeps describing the run that measured the other sections
    now = {k: results.pop(k) for k in ("machine", "solver", "cold_first_solve_ms") if k in results}
    for k, v in old.items():
        if k not in results and k not in ("agreement", "targets", "merged", "failed_attempts"):
            results[k] = v
    results.setdefault("section_s", {})
    for k, v in (old.get("section_s") or {}).items():
        results["section_s"].setdefault(k, v)
    merged = dict(old.get("merged") or {})
    failed_attempts = dict(old.get("failed_attempts") or {})
    for sec in only:
        prev = old.get(sec)
        if (isinstance(results.get(sec), dict) and "error" in results[sec] and isinstance(prev, dict)
                and "error" not in prev):
            # a section that failed now keeps the figures it had (the file is committed): the
            # failure is kept beside them, with when and on which commit it happened
            failed_attempts[sec] = {"date": (now.get("machine") or {}).get("date"),
                                    "git_commit": (now.get("solver") or {}).get("git_commit"),
                                    "error": results[sec]["error"]}
            results[sec] = prev
            if sec in (old.get("section_s") or {}):
                results["section_s"][sec] = old["section_s"][sec]
            continue
        failed_attempts.pop(sec, None)
        merged[sec] = {"date": (now.get("machine") or {}).get("date"),
                       "git_commit": (now.get("solver") or {}).get("git_commit"), "machine": now.get("machine"),
                       "solver": now.get("solver")}
    results["merged"] = merged
    if failed_attempts:
        results["failed_attempts"] = failed_attempts
    else:
        results.pop("failed_attempts", None)


def _study_section(plan):
    from . import study
    return study.study(plan)


def _fit_section(plan):
    from . import fit
    return fit.fit_bench(plan)


def _fmu_section(plan):
    from . import fmu
    return fmu.fmu_bench(plan)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="a few seconds: every section, tiny sizes")
    ap.add_argument("--out", metavar="FILE", help="JSON results (default: benchmarks/results.json; with --smoke "
                                                  "the temporary directory)")
    ap.add_argument("--only", nargs="+", metavar="SECTION",
                    choices=("limits", "paper_cases", "sweep", "sensitivity", "scaling", "batch", "axle", "e2e",
                             "first_run", "discovery", "long_run", "modes", "study", "fit", "live", "fmu", "friction", "plant"),
                    help="run only these sections; the other sections of an existing JSON results file of the "
                         "same mode are kept")
    ap.add_argument("--print", dest="print_file", metavar="FILE", help="print the table of an existing results file")
    ap.add_argument("--markdown", metavar="FILE", help="print an existing results file as Markdown (README)")
    a = ap.parse_args(argv)

    from . import report
    if a.markdown:
        print(report.markdown(json.loads(Path(a.markdown).read_text())))
        return 0
    if a.print_file:
        print(report.text(json.loads(Path(a.print_file).read_text())))
        return 0

    t_start = time.perf_counter()
    # The very first solve of the process (imports done, numba's cached machine code loaded on demand).
    from virtual_kc import LoadCase, load_model, solve
    m0 = load_model("double_wishbone.yaml")
    t0 = time.perf_counter()
    solve(m0, LoadCase.at_wheel(m0, (0.0, 0.0, 4709.0)))
    cold_ms = 1e3 * (time.perf_counter() - t0)

    from . import axle, cases, discovery, e2e, first_run, friction, live, long_run, machine, modes, plant
    plan = cases.Plan.smoke_plan() if a.smoke else cases.Plan.full()
    results = {"schema": 1, "mode": "smoke" if a.smoke else "full", "machine": machine.machine_info(),
               "solver": machine.solver_info(), "cold_first_solve_ms": cold_ms}
    steps = [("limits", cases.limits), ("paper_cases", cases.paper_cases), ("sweep", cases.sweep),
             ("sensitivity", cases.sensitivity), ("scaling", cases.scaling), ("batch", cases.batch),
             ("axle", axle.axle),
             ("e2e", e2e.e2e), ("first_run", first_run.first_run), ("discovery", discovery.discovery),
             ("long_run", long_run.long_run), ("modes", modes.modes_bench), ("study", _study_section),
             ("fit", _fit_section), ("live", live.live), ("fmu", _fmu_section),
             ("friction", friction.friction_bench),
             ("plant", plant.plant)]
    failed = []
    probes = {}  # the host's speed before each section (machine.speed_probe)
    for name, fn in steps:
        if a.only and name not in a.only:
            continue
        probes[name] = machine.speed_probe()
        t0 = time.perf_counter()
        print(f"[bench] {name} ...", file=sys.stderr, flush=True)
        try:
            results[name] = fn(plan)
        except Exception:
            results[name] = {"error": traceback.format_exc()}
            failed.append(name)
        results.setdefault("section_s", {})[name] = time.perf_counter() - t0
        print(f"[bench] {name}: {results['section_s'][name]:.1f} s", file=sys.stderr, flush=True)
    probes["end"] = machine.speed_probe()
    results["machine"]["host_speed"] = machine.probe_summary(probes)
    if a.only:
        _keep_other_sections(results, _out_path(a), a.only)
    results["agreement"] = report.agreement(results)
    results["targets"] = report.targets(results)
    if a.only and results.get("merged"):
        for sec in a.only:
            if sec in results["merged"]:
                results["merged"][sec]["duration_s"] = time.perf_counter() - t_start
                if hasattr(os, "getloadavg") and results["merged"][sec].get("machine"):
                    results["merged"][sec]["machine"]["load_average_at_end"] = list(os.getloadavg())
    else:
        results["duration_s"] = time.perf_counter() - t_start
        if hasattr(os, "getloadavg"):
            results["machine"]["load_average_at_end"] = list(os.getloadavg())
    results = _jsonable(results)

    out = _out_path(a)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1) + "\n")
    print(report.text(results))
    print(f"\nresults written to {out}", flush=True)
    if failed:
        print(f"benchmarks: sections failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    if results["agreement"]["ok"] is False:
        print("benchmarks: the fast solver and the paper's algorithm disagree (see 'agreement')", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
