"""K&C map FMU benchmark (issue 31, part 2): ``python -m benchmarks --only fmu`` or
``python -m benchmarks.fmu [--smoke]``.

For the bundled corner (config/double_wishbone.yaml) and the bundled axle
(config/double_wishbone_axle.yaml), each at several grids (the default among them):

- the time to tabulate the maps and to build the FMU, and to instantiate it (the derivative
  tables of the cubic interpolation are built then);
- **one FMU step's cost** (target <= 20 us): a small C driver compiled here loads the FMU's
  binary with dlopen and times ``fmi2SetReal`` (every input) + ``fmi2DoStep`` + ``fmi2GetReal``
  (every output) over 200,000 steps of changing inputs; fmpy's step (Python, ctypes) beside it;
- **the error against full solves** at 1,000 random states inside the grid (500 in the non-default
  grids; the smoke run 20), read from the FMU through fmpy: largest wheel-centre error (mm) and
  toe and camber error (deg), per load case (:func:`load_cases`): every wrench component at once
  uniform in +-f times the bundled sequences' amplitudes
  (:data:`virtual_kc.maps.maps.SEQUENCE_AMPLITUDES`), f = 0, 0.05, 0.1, 0.25, 0.5, 1 (the default
  grid; the others 0 and 0.05); each load channel alone (:mod:`virtual_kc.maps.load_tables`: the
  sequences' patterns) uniform in +-its full amplitude; every sequence pattern at once at
  f = 0.1, 0.25, 0.5, 1 (the default grid). A state whose full solve does not converge (some at
  full amplitude near the ends of travel) is left out and counted;
- at the default grid (and the smoke run's), the same FMU **with the model's equations**
  (:func:`equations_bench`, parameter use_model_equations on): its step on a smooth 1 kHz sweep
  and on random jumps, its error at every wrench component and every pattern at once, full
  amplitude.
"""
from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

