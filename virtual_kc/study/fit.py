"""``virtual-kc fit``: correlate a model with measured K&C tests (docs/correlation.md).

A fit file names the base model, the measured tests (each with its channel map and the channels
to fit), the parameters (the study's factor language, the range being the bounds) and the
objective. :func:`run_fit` then solves the bounded nonlinear least-squares problem

    min_p  sum over tests, channels, samples of ((model(p) - measured) / noise)^2
           [+ sum over gradients of ((g(p) - g_measured) / gradient noise)^2]

with ``scipy.optimize.least_squares`` (trust-region reflective), in parameters scaled to [0, 1]
over their bounds. Each test is re-run along its own measured input path (a loop as a loop),
warm-started sample by sample and from the previous variant. The Jacobian is by forward finite
differences: one batch of variants per iteration, evaluated serially or on Dask (a local cluster
or an existing one), so a fit runs on a cluster as a study does.

At the optimum: 95 % confidence intervals from the Jacobian and the residual variance, the
parameter correlation matrix, and identifiability: a parameter no test loads is held at its
nominal value and flagged, never fitted to noise; one whose interval is wider than its bounds,
or that correlates beyond 0.95 with another, is "not identifiable from these tests", with the
bundled test that would pin it. The folder also holds the fitted model as a runnable YAML file,
the before-and-after comparison, the residual per test and channel and the iteration history.
"""
from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigError
from ..model.yamlio import parse_yaml_text
from .fit_spec import FitOutputError, FitProblem, FitSource, FitTest, IDENTIFIABLE_CORRELATION, LOADED_NOISE_FRACTION, PIN_SEQUENCES, estimate_noise, fit_from_source, fit_from_text, load_fit


# ------------------------------------------------------------------------------------------------
# evaluation: one variant -> residuals
# ------------------------------------------------------------------------------------------------
class FitEvaluator:
    """Residuals of parameter values: each test re-run along its input path on the variant."""

    def __init__(self, problem: FitProblem):
        from ..kc.runner import LoadPlan
        from .evaluate import VariantBuilder
        self.problem = problem
        self.builder = VariantBuilder(problem)
        self.plans, self.steps = [], []
        for t in problem.tests:
            lp = LoadPlan(problem.model, t.sequence)
            specs = t.sequence.steps()
            self.steps.append(specs)
            self.plans.append([lp.load_case(s.inputs, s.load_at) for s in specs])
        self._warm = [[None] * len(p) for p in self.plans]
        self.evaluations = 0

    def simulate(self, values, keep: bool = True):
        """``(per test {channel: array}, per test rows, message)``; message is "" when every
        sample converged, else why not (then the channels are None). Each sample starts from the
        same sample of the last variant kept (``keep``: this one becomes it): a finite-difference
        variant starts from its base point's states, so a parameter that changes nothing gives
        exactly the base point's residuals."""
        from ..kc.stream import EQUILIBRIUM_TOLERANCE
        from .evaluate import solve_step
        self.evaluations += 1
        try:
            m = self.builder.build(np.asarray(values, float))
        except ValueError as e:
            return None, None, f"variant not built: {e}"
        out, all_rows = [], []
        for ti, (t, loads) in enumerate(zip(self.problem.tests, self.plans)):
            want = list(t.channels) + [c for s in t.gradient_specs for c in (s["channel"], s["regressor"])
                                       if c not in t.measured.inputs]
            cols = {c: np.empty(len(loads)) for c in dict.fromkeys(want)}
            rows = []
            prev = None
            steps = self.steps[ti]
            for j, load in enumerate(loads):
                res, _ = solve_step(m, load, self._warm[ti][j], prev)
                if not res.converged or not res.balanced(EQUILIBRIUM_TOLERANCE):
                    return None, None, f"{t.name} sample {j + 1}: {res.message}"
                prev = res
                if keep:
                    self._warm[ti][j] = res
                ch = res.kc_channels
                for c in cols:
                    if c not in ch:
                        return None, None, f"{t.name}: the model has no channel {c!r}"
                    cols[c][j] = ch[c]
                if t.gradient_specs:
                    r = dict(steps[j].inputs)
                    r.update({c: cols[c][j] for c in cols})
                    r["converged"] = "true"
                    rows.append(r)
            out.append(cols)
            all_rows.append(rows)
        return out, all_rows, ""

    def residuals(self, values, keep: bool = True) -> np.ndarray:
        """The weighted residual vector (module docstring); NaN-free, or raises ValueError."""
        sims, rows, msg = self.simulate(values, keep)
        if sims is None:
            raise ValueError(msg)
        return residual_vector(self.problem, sims, rows)


def channel_difference(test: FitTest, cols, channel) -> np.ndarray:
    """The model's channel less the measured one over the samples, the model's zeroed alike (at
    the sample the measurement was zeroed at), in the channel's unit."""
    y = cols[channel]
    z = test.measured.zero.get(channel)
    if z is not None:
        y = y - y[z]
    return y - test.measured.channels[channel]


def residual_vector(problem: FitProblem, sims, rows) -> np.ndarray:
    from ..kc.gradients import fit_one
    parts = []
    for t, cols, rs in zip(problem.tests, sims, rows):
        if problem.objective != "gradients":
            parts += [channel_difference(t, cols, c) / t.noise[c] for c in t.channels]
        if problem.objective != "channels":
            for s in t.gradient_specs:
                g = fit_one(s, rs).get("value")
                gm = t.gradient_values[s["key"]]
                sig = max(abs(gm) * problem.gradient_noise_pct / 100.0, 1e-12)
                parts.append(np.array([((g if g is not None else math.nan) - gm) / sig]))
    r = np.concatenate(parts) if parts else np.zeros(0)
    if not np.all(np.isfinite(r)):
        raise ValueError("a non-finite residual (a gradient could not be fitted on the variant)")
    return r


def residual_table(problem: FitProblem, sims) -> list:
    """Per test and channel: samples, RMS of the (zeroed-alike) difference in the channel's
    unit, the noise and RMS / noise."""
    out = []
    for t, cols in zip(problem.tests, sims):
        for c in t.channels:
            d = channel_difference(t, cols, c)
            rms = float(np.sqrt(np.mean(d * d)))
            out.append({"test": t.name, "channel": c, "samples": int(len(d)), "rms": rms, "noise": t.noise[c],
                        "noise_given": t.noise_given[c], "rms_over_noise": rms / t.noise[c]})
    return out


# ------------------------------------------------------------------------------------------------
# engines: a batch of variants
# ------------------------------------------------------------------------------------------------
_WORKER_CACHE = {}


def _worker_residuals(source: FitSource, batch, base=None) -> list:
    """On a worker: the residuals of each variant of ``batch`` (None where it failed, with why),
    each started from ``base``'s states when given (a finite-difference batch)."""
    key = source.digest
    ev = _WORKER_CACHE.get(key)
    if ev is None:
        _WORKER_CACHE.clear()
        ev = _WORKER_CACHE[key] = FitEvaluator(fit_from_source(source))
    return _batch(ev, batch, base)


def _batch(ev, batch, base) -> list:
    if base is not None:
        try:
            ev.residuals(base)  # its states: where every variant of the batch starts
        except ValueError as e:
            return [(None, f"the base point did not solve: {e}")] * len(batch)
    out = []
    for v in batch:
        try:
            out.append((ev.residuals(v, keep=base is None), ""))
        except ValueError as e:
            out.append((None, str(e)))
    return out


class SerialEngine:
    name = "serial"

    def __init__(self, problem):
        self.evaluator = FitEvaluator(problem)
        self.workers = 1

    def map(self, batch, base=None) -> list:
        return _batch(self.evaluator, batch, base)

    def close(self):
        pass