DRIVER = r"""
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <math.h>
#include <string.h>
typedef void *(*inst_t)(const char *, int, const char *, const char *, const void *, int, int);
typedef int (*setup_t)(void *, int, double, double, int, double);
typedef int (*mode_t)(void *);
typedef int (*setreal_t)(void *, const unsigned *, size_t, const double *);
typedef int (*getreal_t)(void *, const unsigned *, size_t, double *);
typedef int (*dostep_t)(void *, double, double, int);
typedef int (*setbool_t)(void *, const unsigned *, size_t, const int *);
typedef void (*free_t)(void *);
typedef int (*getint_t)(void *, const unsigned *, size_t, int *);
static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}
static void logger(void *env, const char *name, int status, const char *cat, const char *msg, ...) {
    (void)env; (void)name; (void)status; (void)cat; fprintf(stderr, "fmu: %s\n", msg);
}
struct callbacks { void *logger, *alloc, *freem, *step, *env; };
int main(int argc, char **argv) {
    /* so guid n_in n_out n_steps mode lo_1 hi_1 ... (every input's range); mode "random": every
       step's inputs uniform in their ranges (4096 rows, cycled); "sweep": a 1 kHz trajectory, each
       input a sine over its range at its own frequency (0.5 .. 2 Hz); "table FILE": the rows of
       FILE (n_in doubles each, a 1 kHz trajectory, run forth and back); "...-equations" /
       "...-maps": the FMU's parameter use_model_equations set true / false (an FMU of maps alone
       has none: no suffix) */
    void *h = dlopen(argv[1], RTLD_NOW);
    if (!h) { fprintf(stderr, "%s\n", dlerror()); return 2; }
    int n_in = atoi(argv[3]), n_out = atoi(argv[4]);
    long n_steps = atol(argv[5]);
    inst_t inst = (inst_t)dlsym(h, "fmi2Instantiate");
    setup_t setup = (setup_t)dlsym(h, "fmi2SetupExperiment");
    mode_t enter = (mode_t)dlsym(h, "fmi2EnterInitializationMode"), leave = (mode_t)dlsym(h, "fmi2ExitInitializationMode");
    setreal_t setr = (setreal_t)dlsym(h, "fmi2SetReal");
    getreal_t getr = (getreal_t)dlsym(h, "fmi2GetReal");
    dostep_t step = (dostep_t)dlsym(h, "fmi2DoStep");
    free_t fr = (free_t)dlsym(h, "fmi2FreeInstance");
    struct callbacks cb = {(void *)logger, (void *)calloc, (void *)free, NULL, NULL};
    struct timespec i0, i1;
    clock_gettime(CLOCK_MONOTONIC, &i0);
    void *c = inst("bench", 1, argv[2], "", &cb, 0, 0);  /* builds the derivative tables */
    if (!c) return 3;
    setup(c, 0, 0.0, 0.0, 0, 0.0);
    if (strstr(argv[6], "-equations") || strstr(argv[6], "-maps")) {  /* the parameter use_model_equations (Boolean 0) */
        setbool_t setb = (setbool_t)dlsym(h, "fmi2SetBoolean");
        unsigned vr0 = 0;
        int on = strstr(argv[6], "-equations") != NULL;
        if (setb(c, &vr0, 1, &on) != 0) return 4;
    }
    enter(c); leave(c);
    clock_gettime(CLOCK_MONOTONIC, &i1);
    unsigned *vin = malloc(sizeof(unsigned) * n_in), *vout = malloc(sizeof(unsigned) * n_out);
    for (int k = 0; k < n_in; k++) vin[k] = k;
    for (int k = 0; k < n_out; k++) vout[k] = n_in + k;
    int n_tab = 4096, sweep = argv[6][0] == 's' || argv[6][0] == 't';  /* "sweep...", "table..." */
    double *u, *y = malloc(sizeof(double) * n_out);
    if (argv[6][0] == 't') {  /* "table": the rows of the trajectory in argv[7], n_in doubles each */
        FILE *f = fopen(argv[7], "rb");
        if (!f) return 5;
        fseek(f, 0, SEEK_END);
        n_tab = (int)(ftell(f) / (long)(sizeof(double) * n_in));
        fseek(f, 0, SEEK_SET);
        u = malloc(sizeof(double) * n_in * n_tab);
        if (n_tab < 1 || fread(u, sizeof(double) * n_in, n_tab, f) != (size_t)n_tab) return 5;
        fclose(f);
    } else {  /* "random", "sweep": the rows from every input's range */
        u = malloc(sizeof(double) * n_in * n_tab);
        srand(1);
        for (int r = 0; r < n_tab; r++)
            for (int k = 0; k < n_in; k++) {
                double lo = atof(argv[7 + 2 * k]), hi = atof(argv[8 + 2 * k]);
                double f = 0.5 + 1.5 * k / (double)n_in;  /* Hz */
                u[r * n_in + k] = sweep ? 0.5 * (lo + hi) + 0.5 * (hi - lo) * sin(6.283185307179586 * f * r * 0.001 + k)
                                        : lo + (hi - lo) * (rand() / (double)RAND_MAX);
            }
    }
    double sum = 0.0, t = 0.0, *dt = malloc(sizeof(double) * n_steps);
    long unsolved = 0;
    int equations = strstr(argv[6], "-equations") != NULL;
    getint_t geti = (getint_t)dlsym(h, "fmi2GetInteger");
    struct timespec a, b, s0, s1;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long s = 0; s < n_steps; s++) {  /* a sweep's 4096 rows run forth and back: the trajectory stays smooth */
        long r = s % n_tab;
        if (sweep && (s / n_tab) % 2) r = n_tab - 1 - r;
        clock_gettime(CLOCK_MONOTONIC, &s0);
        setr(c, vin, n_in, u + r * n_in);
        step(c, t, 0.001, 1);
        getr(c, vout, n_out, y);
        clock_gettime(CLOCK_MONOTONIC, &s1);
        dt[s] = (s1.tv_sec - s0.tv_sec) * 1e6 + (s1.tv_nsec - s0.tv_nsec) / 1e3;
        if (equations) {  /* solve_status (Integer 0): 1 solved, -1 the maps answered */
            unsigned vr0 = 0;
            int st = 0;
            geti(c, &vr0, 1, &st);
            unsolved += st != 1;
        }
        sum += y[s % n_out];
        t += 0.001;
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    double us = ((b.tv_sec - a.tv_sec) * 1e6 + (b.tv_nsec - a.tv_nsec) / 1e3) / n_steps;
    double inst_ms = (i1.tv_sec - i0.tv_sec) * 1e3 + (i1.tv_nsec - i0.tv_nsec) / 1e6;
    qsort(dt, n_steps, sizeof(double), cmp_double);
    /* mean (the whole loop over the steps), check sum, instantiation, median, 99th percentile,
       largest step, steps not solved by the equations */
    printf("%.6f %.17g %.6f %.6f %.6f %.6f %ld\n", us, sum, inst_ms, dt[n_steps / 2], dt[(long)(0.99 * (n_steps - 1))],
           dt[n_steps - 1], unsolved);
    fr(c);
    return 0;
}
"""