class DaskEngine:
    """The variants of a batch spread over a Dask cluster's workers, one chunk each."""

    name = "dask"

    def __init__(self, problem, workers=None, scheduler=None):
        from distributed import Client, LocalCluster
        self.source = problem.to_source()
        if scheduler:
            self.cluster = None
            self.client = Client(scheduler)
        else:
            n = workers or max(1, min(len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                                      else (os.cpu_count() or 1), 8))
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
        self.workers = max(1, len(self.client.scheduler_info().get("workers", {})) or (workers or 1))
        self._src = self.client.scatter(self.source, broadcast=True)

    def map(self, batch, base=None) -> list:
        n = self.workers
        chunks = [list(batch[i::n]) for i in range(n) if batch[i::n]]
        futures = [self.client.submit(_worker_residuals, self._src, c, base, pure=False) for c in chunks]
        res = self.client.gather(futures)
        out = [None] * len(batch)
        for i, r in enumerate(res):
            for k, item in enumerate(r):
                out[i + k * n] = item
        return out

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


# ------------------------------------------------------------------------------------------------
# the fit
# ------------------------------------------------------------------------------------------------
@dataclass
class FitOutcome:
    out_dir: Path
    status: str
    values: dict
    result: dict
    files: dict
    exit_code: int = 0


class _Objective:
    """least_squares' fun and jac over scaled parameters z in [0, 1] (p = lo + z (hi - lo)),
    with the active parameters only (the frozen ones held at nominal); every batch through the engine."""

    def __init__(self, problem, engine, active, progress, history, start, checkpoint):
        self.problem, self.engine, self.active = problem, engine, np.asarray(active)
        self.lo, self.hi = problem.lower, problem.upper
        self.base = problem.nominal.copy()
        self.progress, self.history, self.start, self.checkpoint = progress, history, start, checkpoint
        self.cache = {}
        self.evals = 0
        self.iteration = 0
        self.best = None

    def values(self, z) -> np.ndarray:
        p = self.base.copy()
        p[self.active] = self.lo[self.active] + np.asarray(z, float) * (self.hi - self.lo)[self.active]
        return p

    def _eval(self, zs, base=None):
        todo = [z for z in zs if z.tobytes() not in self.cache]
        if todo:
            res = self.engine.map([self.values(z) for z in todo], None if base is None else self.values(base))
            self.evals += len(todo)
            for z, (r, msg) in zip(todo, res):
                self.cache[z.tobytes()] = (r, msg)
        return [self.cache[z.tobytes()] for z in zs]

    def fun(self, z):
        z = np.asarray(z, float)
        (r, msg), = self._eval([z])
        if r is None:
            raise ValueError(f"a variant did not solve ({msg}): narrow the bounds")
        cost = 0.5 * float(r @ r)
        if self.best is None or cost < self.best[1]:
            self.best = (z.copy(), cost)
        return r

    def jac(self, z):
        z = np.asarray(z, float)
        r0 = self.fun(z)
        hs, zs = [], []
        for i in range(len(z)):
            h = 1e-5 if z[i] + 1e-5 <= 1.0 else -1e-5  # forward, backward at the upper bound
            zi = z.copy()
            zi[i] += h
            hs.append(h)
            zs.append(zi)
        res = self._eval(zs, base=z)
        J = np.empty((len(r0), len(z)))
        for i, ((r, msg), h) in enumerate(zip(res, hs)):
            if r is None:
                raise ValueError(f"a variant of the Jacobian did not solve ({msg}): narrow the bounds")
            J[:, i] = (r - r0) / h
        self.iteration += 1
        cost = 0.5 * float(r0 @ r0)
        row = {"start": self.start, "iteration": self.iteration, "cost": cost, "evaluations": self.evals,
               **{f.name: float(v) for f, v in zip(self.problem.factors, self.values(z))}}
        self.history.append(row)
        self.progress(f"fit: start {self.start + 1}, iteration {self.iteration}, cost {cost:.6g}, "
                      f"{self.evals} evaluations")
        self.checkpoint(self)
        self.cache = {k: v for k, v in self.cache.items() if k == z.tobytes()}  # keep memory flat
        return J