FRACTIONS = (0.05, 0.1, 0.25, 0.5, 1.0)
COMBINED_FRACTIONS = (0.1, 0.25, 0.5, 1.0)
SEQUENCE_CHANNELS = ("Fx_cp_N", "Fx_hub_N", "Fy_cp_N", "Fz_cp_N", "Mz_Nm")  # the bundled sequences' patterns


def pattern_states(maps, n, channels, fraction, seed):
    """``n`` random points inside the grid and, on every wheel, the load channels ``channels``
    (:data:`virtual_kc.maps.load_tables.CHANNELS`) uniform in +-fraction x their amplitude, the
    others zero, as wheel-centre wrenches (the channels' patterns)."""
    from virtual_kc.maps.load_tables import AMPLITUDES, CHANNELS, pattern_matrix
    from virtual_kc.model.loading import load_model
    rng = np.random.default_rng(seed)
    lo = np.array([a.values[0] for a in maps.axes])
    hi = np.array([a.values[-1] for a in maps.axes])
    pts = rng.uniform(lo, hi, (n, len(maps.axes)))
    model = load_model(maps.model_file)
    idx = [CHANNELS.index(c) for c in channels]
    loads = np.zeros((n, 6 * len(maps.wheels)))
    for k, w in enumerate(model.wheels):
        a = np.zeros((n, 6))
        a[:, idx] = rng.uniform(-1.0, 1.0, (n, len(idx))) * AMPLITUDES[idx] * fraction
        loads[:, 6 * k: 6 * k + 6] = a @ pattern_matrix(model, w).T
    return pts, loads


def load_cases(maps, n, default: bool, seed: int = 7) -> list:
    """``[(label, points, loads)]``: every wrench component at once uniform in +-f x
    SEQUENCE_AMPLITUDES (``all@f``), each channel alone at full amplitude (``<channel>``), every
    sequence pattern at once (``patterns@f``)."""
    from virtual_kc.maps.load_tables import CHANNELS
    from virtual_kc.maps.maps import random_states
    out = [(f"all@{f:g}", *random_states(maps, n, f, seed=seed)) for f in (0.0,) + (FRACTIONS if default else (0.05,))]
    out += [(c, *pattern_states(maps, n, [c], 1.0, seed + 1 + i)) for i, c in enumerate(CHANNELS)]
    if default:
        out += [(f"patterns@{f:g}", *pattern_states(maps, n, SEQUENCE_CHANNELS, f, seed + 11 + i))
                for i, f in enumerate(COMBINED_FRACTIONS)]
    return out


def _driver(tmp: Path) -> Path:
    from virtual_kc.maps.fmu import compiler
    src = tmp / "fmu_driver.c"
    src.write_text(DRIVER)
    exe = tmp / "fmu_driver"
    subprocess.run([compiler(), "-O2", "-std=c99", "-D_POSIX_C_SOURCE=199309L", "-o", str(exe), str(src), "-ldl", "-lm"],
                   check=True, capture_output=True, text=True)
    return exe


def _has_equations(md) -> bool:
    """Whether the FMU of model description ``md`` holds the model's equations (their parameter)."""
    return any(v.name == "use_model_equations" for v in md.modelVariables)


def step_cost_us(fmu: Path, maps, tmp: Path, steps: int, mode: str = "random", fraction: float = 1.0) -> tuple:
    """One step (set every input, fmi2DoStep, get every output) in us, by the C driver, and the
    instantiation's time in ms (fmi2Instantiate builds the derivative tables). ``mode``: the
    driver's (random inputs every step, or a smooth 1 kHz sweep; "-equations" with the model's
    equations, else the maps); the loads over +-``fraction`` x their amplitudes."""
    st = step_cost(fmu, maps, tmp, steps, mode, fraction)
    return st["mean_us"], st["instantiate_ms"]