def run_fit(problem: FitProblem, *, out_dir=None, backend: str = "local", workers: int | None = None,
            scheduler: str | None = None, resume: bool = False, force: bool = False, progress=None,
            compare_report: bool = True, plots: bool = True) -> FitOutcome:
    """Fit ``problem`` and write its folder (module docstring). ``backend``: ``local`` (a Dask
    LocalCluster of ``workers``), ``scheduler`` (an existing cluster) or ``serial``."""
    from scipy.optimize import least_squares
    t0 = time.monotonic()
    out = Path(out_dir) if out_dir else Path("runs") / f"fit-{problem.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    ckpt_path = out / "checkpoint.json"
    digest = problem.to_source().digest  # the fit's identity: its files' texts and measured data
    state = None
    if out.exists() and any(out.iterdir()):
        if resume and ckpt_path.is_file():
            try:
                state = json.loads(ckpt_path.read_text())
            except ValueError:
                raise FitOutputError(f"{ckpt_path}: not a readable checkpoint; start the fit again "
                                     "with --force") from None
            if state.get("digest") != digest:
                raise FitOutputError(f"{ckpt_path}: the checkpoint is of another fit (its files changed); "
                                     "start a new fit folder")
        elif not force and not resume:
            raise FitOutputError(f"{out} exists and is not empty: give another --out, --resume or --force")
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda s: print(s, file=sys.stderr, flush=True))
    engine = (SerialEngine(problem) if backend == "serial" else
              DaskEngine(problem, workers=workers, scheduler=scheduler if backend == "scheduler" else None))
    history = list(state["history"]) if state else []
    try:
        n = len(problem.factors)
        lo, hi, nominal = problem.lower, problem.upper, problem.nominal
        z_nom = (nominal - lo) / (hi - lo)
        # which parameters the tests load: the Jacobian at the nominal values
        probe = _Objective(problem, engine, np.arange(n), say, [], 0, lambda o: None)
        J0 = probe.jac(z_nom)
        r_nom = probe.fun(z_nom)
        # a parameter whose whole range moves the weighted residuals by less than a tenth of the
        # noise is loaded by no test (what is left is the solver's tolerance, not a signal)
        norms = np.linalg.norm(J0, axis=0)
        loaded = norms > LOADED_NOISE_FRACTION
        active = np.flatnonzero(loaded)
        evals = probe.evals
        if not len(active):
            raise ValueError("no test loads any of the parameters: fit other parameters or add tests")
        starts = [z_nom[active]]
        if problem.multistart:
            from scipy.stats import qmc
            lhs = qmc.LatinHypercube(d=len(active), seed=problem.seed).random(problem.multistart)
            starts += [np.clip(s, 0.0, 1.0) for s in lhs]
        first = 0
        fits = []
        if state:
            first = int(state["start"])
            fits = list(state.get("fits", []))
            starts[first] = np.asarray(state["z"], float)

        def checkpoint(obj):  # written whole or not at all (a kill mid-write keeps the last one)
            z_best = obj.best[0] if obj.best is not None else starts[obj.start]
            tmp = ckpt_path.with_suffix(".json.partial")
            tmp.write_text(json.dumps({"digest": digest, "start": obj.start,
                                       "z": [float(v) for v in z_best], "fits": fits, "history": history}))
            os.replace(tmp, ckpt_path)

        for s in range(first, len(starts)):
            obj = _Objective(problem, engine, active, say, history, s, checkpoint)
            res = least_squares(obj.fun, starts[s], jac=obj.jac, bounds=(0.0, 1.0), method="trf",
                                xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=problem.max_iterations, x_scale=1.0)
            evals += obj.evals
            fits.append({"start": s, "cost": float(res.cost), "z": [float(v) for v in res.x],
                         "status": int(res.status), "message": str(res.message), "nfev": int(res.nfev)})
        best = min(fits, key=lambda f: f["cost"])
        obj = _Objective(problem, engine, active, say, [], best["start"], lambda o: None)
        z = np.asarray(best["z"], float)
        values = obj.values(z)
        J = obj.jac(z)  # at the optimum: the intervals and the correlations
        r = obj.fun(z)
        evals += obj.evals
    finally:
        engine.close()
    scale = (hi - lo)[active]
    Jp = J / scale  # per unit of each parameter
    m, k = len(r), len(active)
    dof = max(m - k, 1)
    s2 = float(r @ r) / dof
    try:
        cov = s2 * np.linalg.pinv(Jp.T @ Jp)
    except np.linalg.LinAlgError:
        cov = np.full((k, k), np.inf)
    from scipy.stats import t as student_t
    tq = float(student_t.ppf(0.975, dof))
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr = np.where(np.isfinite(corr), corr, 0.0)
    params = []
    ai = {int(a): i for i, a in enumerate(active)}
    for j, f in enumerate(problem.factors):
        entry = {"name": f.name, "kind": f.kind, "nominal": float(f.nominal), "low": float(f.low),
                 "high": float(f.high), "unit": _unit(f)}
        if j not in ai:
            entry.update(value=float(f.nominal), ci_low=None, ci_high=None, identifiable=False,
                         reason="no test loads it: held at its nominal value, not fitted",
                         pin=_pin_test(problem, values, j))
        else:
            i = ai[j]
            half = tq * sd[i]
            entry.update(value=float(values[j]), ci_low=float(values[j] - half), ci_high=float(values[j] + half),
                         sd=float(sd[i]))
            why = []
            if 2.0 * half > (f.high - f.low):
                why.append("its 95 % interval is wider than its bounds")
            partners = [problem.factors[int(active[q])].name for q in range(k)
                        if q != i and abs(corr[i, q]) > IDENTIFIABLE_CORRELATION]
            if partners:
                why.append("it correlates beyond 0.95 with " + ", ".join(partners))
            at_bound = (values[j] - f.low) < 1e-6 * (f.high - f.low) or (f.high - values[j]) < 1e-6 * (f.high - f.low)
            entry["at_bound"] = bool(at_bound)
            entry["identifiable"] = not why
            if why:
                entry["reason"] = "not identifiable from these tests: " + "; ".join(why)
                entry["pin"] = _pin_test(problem, values, j, [int(active[q]) for q in range(k) if q != i
                                                              and abs(corr[i, q]) > IDENTIFIABLE_CORRELATION])
        params.append(entry)
    sims = SerialEngine(problem).evaluator.simulate(values)[0]
    table = residual_table(problem, sims)
    result = {"format": "virtual_kc.fit/1", "name": problem.name, "file": problem.file,
              "model": problem.model.name, "objective": problem.objective,
              "tests": [{"name": t.name, "file": t.measured.file, "map": t.measured.map_file,
                         "samples": t.measured.n_samples, "dropped": t.measured.dropped,
                         "channels": list(t.channels)} for t in problem.tests],
              "parameters": params,
              "correlation": {"names": [problem.factors[int(a)].name for a in active],
                              "matrix": [[float(v) for v in row] for row in corr]},
              "cost_nominal": 0.5 * float(r_nom @ r_nom), "cost": 0.5 * float(r @ r), "residuals": int(m),
              "residual_variance": s2, "dof": int(dof), "starts": fits, "evaluations": int(evals),
              "backend": engine.name, "workers": int(engine.workers), "wall_s": time.monotonic() - t0,
              "residual_table": table}
    files = _write_outputs(problem, out, result, history, values, compare_report, plots)
    if ckpt_path.exists():
        ckpt_path.unlink()
    say(f"fit: done, cost {result['cost_nominal']:.6g} -> {result['cost']:.6g} in {evals} evaluations, "
        f"{result['wall_s']:.1f} s")
    return FitOutcome(out, "complete", {p["name"]: p["value"] for p in params}, result, files)