def pattern_sweep(maps, model, rows: int, fraction: float) -> np.ndarray:
    """A 1 kHz trajectory of ``rows`` steps (rows x inputs): every travel and the rack a sine over
    its range (the driver's sweep), and on every wheel every bundled sequence's load pattern at
    once (:data:`SEQUENCE_CHANNELS`: braking and traction, lateral, vertical, aligning torque), each
    a sine of +-``fraction`` x its amplitude at its own frequency (0.4 .. 1.9 Hz), as wheel-centre
    wrenches: the loads the sequences apply, all together."""
    from virtual_kc.maps.load_tables import AMPLITUDES, CHANNELS, pattern_matrix
    t = np.arange(rows) * 0.001
    n_ax = len(maps.axes)
    n_in = n_ax + 6 * len(maps.wheels)
    u = np.zeros((rows, n_in))
    for k, a in enumerate(maps.axes):
        lo, hi = a.values[0], a.values[-1]
        u[:, k] = 0.5 * (lo + hi) + 0.5 * (hi - lo) * np.sin(2 * np.pi * (0.5 + 1.5 * k / n_in) * t + k)
    idx = [CHANNELS.index(c) for c in SEQUENCE_CHANNELS]
    for w, wheel in enumerate(model.wheels):
        ch = np.zeros((rows, len(CHANNELS)))
        for i, c in enumerate(idx):
            f_hz = 0.4 + 0.3 * i + 0.15 * w
            ch[:, c] = fraction * AMPLITUDES[c] * np.sin(2 * np.pi * f_hz * t + 1.0 + i + 2 * w)
        u[:, n_ax + 6 * w: n_ax + 6 * w + 6] = ch @ pattern_matrix(model, wheel).T
    return u


def step_cost(fmu: Path, maps, tmp: Path, steps: int, mode: str = "random", fraction: float = 1.0,
              table: np.ndarray | None = None) -> dict:
    """:func:`step_cost_us` with the distribution: the mean step, its median, 99th percentile and
    largest (us), and with the equations the steps they did not solve (the maps answered).
    ``table`` (mode "table..."): the trajectory's rows (:func:`pattern_sweep`)."""
    import fmpy
    from virtual_kc.maps.maps import SEQUENCE_AMPLITUDES
    md = fmpy.read_model_description(str(fmu))
    d = Path(fmpy.extract(str(fmu), unzipdir=str(tmp / ("x_" + fmu.stem))))
    so = d / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    n_in = sum(1 for v in md.modelVariables if v.causality == "input" and v.type == "Real")
    n_out = sum(1 for v in md.modelVariables if v.causality == "output" and v.type == "Real")
    ranges = []
    for a in maps.axes:
        ranges += [a.values[0], a.values[-1]]
    for amp in np.tile(SEQUENCE_AMPLITUDES, len(maps.wheels)) * fraction:  # loads over the tables' whole range
        ranges += [-amp, amp]
    if "-" not in mode and _has_equations(md):
        mode += "-maps"  # an FMU with the equations: the maps unless asked
    if mode.startswith("table"):
        path = tmp / "trajectory.f64"
        np.ascontiguousarray(table, dtype="<f8").tofile(path)
        ranges = [str(path)]
    p = subprocess.run([str(_driver(tmp)), str(so), md.guid, str(n_in), str(n_out), str(steps), mode]
                       + [v if isinstance(v, str) else repr(float(v)) for v in ranges],
                       check=True, capture_output=True, text=True)
    w = p.stdout.split()
    return {"mean_us": float(w[0]), "instantiate_ms": float(w[2]), "median_us": float(w[3]), "p99_us": float(w[4]),
            "max_us": float(w[5]), "steps": steps, **({"not_solved": int(w[6])} if "-equations" in mode else {})}