def _unit(f) -> str:
    return {"hardpoint": "mm", "rod_preload": "N"}.get(f.kind, "scale")


PIN_CHANNELS = (("dToe_deg", 0.002), ("dCamber_deg", 0.002), ("dX_mm", 0.01), ("dY_mm", 0.01), ("dZ_mm", 0.01))


def _pin_test(problem: FitProblem, values, j, partners=()) -> str:
    """The bundled test that would pin parameter ``j``: of :data:`PIN_SEQUENCES` that the model
    can run, the one where a step of 10 % of its range moves the wheel channels most, in noise
    units (0.01 mm, 0.002 deg), **apart from what its correlated ``partners`` (factor indices)
    would do**: the part of its signature orthogonal to theirs, which is what tells them apart."""
    from ..kc.runner import iter_steps
    from ..kc.sequence_file import load_sequence
    from .evaluate import VariantBuilder
    b = VariantBuilder(problem)
    base = np.asarray(values, float)

    def stepped(k):
        f = problem.factors[k]
        h = 0.1 * (f.high - f.low)
        v = base.copy()
        v[k] = v[k] + h if v[k] + h <= f.high else v[k] - h
        return b.build(v)
    try:
        m0 = b.build(base)
        models = [stepped(j)] + [stepped(k) for k in partners]
    except ValueError:
        return ""
    from ..measurement.measured import REPORTS_BY_INPUT
    used = {REPORTS_BY_INPUT.get(t.measured.driving_input.split(".")[-1]) for t in problem.tests}
    best, score = "", 0.0
    for name in PIN_SEQUENCES:
        seq = load_sequence(name).thinned(5)
        try:
            runs = [list(iter_steps(m, seq, compliance=False)) for m in [m0] + models]
        except (ConfigError, ValueError):
            continue
        if not all(s.converged for r in runs for s in r):
            continue
        sig = []  # per varied model: its change of every wheel channel at every step, in noise units
        for r in runs[1:]:
            sig.append(np.array([(y.channels[m0.channel_prefix(w) + ch] - x.channels[m0.channel_prefix(w) + ch]) / nz
                                 for x, y in zip(runs[0], r) for w in m0.wheels for ch, nz in PIN_CHANNELS]))
        d = sig[0]
        if len(sig) > 1:  # what the partners cannot mimic: d less its projection on their span
            Q, _ = np.linalg.qr(np.column_stack(sig[1:]))
            d = d - Q @ (Q.T @ d)
        sc = float(np.max(np.abs(d)))
        if sc > score:
            best, score = name, sc
    if not best or score < 1.0:
        return "none of the bundled tests moves a wheel channel measurably" + (
            " apart from its correlated parameters" if partners else "")
    note = " (this fit has such a test: fit more of its channels or a wider range)" if best in used else ""
    return f"{best} (test_sequences/{best}.yaml){note}"


def _write_outputs(problem, out: Path, result, history, values, compare_report, plots) -> dict:
    import csv
    files = {}
    (out / "fit.json").write_text(json.dumps(result, indent=1, allow_nan=False, default=_jsonable) + "\n")
    files["fit.json"] = str(out / "fit.json")
    with open(out / "parameters.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["name", "unit", "nominal", "low", "high", "value", "ci95_low", "ci95_high", "identifiable",
                    "note"])
        for p in result["parameters"]:
            w.writerow([p["name"], p["unit"], repr(p["nominal"]), repr(p["low"]), repr(p["high"]), repr(p["value"]),
                        "" if p["ci_low"] is None else repr(p["ci_low"]),
                        "" if p["ci_high"] is None else repr(p["ci_high"]), str(p["identifiable"]).lower(),
                        "; ".join(x for x in (p.get("reason", ""), ("pin it with: " + p["pin"]) if p.get("pin") else "")
                                  if x)])
    files["parameters.csv"] = str(out / "parameters.csv")
    names = result["correlation"]["names"]
    with open(out / "correlation.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow([""] + names)
        for n, row in zip(names, result["correlation"]["matrix"]):
            w.writerow([n] + [repr(v) for v in row])
    with open(out / "residuals.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["test", "channel", "samples", "rms", "noise", "noise_given", "rms_over_noise"])
        for r in result["residual_table"]:
            w.writerow([r["test"], r["channel"], r["samples"], repr(r["rms"]), repr(r["noise"]),
                        str(r["noise_given"]).lower(), repr(r["rms_over_noise"])])
    cols = list(dict.fromkeys(k for h in history for k in h))
    with open(out / "history.csv", "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(cols)
        for h in history:
            w.writerow([repr(h[c]) if isinstance(h.get(c), float) else h.get(c, "") for c in cols])
    for k in ("correlation.csv", "residuals.csv", "history.csv"):
        files[k] = str(out / k)
    try:
        text = fitted_model_text(problem, values)
    except ValueError as e:  # an axle of corner files: the values are in parameters.csv
        result["model_yaml"] = f"not written: {e}"
        (out / "fit.json").write_text(json.dumps(result, indent=1, allow_nan=False, default=_jsonable) + "\n")
        print(f"fit: model.yaml {result['model_yaml']}", file=sys.stderr)
    else:
        (out / "model.yaml").write_text(text)
        files["model.yaml"] = str(out / "model.yaml")
    if compare_report:
        files["compare"] = _before_after(problem, out, plots, values)
    return files


def _jsonable(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    raise TypeError(type(o).__name__)


def _before_after(problem, out: Path, plots: bool, values) -> list:
    """Each test re-run on the nominal and on the fitted model, compared with the measurement."""
    from ..apps.run import run_sequence
    from ..model.loading import load_model
    from ..report.compare import compare, measured_source, run_source, write_compare
    from .evaluate import VariantBuilder
    fitted = (load_model(out / "model.yaml") if (out / "model.yaml").is_file()
              else VariantBuilder(problem).build(np.asarray(values, float)))
    done = []
    for t in problem.tests:
        runs = {}
        for tag, m in (("nominal", problem.model), ("fitted", fitted)):
            d = out / "runs" / f"{t.name}-{tag}"
            run_sequence(t.sequence, model=m, out_dir=d, force=True, mcap=False, rerun=None, plots=False,
                         progress=False)
            runs[tag] = run_source(d, label=tag)
        meas = measured_source(t.measured.file, t.measured.map_file, label="measured",
                               sides={w.name: w.side for w in t.measured.wheels})
        if t.measured.dropped:  # the fit window: compare what was fitted
            meas.rows = [r for r in meas.rows if r["label"] in {s.label for s in t.sequence.steps()}]
            meas.dropped = dict(t.measured.dropped)
        cmp = compare([meas, runs["nominal"], runs["fitted"]])
        write_compare(cmp, out / "compare" / t.name, plots=plots)
        done.append(str(out / "compare" / t.name))
    return done


# ------------------------------------------------------------------------------------------------
# the fitted model as a YAML file
# ------------------------------------------------------------------------------------------------
def fitted_model_text(problem: FitProblem, values) -> str:
    """The base model's YAML with the fitted values written in: hardpoints moved, the scaled
    bushings' curves given a ``scale``, the spring rods' axial curves scaled, preloads offset.
    A runnable model file (``virtual-kc run --model``); a header says what was fitted."""
    import yaml
    m = problem.model
    if not m.source_text or "corners" in (parse_yaml_text(m.source_text, m.file) or {}):
        raise ValueError("the fitted model can be written for a model in one YAML file (not an axle of corner "
                         "files): write the corner's parameters by hand from parameters.csv")
    data = _plain(parse_yaml_text(m.source_text, m.file))
    types = data.get("bushing_types", {})
    for f, v in zip(problem.factors, values):
        v = float(v)
        if f.kind == "hardpoint":
            p, axis = f.target
            xyz = list(data["hardpoints"][p])
            xyz[axis] = float(xyz[axis]) + v
            data["hardpoints"][p] = xyz
        elif f.kind == "bushing_rate":
            if v == 1.0:
                continue
            for bn in f.target:
                b = _bushing_entry(data, bn)
                stiff = b["stiffness"]
                if isinstance(stiff, str):
                    if stiff not in types:
                        raise ValueError(f"bushing {bn!r}: the shorthand stiffness {stiff!r} cannot be scaled; "
                                         "give it a bushing type")
                    stiff = json.loads(json.dumps(types[stiff]))
                else:
                    stiff = json.loads(json.dumps(stiff))
                for d in f.directions:
                    c = stiff.get(d)
                    if c is None:
                        continue
                    if isinstance(c, (int, float)):
                        stiff[d] = {"type": "linear", "rate": float(c) * v}
                    elif isinstance(c, dict):
                        c["scale"] = float(c.get("scale", 1.0)) * v
                    else:
                        raise ValueError(f"bushing {bn!r}: the curve {c!r} in {d} cannot be scaled")
                b["stiffness"] = stiff
        elif f.kind == "rod_rate":
            if v == 1.0:
                continue
            rod = data["spring_rods"][f.target[0]]
            ax = rod["axial"]
            rod["axial"] = ({"type": "linear", "rate": float(ax) * v} if isinstance(ax, (int, float))
                            else {**ax, "scale": float(ax.get("scale", 1.0)) * v})
        elif f.kind == "rod_preload":
            if v == 0.0:
                continue
            rod = data["spring_rods"][f.target[0]]
            pre = rod.get("preload") or {"force_N": 0.0}
            if "force_N" not in pre:
                raise ValueError(f"spring rod {f.target[0]!r}: a preload given as a length cannot be offset in N")
            rod["preload"] = {**pre, "force_N": float(pre["force_N"]) + v}
        elif f.kind == "friction_scale":
            if v == 1.0:
                continue
            for n in f.target:
                bus = data.get("bushings") or {}
                entry = (bus[n] if n in bus else (data.get("spring_rods") or {}).get(n)) or {}
                fr = entry.get("friction")
                if not isinstance(fr, dict):
                    raise ValueError(f"{n!r}: its friction is not written in the model file (a generated element)")
                for el in ([fr] if "limit_N" in fr else [e for e in fr.values() if isinstance(e, dict)]):
                    for key in ("limit_N", "limit_Nmm", "mu"):
                        if key in el:
                            el[key] = float(el[key]) * v
        else:
            raise ValueError(f"a fitted {f.kind} factor cannot be written into the model file")
    data["name"] = f"{data.get('name', 'model')}_fitted"
    lines = [f"# Fitted by `virtual-kc fit {Path(problem.file).name}` from {Path(m.file).name}.",
             "# Parameters (name = value):"]
    lines += [f"#   {f.name} = {float(v)!r}" for f, v in zip(problem.factors, values)]
    lines += ["# See fit.json and parameters.csv beside this file for the intervals and identifiability.", ""]
    return "\n".join(lines) + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=110)


def _bushing_entry(data, name):
    bus = data.get("bushings")
    if isinstance(bus, dict) and name in bus:
        return bus[name]
    raise ValueError(f"bushing {name!r} is not written in the model file (a generated element)")


def _plain(o):
    if isinstance(o, dict):
        return {str(k): _plain(v) for k, v in o.items()}
    if isinstance(o, list):
        return [_plain(v) for v in o]
    return o


__all__ = ["FitProblem", "FitSource", "FitTest", "FitOutcome", "FitEvaluator", "FitOutputError", "load_fit",
           "fit_from_text", "fit_from_source", "run_fit", "estimate_noise", "fitted_model_text", "residual_table",
           "SerialEngine", "DaskEngine", "channel_difference"]