def _slave(fmu: Path, unzip: Path, equations: bool = False):
    """(an initialised fmpy FMU2Slave of ``fmu``, its input and output value references); with
    ``equations`` its parameter use_model_equations set (without, set false where the FMU has it:
    the maps)."""
    import fmpy
    from fmpy.fmi2 import FMU2Slave
    md = fmpy.read_model_description(str(fmu))
    s = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(str(fmu), unzipdir=str(unzip)),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    if equations or _has_equations(md):
        s.setBoolean([0], [bool(equations)])
    s.enterInitializationMode()
    s.exitInitializationMode()
    return (s, [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Real"],
            [v.valueReference for v in md.modelVariables if v.causality == "output" and v.type == "Real"])


def fmpy_step_us(fmu: Path, tmp: Path, steps: int) -> float:
    s, vin, vout = _slave(fmu, tmp / ("p_" + fmu.stem))
    u = [0.0] * len(vin)
    t0 = time.perf_counter()
    for k in range(steps):
        u[0] = (k % 100) * 0.1
        s.setReal(vin, u)
        s.doStep(k * 0.001, 0.001)
        s.getReal(vout)
    us = 1e6 * (time.perf_counter() - t0) / steps
    s.terminate()
    s.freeInstance()
    return us


def fmu_errors(fmu: Path, maps, model, tmp: Path, cases, equations: bool = False) -> dict:
    """Largest and 99th-percentile errors of the FMU (through fmpy) against full solves, per load
    case of :func:`load_cases`; with ``equations`` the FMU solving the model's equations (its
    steps' solve_status counted: those it did not solve give the maps' values)."""
    from virtual_kc.maps.maps import output_errors, solve_outputs
    s, vin, vout = _slave(fmu, tmp / ("e_" + fmu.stem + ("_eq" if equations else "")), equations)
    out = {}
    for label, pts, loads in cases:
        got, exact = [], []
        failed = unsolved = 0
        for k, (p, ld) in enumerate(zip(pts, loads)):
            try:
                exact.append(solve_outputs(model, p, ld)[0])
            except ValueError:  # the full solve itself fails (large loads at the ends of travel)
                failed += 1
                continue
            s.setReal(vin, list(np.concatenate([p, ld])))
            s.doStep(k * 0.001, 0.001)
            got.append(s.getReal(vout))
            if equations and s.getInteger([0])[0] != 1:
                unsolved += 1
        e = output_errors(maps, got, exact)
        out[label] = {"states": len(exact), "solves_not_converged": failed,
                      **({"fmu_steps_not_solved": unsolved} if equations else {}),
                      **{f"{k}_max": float(v.max()) for k, v in e.items()},
                      **{f"{k}_p99": float(np.percentile(v, 99)) for k, v in e.items()},
                      "met": bool(e["centre_mm"].max() <= 0.1 and e["toe_deg"].max() <= 0.01
                                  and e["camber_deg"].max() <= 0.01)}
    s.terminate()
    s.freeInstance()
    return out


def fmu_bench(plan_or_smoke) -> dict:
    smoke = plan_or_smoke is True or getattr(plan_or_smoke, "smoke", False) or (
        getattr(plan_or_smoke, "name", "") == "smoke")
    if shutil.which("cc") is None and shutil.which("gcc") is None:
        return {"skipped": True, "reason": "no C compiler"}
    from virtual_kc.maps.fmu import build_fmu
    from virtual_kc.maps.load_tables import DEFAULT_LEVELS, DEFAULT_LOAD_RACK_NODES, DEFAULT_LOAD_TRAVEL_NODES
    from virtual_kc.maps.maps import DEFAULT_RACK_NODES, DEFAULT_TRAVEL_NODES, grid_axes, load_grid_axes, tabulate
    from virtual_kc.model.loading import load_model
    # (travel nodes, rack nodes, load levels, load travel nodes, load rack nodes)
    default = (DEFAULT_TRAVEL_NODES, DEFAULT_RACK_NODES, DEFAULT_LEVELS, DEFAULT_LOAD_TRAVEL_NODES,
               DEFAULT_LOAD_RACK_NODES)
    cases = {"double_wishbone.yaml": [(4, 4, 5, 4, 4), (7, 7, 5, 7, 7), default, (13, 13, 0, 0, 0),
                                      (13, 13, 5, 5, 5), (13, 13, 5, 13, 13), (25, 25, 5, 13, 13)],
             "double_wishbone_axle.yaml": [(5, 5, 5, 5, 5), default, (13, 13, 5, 5, 5), (13, 13, 0, 0, 0)]}
    if smoke:
        cases = {"double_wishbone.yaml": [(4, 4, 3, 3, 3)], "double_wishbone_axle.yaml": [(3, 3, 3, 2, 2)]}
    out = {"smoke": bool(smoke), "target_step_us": 20.0, "target_centre_mm": 0.1, "target_toe_camber_deg": 0.01,
           "models": {}}
    with tempfile.TemporaryDirectory(prefix="bench_fmu_") as d:
        tmp = Path(d)
        for name, grids in cases.items():
            model = load_model(name)
            rows = []
            for tn, rn, lv, ltn, lrn in grids:
                t0 = time.perf_counter()
                axes = grid_axes(model, travel_nodes=tn, rack_nodes=rn)
                maps = tabulate(model, axes, load_levels=lv,
                                load_axes=load_grid_axes(model, axes, ltn, lrn) if lv else None)
                t1 = time.perf_counter()
                fmu = build_fmu(maps, tmp / f"{Path(name).stem}_{tn}_{rn}_{lv}_{ltn}_{lrn}.fmu")
                t2 = time.perf_counter()
                is_default = (tn, rn, lv, ltn, lrn) == default
                n = 20 if smoke else (1000 if is_default else 500)
                rows.append({"travel_nodes": tn, "rack_nodes": rn, "nodes": len(maps.nodes()), "default": is_default,
                             "load_levels": lv, "load_travel_nodes": ltn if lv else None,
                             "load_rack_nodes": lrn if lv else None,
                             "load_nodes": 0 if maps.loads is None else int(np.prod(maps.loads.shape)),
                             "tabulate_s": t1 - t0, "build_s": t2 - t1, "fmu_bytes": fmu.stat().st_size,
                             **dict(zip(("step_us", "instantiate_ms"),
                                        step_cost_us(fmu, maps, tmp, 2000 if smoke else 200_000))),
                             "fmpy_step_us": fmpy_step_us(fmu, tmp, 200 if smoke else 5000),
                             "errors": fmu_errors(fmu, maps, model, tmp, load_cases(maps, n, is_default or smoke))})
                if is_default or smoke:  # the same maps with the model's equations (kc_solve.h)
                    rows[-1]["equations"] = equations_bench(model, maps, tmp, smoke, n)
            out["models"][name] = rows
    return out


def equations_bench(model, maps, tmp: Path, smoke: bool, n: int) -> dict:
    """The FMU with the model's equations, use_model_equations on: its build time, its step cost on
    a smooth 1 kHz sweep of every input (the loads to 25 %, 50 % and 100 % of the amplitudes; the
    least of three runs of 5,000 steps), on the travels' sweep with every bundled sequence's load
    pattern at once at full amplitude (:func:`pattern_sweep`: the loads the sequences apply, all
    together) and on random inputs every step (each step a jump: the worst case); each with its
    distribution (median, p99, largest step, steps not solved); and its error against full
    solves at ``n`` random states, every wrench component at once and every sequence pattern at
    once, full amplitude."""
    from virtual_kc.maps.fmu import build_fmu
    t0 = time.perf_counter()
    fmu = build_fmu(maps, tmp / f"{Path(model.file).stem}_equations.fmu", model=model)
    build_s = time.perf_counter() - t0
    ed = tmp / "equations_driver"
    ed.mkdir(exist_ok=True)
    steps = 500 if smoke else 5_000
    # the last: the bundled sequences' load patterns all at once, full amplitude, on the travels' sweep
    trajectories = (("sweep@0.25", "sweep", 0.25, steps, None), ("sweep@0.5", "sweep", 0.5, steps, None),
                    ("sweep@1", "sweep", 1.0, steps, None), ("random@1", "random", 1.0, max(steps // 20, 100), None),
                    ("patterns-sweep@1", "table", 1.0, steps, pattern_sweep(maps, model, 4096, 1.0)))
    dist = {}
    for label, mode, frac, k, table in trajectories:
        # the least of three runs: this host's other load only ever adds
        runs = [step_cost(fmu, maps, ed, k, mode + "-equations", frac, table=table) for _ in range(3)]
        dist[label] = min(runs, key=lambda r: r["mean_us"])
    cost = {label: d["mean_us"] for label, d in dist.items()}
    cases = [c for c in load_cases(maps, n, True) if c[0] in ("all@1", "patterns@1")]
    return {"build_s": build_s, "fmu_bytes": fmu.stat().st_size, "step_us": cost, "step_distribution": dist,
            "errors": fmu_errors(fmu, maps, model, tmp, cases, equations=True)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true")
    a = ap.parse_args(argv)
    print(json.dumps(fmu_bench(a.smoke), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
